base: paper-fixed-camera
num_veiws: 3
