data:
  - image: images/0.png
    pose: poses/0.yaml
  - pose: poses/1.yaml
    image: images/1.png
target_finder:
  type: CharucoGridTargetFinder
  rows: 7
  cols: 5
  chessboard_dim: 0.036195
  aruco_marker_dim: 0.018256
  dictionary: 10  # DICT_6X6_250
intrinsics:
  fx: 60.0
  fy: 60.0
  cx: 32.0
  cy: 24.0
static_camera: true
camera_mount_to_camera_guess:
  x: 0.0
  y: 0.0
  z: 0.0
  qx: 0.0
  qy: 0.0
  qz: 0.0
  qw: 1.0
