base: noise-free-fixed
camera: ~
