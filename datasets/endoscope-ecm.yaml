# The scenario of datasets/endoscope-ecm (scripts/make-datasets, seed 505):
# the dVRK's stereo endoscope on the ECM (built-in scenario endoscope-ecm,
# issue 14: two 1280x1024 eyes 5 mm apart, 60-120 mm from a 10 mm marker
# with 8 dots on a 15 mm radius, focus blur, vignetting, ECM tip-pose
# noise, no depth), both eyes rendered from the same truth. Stored as 8-bit
# grey PNGs with one noise draw per pixel and fewer views than the built-in
# scenario, so that the bundled folder stays under 4 MB.
base: endoscope-ecm
name: endoscope-ecm
num_views: 5
grey_images: true
image_noise: 0.5
