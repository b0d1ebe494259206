format: touchcal-session/1
board:
  target: {type: charuco, squares: [5, 7], square: 0.04, marker: 0.03,
           dictionary: DICT_6X6_250, first_id: 3}
  dots: []
arms: []
camera:
  color: {width: 640, height: 480, fx: 600.0, fy: 600.0, cx: 320.0, cy: 240.0}
views: [{color: color/000.png, depth: depth/000.png}]
