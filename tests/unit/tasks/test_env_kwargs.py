"""gym.make("MoPOR-Rearrange-v1", ...) refuses a bad kwarg up front with a ValueError naming it.

No simulator: every check runs before ManiSkill's ``BaseEnv.__init__``, which these tests
replace with one that fails, so a check that came too late (or not at all) shows up as that
failure rather than as a numpy or SAPIEN error from scene building.
"""

from __future__ import annotations

import gymnasium as gym
import mopor_maniskill.tasks  # noqa: F401  (registers the env)
import numpy as np
import pytest
from mani_skill.envs.sapien_env import BaseEnv
from mopor_maniskill.tasks.envs.env_kwargs import MAX_OBJECTS, EnvKwargError

ENV_ID = "MoPOR-Rearrange-v1"


class SimulatorTouched(Exception):
    pass


@pytest.fixture(autouse=True)
def no_simulator(monkeypatch):
    def refuse(self, *args, **kwargs):
        raise SimulatorTouched("BaseEnv.__init__ reached: the kwargs passed the checks")

    monkeypatch.setattr(BaseEnv, "__init__", refuse)


BAD_KWARGS = [
    ("n_objects", -1, "1 to"),
    ("n_objects", 0, "1 to"),
    ("n_objects", MAX_OBJECTS + 1, f"to {MAX_OBJECTS}"),
    ("n_objects", 2.5, "an int"),
    ("n_rooms", 0, ">= 1"),
    ("n_rooms", "4", "an int"),
    ("camera_width", 0, ">= 1"),
    ("camera_height", -8, ">= 1"),
    ("camera_width", True, "an int"),
    ("layout_seed", -1, ">= 0"),
    ("asset_tier", "fancy", "primitive"),
    ("robot_uids", "panda", "mopor_base"),
    ("robot_uids", "no_such_robot", "mopor_base"),
    ("obs_mode", "rgbdd", "rgb+depth+segmentation"),
    ("obs_mode", "any_textures", "combination"),
    ("obs_mode", "rgb+rgb", "combination"),
    ("obs_mode", "state+state_dict", "at least one texture"),
    ("control_mode", "pd_joint_pos", "pd_base_pos"),
    ("num_envs", 4, "1"),
    ("reconfiguration_freq", -1, ">= 0"),
    ("reconfiguration_freq", 0.5, "an int"),
    ("render_mode", "fancy", "rgb_array"),
    ("reward_mode", "bogus", "dense"),
]


@pytest.mark.parametrize(("kwarg", "value", "allowed"), BAD_KWARGS,
                         ids=[f"{k}={v!r}" for k, v, _ in BAD_KWARGS])
def test_bad_kwarg_names_itself_and_its_range(kwarg, value, allowed):
    with pytest.raises(EnvKwargError) as e:
        gym.make(ENV_ID, **{kwarg: value})
    assert isinstance(e.value, ValueError)
    assert e.value.kwarg == kwarg and e.value.value == value
    assert kwarg in str(e.value) and allowed in e.value.allowed


def test_bad_sensor_configs_size_is_named():
    with pytest.raises(EnvKwargError) as e:
        gym.make(ENV_ID, sensor_configs={"width": 0})
    assert e.value.kwarg == "sensor_configs['width']"


BAD_CAMERA_CONFIGS = [
    ("human_render_camera_configs", {"width": 0}, "human_render_camera_configs['width']"),
    ("human_render_camera_configs", {"top_down": {"height": -2}}, "human_render_camera_configs['top_down']['height']"),
    ("viewer_camera_configs", {"width": 1.5}, "viewer_camera_configs['width']"),
    ("sensor_configs", {"fov": -1.0}, "sensor_configs['fov']"),
    ("sensor_configs", {"fov": 4.0}, "sensor_configs['fov']"),
    ("sensor_configs", {"near": 0.0}, "sensor_configs['near']"),
    ("sensor_configs", {"near": 1.0, "far": 0.5}, "sensor_configs['far']"),
    ("sensor_configs", {"base_camera": {"fov": float("nan")}}, "sensor_configs['base_camera']['fov']"),
    ("sensor_configs", "wide", "sensor_configs"),
]


@pytest.mark.parametrize(("kwarg", "value", "named"), BAD_CAMERA_CONFIGS,
                         ids=[f"{k}={v!r}" for k, v, _ in BAD_CAMERA_CONFIGS])
def test_bad_camera_config_is_named_before_the_simulator(kwarg, value, named):
    with pytest.raises(EnvKwargError) as e:
        gym.make(ENV_ID, **{kwarg: value})
    assert e.value.kwarg == named


def test_more_objects_than_fit_names_n_objects_before_the_simulator():
    # 79 categories exist, but one room has free surfaces for far fewer of them
    with pytest.raises(EnvKwargError) as e:
        gym.make(ENV_ID, n_rooms=1, n_objects=MAX_OBJECTS)
    assert e.value.kwarg == "n_objects" and "1-room" in e.value.allowed


@pytest.mark.parametrize("kwargs", [
    {},
    {"n_objects": np.int64(3), "n_rooms": 2, "layout_seed": np.int32(4)},
    {"obs_mode": "rgb+depth+segmentation", "control_mode": "pd_base_pos", "camera_width": 64},
    {"obs_mode": "rgb+normal+state"},
    {"obs_mode": None, "control_mode": None, "num_envs": 1},
    {"render_mode": "rgb_array", "human_render_camera_configs": {"width": 320, "height": 320}},
    {"reward_mode": "sparse", "reconfiguration_freq": 1, "sensor_configs": {"fov": 1.2, "near": 0.01, "far": 20}},
])
def test_good_kwargs_reach_the_simulator(kwargs):
    with pytest.raises(SimulatorTouched):
        gym.make(ENV_ID, **kwargs)
