base: paper-fixed-camera
board:
  dots: [{id: 0, xyz: [0.05, 0, 0]}, {id: 1, xyz: [0, 0.05, 0]}, {id: 5, xyz: [-0.05, 0, 0]}]
  top: {}
arms:
  - {name: PSM3, T_board_arm: {xyz: [0.1, 0.1, 0.1], quat_xyzw: [0, 0, 0, 1]}, touched_dots: [0, 1, 5], outliers: 1}
