base: hard
remove_arms: [PSM2]
all_arms: {touch_noise: 2.0e-3}
