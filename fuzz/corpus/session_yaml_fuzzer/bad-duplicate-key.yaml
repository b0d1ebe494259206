format: touchcal-session/1
format: touchcal-session/1
board:
  marker: {dictionary: DICT_4X4_50, id: 0, size: 0.03}
  dots:
    - {id: 0, xyz: [0.05, 0.0, 0.0]}
    - {id: 1, xyz: [0.0, 0.05, 0.0]}
    - {id: 2, xyz: [-0.05, 0.0, 0.0]}
  top: {xyz: [0.0, 0.0, 0.05]}
arms:
  - name: PSM1
    touch_sigma: 5.0e-04
    touches:
      - {dot: 0, xyz: [0.0897, 0.0728, -0.1729]}
      - {dot: 1, samples: [[0.1236, 0.0699, -0.1893], [0.1237, 0.0698, -0.1894]]}
      - {dot: 2, xyz: [0.1527, 0.0937, -0.1975]}
      - {dot: top, xyz: [0.1338, 0.1092, -0.1329]}
