format: touchcal-session/1
board: &b
  marker: {dictionary: DICT_4X4_50, id: 0, size: 0.03}
  dots: [{id: 0, xyz: &p [0.05, 0, 0]}, {id: 1, xyz: [0, 0.05, 0]}, {id: 2, xyz: [-0.05, 0, 0]}]
arms:
  - {name: A, touches: [{dot: 0, xyz: *p}, {dot: 1, xyz: *p}, {dot: 2, xyz: [0, 0, 0]}]}
extra: *b
