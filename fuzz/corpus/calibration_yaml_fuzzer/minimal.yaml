format: touchcal-calibration/1
transforms:
  - {parent: board, child: PSM1, xyz: [0.1, 0.2, 0.3], quat_xyzw: [0.0, 0.0, 0.0, 1.0]}
