rows: 3
cols: 2
data: [[0.3, 1], [0, 2], [0, 3]]
