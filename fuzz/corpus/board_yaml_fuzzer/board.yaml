name: bench
board:
  marker: {dictionary: DICT_6X6_250, id: 17, size: 0.04}
  dots:
    - {id: 3, xyz: [0.06, 0.01, 0.0]}
    - {id: 11, xyz: [0.02, 0.055, 0.0]}
  top: {}
