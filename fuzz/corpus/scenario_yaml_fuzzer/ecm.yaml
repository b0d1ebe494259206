base: ecm-mounted
num_views: 4
arm_pose_noise_t: 1.0e-4
arm_pose_noise_r: 1.0e-3
