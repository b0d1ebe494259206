format: touchcal-plan/1
arms: [{name: PSM1, dots: [0, 1, 9]}]
