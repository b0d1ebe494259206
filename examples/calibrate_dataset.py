#!/usr/bin/env python3
"""Calibrates a bundled dataset and prints PSM1 <-> PSM2 with its 95 % bound.

    PYTHONPATH=build/python /usr/bin/python3 examples/calibrate_dataset.py [SESSION_DIR]

(Installed touchcal: no PYTHONPATH.) The bound is the 95 % quantile of the
point-transfer error over the paper's workspace (50 mm around the board
origin, 0-50 mm above it), drawn from the calibration's covariance.
"""
import pathlib
import sys

import numpy as np

import touchcal

here = pathlib.Path(__file__).resolve().parent
session_dir = sys.argv[1] if len(sys.argv) > 1 else here.parent / "datasets" / "paper-fixed-camera"

session = touchcal.load_session(session_dir)
cal = touchcal.calibrate(session)  # method="refined", refine-calibration's defaults
print(f"touchcal {touchcal.__version__}: {session.name}, {cal.method} ({cal.status})")

rel = cal.relative("PSM1", "PSM2")
T = rel["T"]
angle = np.degrees(np.arccos(np.clip((np.trace(T[:3, :3]) - 1) / 2, -1, 1)))
print("PSM1<->PSM2 (T_PSM1_PSM2): t = [%.2f %.2f %.2f] mm, rotation %.3f deg"
      % (*(T[:3, 3] * 1e3), angle))

# Workspace points in the board frame, expressed in PSM2 (the frame of b).
ws = np.array(touchcal.workspace_points())
T_psm2_board = cal.transform("PSM2", "board")
points = ws @ T_psm2_board[:3, :3].T + T_psm2_board[:3, 3]
rms = np.sqrt(np.mean(cal.point_transfer_sigma("PSM1", "PSM2", points) ** 2))
bound = cal.point_transfer_bound("PSM1", "PSM2", points, quantile=0.95)
print("PSM1<->PSM2 point transfer over the workspace: RMS %.3f mm, 95 %% bound %.3f mm"
      % (rms * 1e3, bound * 1e3))
