data:
  - {image: images/0.png, pose: poses/0.yaml}
  - {image: images/1.png, pose: poses/1.yaml}
target_finder:
  type: ArucoGridTargetFinder
  rows: 3
  cols: 4
  aruco_marker_dim: 0.0256
  marker_gap: 0.0066
  dictionary: 2
intrinsics:
  fx: 60.0
  fy: 60.0
  cx: 32.0
  cy: 24.0
static_camera: false
%%pose
qw: 0.7071067811865476
x: 0.1
qy: 0.0
y: 0.2
qx: 0.7071067811865476
z: 0.3
qz: 0.0
