base: paper-fixed-camera
camera:
  pose: {xyz: [0.0, 0.0, 0.3], quat_xyzw: [1.0, 0.0, 0.0, 0.0]}
  mount: fixed
