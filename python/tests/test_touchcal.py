# The bindings against the command-line tools' files, to the last digit:
# every number read back as a float must be equal (solver_seconds, a wall
# time, excepted).
import json
import math
import subprocess
import sys

import numpy as np
import pytest
import yaml

import touchcal
from conftest import ROOT, run_tool

FIXED = ROOT / "datasets" / "paper-fixed-camera"
ECM = ROOT / "datasets" / "ecm-mounted"


def without_timing(d):
    d = dict(d)
    d.pop("solver_seconds", None)
    return d


def test_version_has_the_commit():
    out = run_tool("refine-calibration", "--version")
    assert touchcal.__version__ in out
    assert touchcal.__version__ == f"{touchcal.version} ({touchcal.git_commit})"


@pytest.mark.parametrize("dataset,method", [(FIXED, "refined"), (FIXED, "closed-form"),
                                            (ECM, "refined"), (ECM, "opencv-park")])
def test_calibrate_equals_refine_calibration(tmp_path, dataset, method):
    tool = tmp_path / "tool.yaml"
    run_tool("refine-calibration", "--session", dataset, "--method", method,
             "--output", tool, "--quiet")
    cal = touchcal.calibrate(touchcal.load_session(dataset), method=method)
    mine = tmp_path / "py.yaml"
    cal.save(mine)
    a = yaml.safe_load(tool.read_text())
    b = yaml.safe_load(mine.read_text())
    assert without_timing(a) == without_timing(b)
    # The accessors give the file's numbers.
    for t in a["transforms"]:
        T = cal.transform(t["parent"], t["child"])
        assert list(T[:3, 3]) == t["xyz"]
        if "covariance" in t:
            assert cal.covariance(t["parent"], t["child"]).flatten().tolist() == t["covariance"]
    assert [r["rms"] for r in cal.residuals] == [r["rms"] for r in a.get("residuals", [])]


def test_options_are_the_tools_flags(tmp_path):
    tool = tmp_path / "tool.yaml"
    run_tool("refine-calibration", "--session", FIXED, "--output", tool, "--quiet",
             "--loss", "cauchy", "--exclude", "PSM1:3", "--use_depth=false")
    cal = touchcal.calibrate(touchcal.load_session(FIXED), loss="cauchy", exclude=["PSM1:3"],
                             use_depth=False)
    assert without_timing(yaml.safe_load(tool.read_text())) == \
        without_timing(yaml.safe_load(cal.to_yaml()))
    with pytest.raises(TypeError, match="unknown option 'bogus'"):
        touchcal.calibrate(touchcal.load_session(FIXED), bogus=1)


def test_relative_and_point_transfer(tmp_path):
    cal = touchcal.calibrate(touchcal.load_session(FIXED))
    rel = cal.relative("PSM1", "PSM2")
    T = cal.transform("board", "PSM1")
    U = cal.transform("board", "PSM2")
    assert np.allclose(rel["T"], np.linalg.inv(T) @ U, atol=1e-12)
    C = rel["covariance"]
    assert C.shape == (6, 6) and np.all(np.linalg.eigvalsh(C) > 0)
    pts = np.array([[0.0, 0.0, 0.0], [0.01, 0.02, 0.03]])
    s = cal.point_transfer_sigma("PSM1", "PSM2", pts)
    # At the frame origin only the translation block counts.
    assert s[0] == pytest.approx(math.sqrt(np.trace(C[:3, :3])), rel=1e-12)
    assert s.shape == (2,) and np.all(s > 0)
    b = cal.point_transfer_bound("PSM1", "PSM2", pts)
    assert s.max() < b < 4 * s.max()


def test_load_calibration_roundtrip(tmp_path):
    f = tmp_path / "c.yaml"
    run_tool("refine-calibration", "--session", FIXED, "--output", f, "--quiet")
    cal = touchcal.load_calibration(f)
    assert cal.method == "refined" and cal.status == "converged"
    g = tmp_path / "g.yaml"
    cal.save(g)
    assert g.read_text() == f.read_text()


def test_compare_equals_compare_calibrations():
    out = run_tool("compare-calibrations", "--session", FIXED, "--truth",
                   FIXED / "ground_truth.yaml", "--format", "json", "--methods",
                   "closed-form,refined")
    got = touchcal.compare(touchcal.load_session(FIXED), methods=["closed-form", "refined"],
                           truth=str(FIXED / "ground_truth.yaml"))
    assert got == json.loads(out)


def test_errors_keep_the_librarys_messages(tmp_path):
    with pytest.raises(touchcal.InputError) as e:
        touchcal.load_session(tmp_path / "nowhere")
    r = subprocess.run([str(ROOT / "build/bin/refine-calibration"), "--session",
                        str(tmp_path / "nowhere")], capture_output=True, text=True)
    assert r.returncode == 3 and str(e.value) in r.stderr
    assert issubclass(touchcal.InputError, touchcal.Error)
    (tmp_path / "bad.yaml").write_text("format: touchcal-calibration/1\nmethod: x\ntransforms: 3\n")
    with pytest.raises(touchcal.InputError, match="bad.yaml"):
        touchcal.load_calibration(tmp_path / "bad.yaml")
    with pytest.raises(touchcal.InputError, match="method"):
        touchcal.calibrate(touchcal.load_session(FIXED), method="nope")
    # A fixed camera that sees no marker: the data do not determine it.
    s = touchcal.load_session(FIXED)
    blank = np.full((480, 640), 255, np.uint8)
    arms = [{"name": "PSM1", "dots": [0, 1, 2], "xyz": np.eye(3) * 0.05}]
    s = touchcal.Session(board={"dot_xyz": np.eye(3) * 0.05}, arms=arms,
                         camera={"name": "cam"}, views=[{"color": blank}])
    with pytest.raises(touchcal.CalibrationError):
        touchcal.calibrate(s)


