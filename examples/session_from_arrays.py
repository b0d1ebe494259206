#!/usr/bin/env python3
"""Builds a session from plain arrays, calibrates it and saves it.

    PYTHONPATH=build/python /usr/bin/python3 examples/session_from_arrays.py [OUTPUT_DIR]

The numbers come from datasets/paper-fixed-camera, read with plain Python
(its session.yaml with PyYAML, its PNGs with touchcal.read_png), as a lab
would pass touches recorded with the dVRK Python client and frames from the
camera: board dots and touches as numpy arrays, intrinsics, images as numpy
arrays. With OUTPUT_DIR, the session is saved there (session.yaml and PNGs).
"""
import pathlib
import sys

import numpy as np
import yaml

import touchcal


def session_from_dataset(folder):
    folder = pathlib.Path(folder)
    y = yaml.safe_load((folder / "session.yaml").read_text())
    b = y["board"]
    board = {
        "marker": b["marker"],
        "dot_ids": [d["id"] for d in b["dots"]],
        "dot_xyz": np.array([d["xyz"] for d in b["dots"]]),
        "top": np.array(b["top"]["xyz"]) if "xyz" in b.get("top", {}) else ("top" in b),
        "tolerance": b["tolerance"],
    }
    arms = []
    for a in y["arms"]:
        dots = [t for t in a["touches"] if t["dot"] != "top"]
        tops = [t["xyz"] for t in a["touches"] if t["dot"] == "top"]
        arm = {"name": a["name"], "touch_sigma": a["touch_sigma"],
               "dots": [t["dot"] for t in dots], "xyz": np.array([t["xyz"] for t in dots])}
        if tops:
            arm["top"] = np.array(tops)
        arms.append(arm)
    c = y["camera"]
    camera = {"name": c["name"], "mount": c["mount"], **c["color"],
              "depth_scale": c["depth"]["scale"],
              "aligned_to_color": c["depth"]["aligned_to_color"],
              "subpixel": c["depth"]["subpixel"], "baseline": c["depth"]["baseline"],
              "corner_sigma_px": c["corner_sigma_px"]}
    views = [{"color": touchcal.read_png(folder / v["color"]),
              "depth": touchcal.read_png(folder / v["depth"]) if v.get("depth") else None}
             for v in y["views"]]
    return touchcal.Session(name=y["name"] + "-from-arrays", board=board, arms=arms,
                            camera=camera, views=views)


if __name__ == "__main__":
    here = pathlib.Path(__file__).resolve().parent
    session = session_from_dataset(here.parent / "datasets" / "paper-fixed-camera")
    print(f"{session.name}: arms {session.arms}, {session.num_views} views")
    cal = touchcal.calibrate(session)
    T = cal.transform("board", "PSM1")
    print("board<-PSM1 t = [%.2f %.2f %.2f] mm" % tuple(T[:3, 3] * 1e3))
    if len(sys.argv) > 1:
        session.save(sys.argv[1])
        print(f"saved to {sys.argv[1]}")
