base: paper-fixed-camera
name: my-bench                 # default: the file name without .yaml
num_views: 3
camera_distance: 0.30          # arm-mounted views, m
view_spread_deg: 20
board_in_plane_error: 1.0e-4   # actual manufacturing errors, 1-sigma, m
board_flatness_error: 5.0e-5
blur_sigma_px: 0.8
image_noise: 2.0               # grey levels
corner_noise_px: 0.3           # fast mode
supersample: 4
depth_hole_fraction: 0.02
depth_border_px: 8
depth_noise_factor: 1.0        # 0 = noise-free depth
depth_edge_holes: true
correlated_depth: true
depth_error: {offset_sigma: 3.0e-4, tilt_sigma: 3.0e-4,
              wave_amplitude: 1.0e-4, wave_length: 0.05}
arm_pose_noise_t: 0.0          # recorded tip pose, m / rad
arm_pose_noise_r: 0.0
fast_depth_points: 2000
fast_quantize_depth: true
fast_depth_radius: 0.06
fast_depth_margin: 0.004
fast_dot_centres: false
dot_noise_px: 0.3
board_half_size: 0.07
dot_diameter: 0.0035
printed_circle_radius: 0.05    # 0 = none
printed_line_width: 6.0e-4
table_offset: 0.02
board:
  marker: {dictionary: DICT_4X4_50, id: 0, size: 0.030}
  dot_circle: {count: 8, radius: 0.05}     # or dots: [{id: 0, xyz: [0.0, 0.0, 0.05]}, ...]
  top: {xyz: [0, 0, 0.05]}                 # top: ~ removes it; top: {} has no xyz
  tolerance: {in_plane: 1.0e-4, flatness: 5.0e-5}   # declared
camera:                        # camera: ~ gives an arms-only session
  name: d435
  mount: fixed                 # or an arm name
  corner_sigma_px: 0.3         # declared
  color: {width: 640, height: 480, fx: 615, fy: 615, cx: 320, cy: 240,
          distortion: [0, 0, 0, 0, 0]}
  depth: {scale: 0.001, subpixel: 0.08, baseline: 0.05}
  pose: {look_at: {eye: [0.03, -0.075, 0.29], target: [0, 0, 0], roll_deg: 6}}
  tip_pose: {xyz: [0.0, 0.0, 0.05], quat_xyzw: [0.0, 0.0, 0.0, 1.0]}           # T_<mount>_tip_camera
all_arms: {touch_noise: 1.0e-3, touch_sigma: 1.0e-3}  # applied to every arm
remove_arms: [PSM2]
arms:                          # by name: changes an arm, or adds one
  - name: PSM1
    T_board_arm: {xyz: [0.17, -0.11, 0.13], quat_xyzw: [0.0, 0.0, 0.0, 1.0]}
    touch_sigma: 5.0e-4        # declared in the session
    touch_noise: 5.0e-4        # actual
    scale_error: 0.0
    samples_per_touch: 1
    sample_jitter: 1.0e-4
    touched_dots: [0, 1, 2, 3] # default: all
    touch_top: true
    outliers: 0
    outlier_size: 8.0e-3
