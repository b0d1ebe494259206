format: touchcal-session/1
board:
  target: {type: aruco-grid, markers: [4, 3], marker: 0.03, separation: 0.006,
           dictionary: DICT_4X4_50}
  mount: PSM1
arms:
  - name: PSM1
camera:
  color: {width: 640, height: 480, fx: 600.0, fy: 600.0, cx: 320.0, cy: 240.0}
views:
  - {color: color/000.png, arm_pose: {xyz: [0.1, 0.0, 0.1], quat_xyzw: [0.0, 0.0, 0.38268343, 0.92387953]}}
