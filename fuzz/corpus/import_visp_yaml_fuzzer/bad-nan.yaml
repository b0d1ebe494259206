rows: 6
cols: 1
data: [[.nan], [0], [0], [0], [0], [1e400]]
