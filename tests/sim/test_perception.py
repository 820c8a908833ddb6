"""Perception in MoPOR-Rearrange-v1: goal-state exploration builds O and R in gt and rgbd mode,
and the current view gives O^V, O^~V and M^R."""

from __future__ import annotations

import gymnasium as gym
import mopor_maniskill.tasks  # noqa: F401  (registers the env)
import numpy as np
import pytest
import torch

from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.core.default_episode import default_episode
from mopor_maniskill.core.world_model import ObjectEntry, WorldModel
from mopor_maniskill.perception import (
    CameraFrame,
    PerceptionConfig,
    compare_entries,
    current_state,
    detect,
    surfaces_of,
)
from mopor_maniskill.skills.explore import explore
from mopor_maniskill.skills.primitives import Perceiver, SkillContext
from mopor_maniskill.skills.scene import gt_boxes

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def explored():
    torch.set_num_threads(1)
    spec = default_episode(0)
    env = gym.make("MoPOR-Rearrange-v1", episode=spec.to_dict(), obs_mode="rgb+depth+segmentation",
                   control_mode="pd_base_pos", camera_width=128, camera_height=128)
    env.reset(options={"phase": "goal"})
    gt, rgbd = Perceiver(PerceptionConfig(mode="gt"), spec), Perceiver(PerceptionConfig(mode="rgbd"), spec)
    ctx = SkillContext(env, perceivers=[gt, rgbd])
    report = explore(ctx)
    yield env, spec, gt, rgbd, report
    env.close()


def _goal_reference(spec):
    return [ObjectEntry(o.id, o.category, o.goal.position, Box3D(tuple(o.goal.position), tuple(o.size), o.goal.yaw))
            for o in spec.objects]


def test_exploration_recovers_every_goal_object_in_gt_mode(explored):
    _env, spec, gt, _, report = explored
    assert report.n_failed == 0, [r.reason for r in report.results if not r.success]
    err = compare_entries(gt.memory.objects(), _goal_reference(spec))
    assert err.missed == () and err.mean_centroid_error_m < 1e-3 and err.wrong_labels == ()
    recs = {r.receptacle_id: r for r in gt.memory.receptacles()}
    assert set(recs) == {r.id for r in spec.receptacles}
    rooms = {r.id: r.type for r in spec.layout.rooms}
    for r in spec.receptacles:
        assert recs[r.id].label == f"{rooms[r.room]}|{r.category}" and recs[r.id].articulated == r.articulated


def test_rgbd_exploration_finds_90_percent_within_10_cm(explored):
    _, spec, gt, rgbd, _ = explored
    err = compare_entries(rgbd.memory.objects(), _goal_reference(spec))
    print("rgbd vs goal truth:", err.summary())
    print("rgbd vs gt mode:", compare_entries(rgbd.memory.objects(), gt.memory.objects()).summary())
    assert err.recall >= 0.9
    assert err.mean_centroid_error_m <= 0.10
    assert err.mean_box_iou > 0.3


def test_current_view_gives_visible_unseen_and_free_space(explored):
    env, spec, gt, _, _ = explored
    obs, _ = env.reset()
    frame = CameraFrame.from_obs(obs)
    dets = [d for d in detect(frame, env.unwrapped.segment_table, PerceptionConfig(mode="gt"), gt_boxes=gt_boxes(env))
            if d.kind == "object"]
    seen = [ObjectEntry(d.instance_id, d.label, d.box.center, d.box) for d in dets]
    goal = gt.memory.objects()
    cs = current_state(goal, seen, surfaces_of(spec))
    ids_in_view = {env.unwrapped.segment_table[int(s)].id for s in np.unique(frame.segmentation)
                   if int(s) in env.unwrapped.segment_table and env.unwrapped.segment_table[int(s)].kind == "object"}
    assert {o.object_id for o in cs.visible} <= ids_in_view
    assert {o.object_id for o in cs.visible} | {o.object_id for o in cs.unseen} == {o.id for o in spec.objects}
    assert not {o.object_id for o in cs.visible} & {o.id for o in spec.objects if o.observability == "fo"}
    # M^R: free cells exclude the footprints of the objects on open surfaces in the current state
    wm = WorldModel.from_goal_state(tuple(obs["extra"]["base_pose"][0].tolist()), goal, gt.memory.receptacles(),
                                    free_space=cs.free_space).with_observations(seen)
    assert len(wm.visible) + sum(o.status == "done" for o in wm.objects) == len(seen)
    assert 0.0 < cs.free_space.free_fraction <= 1.0
