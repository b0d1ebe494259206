board:
  marker: {dictionary: DICT_4X4_50, id: 0, size: 0.03}
  dots: [{id: 0, xyz: [0.01, 0, 0]}, {id: 1, xyz: [0.05, 0, 0.1]}]
