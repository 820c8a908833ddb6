"""A user's own method (search strategy + planner, outside the package) runs through ``mopor eval``.

The example is docs/examples/nearest_search.py, the one the docs show.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.sim, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[2]


def test_a_method_named_as_module_attribute_runs_through_mopor_eval(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "docs" / "examples"), os.environ.get("PYTHONPATH", "")]))
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "mopor_maniskill.cli", "eval", "--methods", "nearest_search:NEAREST",
           "--split", "single-room-5", "--episodes", "1", "--seed", "3", "--workers", "1", "--no-progress",
           "--out", str(out)]
    p = subprocess.run(cmd, check=False, env=env, capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr[-2000:]
    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert [r["method"] for r in rows] == ["nearest_search:NEAREST"]
    assert rows[0]["error"] == "" and rows[0]["success"] == "True", rows[0]


def test_an_unknown_plugin_is_one_clear_error(tmp_path):
    cmd = [sys.executable, "-m", "mopor_maniskill.cli", "eval", "--methods", "no_such_module:X",
           "--out", str(tmp_path / "x")]
    p = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=300)
    assert p.returncode == 2
    assert "no_such_module" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "x").exists()
