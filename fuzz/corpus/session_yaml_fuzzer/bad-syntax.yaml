format: touchcal-session/1
board: {marker: [1, 2
arms:
  - name: "x
