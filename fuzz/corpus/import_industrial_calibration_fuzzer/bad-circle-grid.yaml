data:
  - {image: images/2.png, pose: poses/0.yaml}
target_finder:
  type: ModifiedCircleGridTargetFinder
  rows: 10
  cols: 10
  spacing: 0.01
intrinsics:
  fx: 60.0
  fy: 60.0
  cx: 32.0
  cy: 24.0
static_camera: true
