"""The main job runs end to end (shortened: a one-room episode, small camera) and writes what it promises."""

import csv
import json

import numpy as np
import pytest

from mopor_maniskill.commands.demo import DemoArgs, run_demo
from mopor_maniskill.eval.rows import COLUMNS

pytestmark = pytest.mark.sim


def test_demo_writes_csv_summary_pictures_and_videos(tmp_path):
    s = run_demo(DemoArgs(out=tmp_path, split="single-room-5", seed=11, camera=64, topdown_every=20),
                 log=lambda *_: None)
    for key in ("episode", "topdown_map", "ego_rgb", "ego_depth", "ego_segmentation", "topdown_render",
                "topdown_render_end", "ego_video", "topdown_video", "episodes_csv", "summary_md", "summary_csv",
                "ttl_vs_objects_png", "run_json", "agent_path", "steps", "demo"):
        assert (tmp_path / s["files"][key].split("/")[-1]).stat().st_size > 200, key
    # episodes.csv: the columns of `mopor eval`, one row for the one (episode, method)
    with open(tmp_path / "episodes.csv") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == tuple(COLUMNS)
        rows = list(reader)
    assert len(rows) == 1 and rows[0]["method"] == "ours" and rows[0]["episode_id"] == s["episode_id"]
    assert int(rows[0]["n_steps"]) == s["n_steps"] >= 1
    assert "SRN" in (tmp_path / "summary.md").read_text()
    # every step's path is the base's trajectory: continuous from one step to the next
    d = json.loads((tmp_path / "demo.json").read_text())
    assert d["episode_id"] == s["episode_id"] and len(d["steps"]) == s["n_steps"]
    pts = np.concatenate([np.asarray(st["path"], float).reshape(-1, 2) for st in d["steps"]])
    assert len(pts) > 10 and np.linalg.norm(np.diff(pts, axis=0), axis=1).max() < 0.2
    assert float(rows[0]["traversal_m"]) == pytest.approx(sum(st["traversal_m"] for st in d["steps"]), abs=0.01)
    # a second run into the same folder replaces the demo's files instead of refusing; --index
    # picks the episode (the same one as that row of `mopor eval`)
    s2 = run_demo(DemoArgs(out=tmp_path, split="single-room-5", seed=11, index=1, camera=64, video=False),
                  log=lambda *_: None)
    with open(tmp_path / "episodes.csv") as f:
        rows2 = list(csv.DictReader(f))
        assert len(rows2) == 1
    assert s2["episode_id"] == rows2[0]["episode_id"] == "single-room-5-s11-0001"
    assert "ego_video" not in s2["files"]
