"""The main job runs end to end (shortened: one room, small camera) and writes what it promises."""

import json

import pytest

from mopor_maniskill.commands.demo import DemoArgs, run_demo

pytestmark = pytest.mark.sim


def test_demo_writes_pictures_and_videos(tmp_path):
    s = run_demo(DemoArgs(out=tmp_path, camera=64, max_rooms_toured=1, n_objects=6))
    for key in ("topdown_map", "ego_rgb", "ego_depth", "ego_segmentation", "topdown_render", "tour_path",
                "ego_video", "topdown_video"):
        assert (tmp_path / s["files"][key].split("/")[-1]).stat().st_size > 200, key
    assert s["rooms_toured"] == 1 and s["travelled_m"] > 0
    # the base really moved along the planned path (measured from base poses)
    assert abs(s["travelled_m"] - s["planned_path_m"]) <= 0.1 * s["planned_path_m"] + 0.1
    assert json.loads((tmp_path / "demo.json").read_text())["episode_id"] == s["episode_id"]
