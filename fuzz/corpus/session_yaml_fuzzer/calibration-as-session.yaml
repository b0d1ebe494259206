format: touchcal-calibration/1
transforms: []
