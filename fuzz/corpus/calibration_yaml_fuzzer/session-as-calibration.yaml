format: touchcal-session/1
