format: touchcal-plan/1
name: lab
board: {marker: {dictionary: DICT_4X4_50, id: 0, size: 0.03}, dots: [{id: 0, xyz: [0.05, 0, 0]}]}
arms:
  - {name: PSM1, touch_sigma: 0.0005, dots: [0, top]}
