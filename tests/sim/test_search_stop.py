"""Algorithm 1, lines 18-19, in the simulator: a search ends at the first view that shows the sought object."""

from __future__ import annotations

import math

import gymnasium as gym
import mopor_maniskill.tasks  # noqa: F401  (registers the env)
import pytest
import torch

from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.perception import PerceptionConfig
from mopor_maniskill.skills.coverage import SurfaceCoverage
from mopor_maniskill.skills.primitives import Perceiver, SkillContext
from mopor_maniskill.skills.search import search_receptacle

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def env():
    torch.set_num_threads(1)
    spec = generate_episode("multi-10-po", 311, 0)
    e = gym.make("MoPOR-Rearrange-v1", episode=spec.to_dict(), obs_mode="rgb+depth+segmentation",
                 control_mode="pd_base_pos", camera_width=128, camera_height=128)
    yield e
    e.close()


def _search(env, with_stop: bool):
    env.reset(options={"phase": "current"})
    spec = env.unwrapped.episode_spec
    perceiver = Perceiver(PerceptionConfig(mode="gt"), spec)
    ctx = SkillContext(env, perceivers=[perceiver])
    ctx.coverage = SurfaceCoverage(env)
    start = env.unwrapped.agent.base_pose2d()[0]
    # the object in the first view on an open-top receptacle nearest to the start, searched for where it is
    on_open = [o for o in spec.objects if o.observability == "visible"
               and not spec.receptacle(o.current.receptacle_id).articulated]
    obj = min(on_open, key=lambda o: math.dist(o.current.position[:2], start[:2]))
    rec = spec.receptacle(obj.current.receptacle_id)
    mem = perceiver.memory
    stop = (lambda: obj.id in mem.seen("object")) if with_stop else None
    results, _ = search_receptacle(ctx, rec, (obj.id,), lambda: obj.id in mem.seen("object"), stop=stop)
    return obj.id, results, mem


def test_a_search_ends_at_the_first_view_that_shows_the_sought_object(env):
    oid, results, mem = _search(env, with_stop=True)
    assert oid in mem.seen("object")
    assert results[-1].detail.get("stopped")
    assert all(not r.detail.get("stopped") for r in results[:-1])  # nothing ran after the stop
    metres = sum(r.traversal_m for r in results)
    oid2, full, mem2 = _search(env, with_stop=False)
    assert oid2 == oid and oid in mem2.seen("object")
    assert len(full) > len(results) and not any(r.detail.get("stopped") for r in full)
    assert sum(r.traversal_m for r in full) > metres  # without the stop every look is driven to the end
