format: touchcal-session/1
board:
  target: {type: chessboard, inner_corners: [9, 6], square: 0.025}
arms: []
camera:
  color: {width: 640, height: 480, fx: 600.0, fy: 600.0, cx: 320.0, cy: 240.0}
views: [{color: color/000.png}]
