format: touchcal-calibration/1
transforms:
  - {parent: a, child: b, xyz: [0, 0, 0], quat_xyzw: [0, 0, 0, 1], covariance: [1, 2, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1]}
