"""Generated benchmark episodes in the simulator: the visibility labels agree with rendering,
and objects rest where the generator put them."""

import math

import gymnasium as gym
import mopor_maniskill.tasks  # noqa: F401  (registers the env)
import numpy as np
import pytest
import torch

from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.benchmark.splits import get_split
from mopor_maniskill.benchmark.validate import check_physics
from mopor_maniskill.core.visibility import OPEN_LOOK_DISTANCES_M
from mopor_maniskill.skills.scene import open_stand_distance

pytestmark = pytest.mark.sim
SAMPLE = [("multi-10-po", 0), ("multi-10-po", 1), ("multi-10-fo", 0), ("multi-20-po", 0), ("single-room-10", 0)]


@pytest.fixture(scope="module")
def envs():
    made = {}
    yield made
    for e in made.values():
        e.close()


def _env(envs, px, spec):
    if px not in envs:
        envs[px] = gym.make("MoPOR-Rearrange-v1", episode=spec.to_dict(), obs_mode="rgb+depth+segmentation",
                            camera_width=px, camera_height=px)
    return envs[px]


@pytest.mark.parametrize("split,index", SAMPLE)
def test_first_view_labels_agree_with_rendered_segmentation(envs, split, index):
    spec = generate_episode(split, 21, index)
    px = get_split(split).visibility_px
    env = _env(envs, px, spec)
    obs, _ = env.reset(options={"episode": spec})
    seg = obs["sensor_data"]["head_camera"]["segmentation"][0, ..., 0].cpu().numpy()
    ids = {v.id: k for k, v in env.unwrapped.segment_table.items() if v.kind == "object"}
    pixels = {o.id: int((seg == ids[o.id]).sum()) for o in spec.objects}
    for o in spec.objects:
        if o.observability == "visible":
            assert pixels[o.id] >= 1, f"{o.id} claimed visible but renders {pixels[o.id]} px"
        else:
            assert pixels[o.id] == 0, f"{o.id} claimed {o.observability} but renders {pixels[o.id]} px"


def test_generated_objects_rest_in_both_phases(envs):
    spec = generate_episode("multi-10-fo", 21, 0)
    env = _env(envs, 128, spec)
    assert check_physics(spec, spec.episode_id, env) == []


@pytest.mark.parametrize("split,seed,index", [("multi-10-fo", 0, 3), ("multi-20-po", 0, 2)])
def test_objects_behind_doors_render_when_the_receptacle_is_open(envs, split, seed, index):
    """Before mopor-gen/4 these episodes hid a lemon / a plum at the back of a low fridge shelf,
    1-4 px from every stand point even with the door open, so no method could ever know of it."""
    spec = generate_episode(split, seed, index)
    env = _env(envs, 128, spec)
    u = env.unwrapped
    checked = 0
    for phase in ("goal", "current"):
        for o in spec.objects:
            pl = o.goal if phase == "goal" else o.current
            rec = spec.receptacle(pl.receptacle_id)
            sf = rec.surface(pl.surface_id)
            if not (sf.enclosed and sf.link == "body"):
                continue
            env.reset(options={"episode": spec, "phase": phase})
            sid = next(k for k, v in u.segment_table.items() if v.kind == "object" and v.id == o.id)

            def stand(d, rec=rec, pl=pl):
                x, y = rec.pose.transform(0.0, -(rec.size[1] / 2 + d))
                yaw = math.atan2(pl.position[1] - y, pl.position[0] - x)
                u.agent.robot.set_qpos(torch.tensor([[x, y, yaw]], dtype=torch.float32))
                return np.array([x, y, yaw], dtype=np.float32)

            hold = stand(open_stand_distance(rec))
            u.set_receptacle_open(rec.id, 1.0)
            for _ in range(60):
                env.step(hold)
            px = []
            for d in OPEN_LOOK_DISTANCES_M:
                stand(d)
                seg = u.get_obs()["sensor_data"]["head_camera"]["segmentation"][0, ..., 0].cpu().numpy()
                px.append(int((seg == sid).sum()))
            assert max(px) >= 4, f"{o.id} ({phase}) in {rec.id}/{sf.id}: {px} px from {OPEN_LOOK_DISTANCES_M} m"
            checked += 1
    assert checked >= 3
