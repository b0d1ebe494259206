data:
  - {image: images/0.png, pose: poses/1.yaml}
target_finder:
  type: CharucoGridTargetFinder
  rows: 7
  cols: 5
  chessboard_dim: 0.036195
  aruco_marker_dim: 0.018256
  dictionary: 10  # DICT_6X6_250
intrinsics: {fx: -1, fy: 60, cx: 1e300, cy: .nan}
static_camera: maybe
%%pose
x: 100
y: 0
z: 0
qx: 0
qy: 0
qz: 0
qw: 2