def test_simulate_equals_simulate_session(tmp_path):
    run_tool("simulate-session", "--scenario", "noise-free-fixed", "--seed", 3,
             "--output", tmp_path / "tool")
    session, truth = touchcal.simulate("noise-free-fixed", 3)
    assert session.dir is None and truth.method == "truth"
    session.save(tmp_path / "py")
    for f in sorted((tmp_path / "tool").rglob("*")):
        if f.is_file():
            rel = f.relative_to(tmp_path / "tool")
            assert (tmp_path / "py" / rel).read_bytes() == f.read_bytes(), rel
    # calibrate() of the in-memory session == the tool on the saved folder.
    tool = tmp_path / "t.yaml"
    run_tool("refine-calibration", "--session", tmp_path / "tool", "--output", tool, "--quiet")
    assert without_timing(yaml.safe_load(tool.read_text())) == \
        without_timing(yaml.safe_load(touchcal.calibrate(session).to_yaml()))


def test_session_from_arrays_equals_the_dataset(tmp_path):
    """The example's session (arrays from session.yaml and the PNGs) gives
    the dataset's calibration, to the last digit."""
    sys.path.insert(0, str(ROOT / "examples"))
    import session_from_arrays
    s = session_from_arrays.session_from_dataset(FIXED)
    cal = touchcal.calibrate(s)
    ref = touchcal.calibrate(touchcal.load_session(FIXED))
    for parent, child in ref.frames:
        assert np.array_equal(cal.transform(parent, child), ref.transform(parent, child))
    s.save(tmp_path / "saved")
    again = touchcal.load_session(tmp_path / "saved")
    assert again.arms == ["PSM1", "PSM2", "ECM"]


def test_examples_run(tmp_path):
    r = subprocess.run([sys.executable, str(ROOT / "examples" / "calibrate_dataset.py")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "PSM1<->PSM2" in r.stdout and "95 %" in r.stdout
    r = subprocess.run([sys.executable, str(ROOT / "examples" / "session_from_arrays.py"),
                        str(tmp_path / "out")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "out" / "session.yaml").exists()


# Issue 25, R1: every binding checks shapes and dtypes (an InputError, never
# a crash or a silent cast).
def test_empty_top_is_an_input_error_not_a_crash():
    with pytest.raises(touchcal.InputError, match="board.top"):
        touchcal.Session(board={"top": np.zeros((0, 3))}, arms=[])
    with pytest.raises(touchcal.InputError, match="board.dot_xyz"):
        touchcal.Session(board={"dot_xyz": np.zeros((4, 2))}, arms=[])
    with pytest.raises(touchcal.InputError, match="non-finite"):
        touchcal.Session(board={"dot_xyz": np.full((4, 3), np.nan)}, arms=[])
    with pytest.raises(touchcal.InputError, match="samples"):
        touchcal.Session(board={}, arms=[{"name": "PSM1", "touches": [
            {"dot": 0, "samples": np.zeros((0, 3))}]}])


def _one_view_session(**view):
    b = {"dot_xyz": np.array([[0.05, 0, 0], [0, 0.05, 0], [-0.05, 0, 0], [0, -0.05, 0]])}
    arm = {"name": "PSM1", "dots": [0, 1, 2, 3], "xyz": b["dot_xyz"]}
    camera = {"name": "camera", "mount": "fixed", "width": 8, "height": 6,
              "fx": 10.0, "fy": 10.0, "cx": 4.0, "cy": 3.0}
    return touchcal.Session(board=b, arms=[arm], camera=camera, views=[view])


def test_images_must_have_their_dtype_and_pixels():
    good = np.zeros((6, 8, 3), np.uint8)
    with pytest.raises(touchcal.InputError, match="dtype float64"):
        _one_view_session(color=np.full((6, 8, 3), -5.0))
    with pytest.raises(touchcal.InputError, match="dtype int64"):
        _one_view_session(color=good, depth=np.zeros((6, 8), np.int64))
    with pytest.raises(touchcal.InputError, match="at least one pixel"):
        _one_view_session(color=np.zeros((0, 8, 3), np.uint8))
    with pytest.raises(touchcal.InputError, match="views\\[0\\].color"):
        _one_view_session(depth=np.zeros((6, 8), np.uint16))


def test_arm_pose_must_be_rigid():
    good = np.zeros((6, 8, 3), np.uint8)
    for bad, why in [(np.zeros((4, 4)), "last row"), (np.diag([2.0, 2.0, 2.0, 1.0]), "not a rotation"),
                     (np.diag([1.0, 1.0, -1.0, 1.0]), "not a rotation")]:
        with pytest.raises(touchcal.InputError, match=why):
            _one_view_session(color=good, arm_pose=bad)
