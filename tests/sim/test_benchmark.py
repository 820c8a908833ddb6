"""Generated benchmark episodes in the simulator: the visibility labels agree with rendering,
and objects rest where the generator put them."""

import gymnasium as gym
import pytest

import mopor_maniskill  # noqa: F401
from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.benchmark.splits import get_split
from mopor_maniskill.benchmark.validate import check_physics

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
