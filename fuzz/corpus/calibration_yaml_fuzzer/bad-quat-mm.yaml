format: touchcal-calibration/1
transforms:
  - {parent: a, child: b, xyz: [100, 0, 0], quat_xyzw: [1, 0, 0, 1]}
  - {parent: a, child: b, xyz: [0, 0, 0], quat_xyzw: [0, 0, 0, 1]}
