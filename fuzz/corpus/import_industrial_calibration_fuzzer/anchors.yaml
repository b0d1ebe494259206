data:
  - &v {image: images/0.png, pose: poses/0.yaml}
  - *v
  - *v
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
