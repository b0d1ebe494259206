# The scenario of datasets/d435-uncalibrated (scripts/make-datasets, seed
# 404): the seed paper's bench (fixed D435 about 0.30 m above the board,
# 3 frames, PSM1/PSM2/ECM) seen by an out-of-box, uncalibrated D435
# (issue 16, docs/simulator.md "Uncalibrated depth camera").
base: paper-fixed-camera
name: d435-uncalibrated
# The depth reads 1.8 % short: negative like the published out-of-box D435
# measurements (about -1.9 %), and the opposite sign to study-accuracy's
# depth-scale sweep (0..+3 %), so that both signs are exercised.
depth_scale_bias: -0.018
# Depth pixel (u, v) holds the depth of colour pixel (u + 0.8, v + 0.3).
depth_misregistration_px: [0.8, 0.3]
# One correlated depth field for all three frames of the fixed camera.
depth_field: {static: true}
