format: touchcal-session/1
name: small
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
camera:
  name: d435
  mount: fixed
  color: {width: 640, height: 480, fx: 615.0, fy: 615.0, cx: 320.0, cy: 240.0,
          distortion: [0.1, -0.2, 0.001, 0.002]}
  depth: {scale: 0.001, aligned_to_color: true, subpixel: 0.08, baseline: 0.05}
  corner_sigma_px: 0.3
views:
  - {color: color/000.png, depth: depth/000.png}
  - {color: "color/001.png"}
