# Shared fixtures of the Python tests: the repository, the build tree's
# tools, and runs of the command-line tools to compare the bindings with.
# Run: PYTHONPATH=build/python /usr/bin/python3 -m pytest python/tests
# (TOUCHCAL_BIN: the tools' folder, default build/bin).
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = pathlib.Path(os.environ.get("TOUCHCAL_BIN", ROOT / "build" / "bin"))


def run_tool(name, *args):
    r = subprocess.run([str(BIN / name), *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, f"{name} {args}: exit {r.returncode}: {r.stderr}"
    return r.stdout


@pytest.fixture
def root():
    return ROOT
