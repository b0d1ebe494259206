# written by scripts/session-to-bag from /work/main/datasets/ecm-mounted/session.yaml
format: touchcal-plan/1
name: ecm-mounted
board:
  marker: {dictionary: DICT_4X4_50, id: 0, size: 0.03}
  dots:
  - id: 0
    xyz: [0.05, 0.0, 0.0]
  - id: 1
    xyz: [0.035355, 0.035355, 0.0]
  - id: 2
    xyz: [0.0, 0.05, 0.0]
  - id: 3
    xyz: [-0.035355, 0.035355, 0.0]
  - id: 4
    xyz: [-0.05, 0.0, 0.0]
  - id: 5
    xyz: [-0.035355, -0.035355, 0.0]
  - id: 6
    xyz: [0.0, -0.05, 0.0]
  - id: 7
    xyz: [0.035355, -0.035355, 0.0]
  top:
    xyz: [0.0, 0.0, 0.05]
  tolerance: {in_plane: 0.0001, flatness: 5.0e-05}
camera:
  name: d435
  mount: ECM
  corner_sigma_px: 0.3
  depth: {subpixel: 0.08, baseline: 0.05}
arms:
- name: PSM1
  touch_sigma: 0.0005
  dots: [0, 1, 2, 3, 4, 5, 6, 7, top]
- name: PSM2
  touch_sigma: 0.0005
  dots: [0, 1, 2, 3, 4, 5, 6, 7, top]
- name: ECM
  touch_sigma: 0.001
  dots: [0, 1, 2, 3, 4, 5, 6, 7, top]
