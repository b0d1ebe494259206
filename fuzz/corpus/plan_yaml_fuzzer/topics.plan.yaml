format: touchcal-plan/1
name: overrides
board:
  marker: {dictionary: DICT_4X4_50, id: 0, size: 0.03}
  dots:
    - {id: 0, xyz: [0.05, 0.0, 0.0]}
    - {id: 1, xyz: [0.0, 0.05, 0.0]}
    - {id: 2, xyz: [-0.05, 0.0, 0.0]}
  top: {}
camera: {name: d435, mount: ECM, corner_sigma_px: 0.3, depth: {subpixel: 0.08, baseline: 0.05}}
arms:
  - {name: PSM1, touch_sigma: 0.0005, dots: [0, 1, 2, top]}
  - {name: ECM, dots: []}
topics:
  color: /rs/color/image_raw
  depth: /rs/aligned_depth_to_color/image_raw
  camera_info: /rs/color/camera_info
  touch_pedal: /footpedals/coag
  view_pedal: /footpedals/camera
  arms: {PSM1: /PSM1/local/measured_cp}
