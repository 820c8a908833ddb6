"""MoPOR-Rearrange-v1 held to the conventions ManiSkill's own tests hold its tasks to.

Every obs mode the env lists constructs, resets and takes random steps (numpy through
CPUGymWrapper, batched tensors without it), NaN actions raise ``ValueError``, seeded resets
repeat, ``get_state_dict``/``set_state_dict`` restores the observation, and a machine without
CUDA renders on the CPU without ManiSkill warning that rendering might be disabled.
Small camera, a 2-room 3-object episode and a few steps, so each test takes about a second
once the renderer has started (the env keeps it warm between envs).
"""

from __future__ import annotations

import gc
import logging

import gymnasium as gym
import mopor_maniskill.tasks  # noqa: F401  (registers the env)
import numpy as np
import pytest
import torch
from mani_skill.utils.logging_utils import logger as mani_skill_logger
from mani_skill.utils.wrappers.gymnasium import CPUGymWrapper
from mopor_maniskill.tasks.agents.mobile_base import CONTROL_MODES
from mopor_maniskill.tasks.envs.rearrange import MoPORRearrangeEnv
from mopor_maniskill.tasks.envs.render_backend import warm_render_devices

from mopor_maniskill.core.default_episode import default_episode

pytestmark = pytest.mark.sim
ENV_ID = "MoPOR-Rearrange-v1"
W, H = 32, 24
#: Every mode the env lists; "any_textures" is ManiSkill's marker for "any '+'-combination of
#: textures", covered by the two combinations below.
LISTED_MODES = tuple(m for m in MoPORRearrangeEnv.SUPPORTED_OBS_MODES if m != "any_textures")
TEXTURE_COMBINATIONS = ("rgb+normal", "depth+segmentation+state")


@pytest.fixture(scope="module")
def spec():
    return default_episode(0, n_rooms=2, n_objects=3)


def _make(spec, **kw):
    return gym.make(ENV_ID, episode=spec.to_dict(), camera_width=W, camera_height=H, **kw)


def _leaves(tree):
    if isinstance(tree, dict):
        for v in tree.values():
            yield from _leaves(v)
    else:
        yield tree


def _assert_obs_equal(a, b, key=""):
    """Images and segmentation exactly; float state (poses, camera matrices) to 1e-5: a pose
    restored through set_state_dict may differ from the stepped one in the last bits (float32
    camera matrices by 1.4e-6 at 4 m), and so
    depth (whole millimetres) by 1 mm where a pixel's depth lies on a millimetre boundary (2 of 20
    random action sequences: 8 pixels of 768)."""
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _assert_obs_equal(a[k], b[k], k)
        return
    a = a.cpu().numpy() if torch.is_tensor(a) else np.asarray(a)
    b = b.cpu().numpy() if torch.is_tensor(b) else np.asarray(b)
    if np.issubdtype(a.dtype, np.floating):
        assert a.shape == b.shape and np.allclose(a, b, rtol=0, atol=1e-5)
    elif key == "depth":
        assert a.shape == b.shape and np.abs(a.astype(np.int64) - b.astype(np.int64)).max() <= 1
    else:
        assert np.array_equal(a, b)


def _object_positions(env) -> np.ndarray:
    u = env.unwrapped
    return np.stack([u.object_positions()[o.id] for o in u.episode_spec.objects])


@pytest.mark.parametrize("obs_mode", LISTED_MODES + TEXTURE_COMBINATIONS)
def test_obs_mode_steps_through_cpu_gym_wrapper(spec, obs_mode):
    env = CPUGymWrapper(_make(spec, obs_mode=obs_mode))
    try:
        struct = env.base_env.obs_mode_struct
        obs, info = env.reset(seed=0)
        for _ in range(3):
            obs, rew, terminated, truncated, info = env.step(env.action_space.sample())
            assert all(isinstance(x, (np.ndarray, bool, float, int)) for x in _leaves(obs))
            assert all(isinstance(x, (np.ndarray, bool, float, int)) for x in _leaves(info))
            assert isinstance(rew, float) and isinstance(terminated, bool) and isinstance(truncated, bool)
        if obs_mode == "none":
            assert obs == {}
            return
        assert env.observation_space.contains(obs)
        n = len(spec.objects)
        if obs_mode == "pointcloud":
            pc = obs["pointcloud"]
            assert pc["xyzw"].shape == (W * H, 4) and pc["rgb"].shape == (W * H, 3)
            assert pc["segmentation"].shape == (W * H, 1) and pc["segmentation"].dtype == np.int16
        elif obs_mode == "sensor_data":  # the shader's raw textures
            cam = obs["sensor_data"]["head_camera"]
            assert cam and all(t.shape[:2] == (H, W) for t in cam.values())
        elif isinstance(obs, dict):
            cam = obs.get("sensor_data", {}).get("head_camera", {})
            for texture, channels, dtype in (("rgb", 3, np.uint8), ("depth", 1, np.int16),
                                             ("segmentation", 1, np.int16)):
                if getattr(struct.visual, texture):
                    assert cam[texture].shape == (H, W, channels) and cam[texture].dtype == dtype
        if struct.visual.rgb or struct.visual.depth or struct.visual.segmentation:
            param = obs["sensor_param"]["head_camera"]
            assert param["extrinsic_cv"].shape == (3, 4) and param["intrinsic_cv"].shape == (3, 3)
            assert param["cam2world_gl"].shape == (4, 4)
        if struct.state:  # flat: agent and extras, the objects' positions last
            state = obs["state"] if isinstance(obs, dict) else obs
            assert state.ndim == 1
            assert np.allclose(state[-3 * n:], _object_positions(env).ravel(), atol=1e-6)
        if struct.state_dict:
            assert {"agent", "extra"} <= obs.keys()
            assert obs["extra"]["base_pose"].shape == (3,)
            assert np.allclose(obs["extra"]["object_positions"], _object_positions(env), atol=1e-6)
    finally:
        env.close()


def test_gym_make_without_kwargs_gives_batched_state_tensors():
    env = gym.make(ENV_ID, max_episode_steps=3)
    try:
        obs, _ = env.reset(seed=0)
        assert env.unwrapped.obs_mode == "state" and env.unwrapped.control_mode == CONTROL_MODES[0]
        assert tuple(env.unwrapped.agent.supported_control_modes) == CONTROL_MODES
        assert torch.is_tensor(obs) and obs.ndim == 2 and obs.shape[0] == 1
        for t in range(3):
            obs, rew, terminated, truncated, info = env.step(env.action_space.sample())
            assert all(torch.is_tensor(x) and x.shape == (1,) for x in (rew, terminated, truncated))
            assert torch.is_tensor(info["success"])
        assert bool(truncated[0])  # the time limit, as a tensor
    finally:
        env.close()


def test_nan_action_raises_value_error(spec):
    env = _make(spec, obs_mode="state_dict")
    try:
        env.reset(seed=0)
        with pytest.raises(ValueError):
            env.step(env.action_space.sample() * np.nan)
    finally:
        env.close()


def test_seeded_reset_repeats_the_episode_and_observation():
    # no episode given: the reset seed picks the default episode, then the first frame follows
    env = gym.make(ENV_ID, n_rooms=2, n_objects=3, obs_mode="rgb+depth+segmentation+state_dict",
                   camera_width=W, camera_height=H)
    try:
        obs, _ = env.reset(seed=5)
        for _ in range(5):
            env.step(env.action_space.sample())
        again, _ = env.reset(seed=5)
        _assert_obs_equal(obs, again)
        env.reset(seed=6)
        again, _ = env.reset(seed=5)
        _assert_obs_equal(obs, again)
    finally:
        env.close()


def test_state_dict_round_trip_restores_the_observation(spec):
    env = _make(spec, obs_mode="rgb+depth+segmentation+state_dict")
    try:
        u = env.unwrapped
        env.reset(seed=0)
        env.action_space.seed(3)  # a sequence that ends with depth pixels on a millimetre boundary
        for _ in range(5):
            env.step(env.action_space.sample())
        state = u.get_state_dict()
        obs = u.get_obs()
        for _ in range(20):
            env.step(env.action_space.sample())
        u.set_state_dict(state)
        _assert_obs_equal(obs, u.get_obs())
    finally:
        env.close()


class _Records(logging.Handler):
    def __init__(self):
        super().__init__(logging.WARNING)
        self.records: list[logging.LogRecord] = []

    def emit(self, record):
        self.records.append(record)


def test_default_render_device_renders_without_warning(spec, capfd):
    """ManiSkill's default asks for a CUDA renderer and, without CUDA, warns on every env that
    rendering might be disabled; the env picks the device itself, so nothing is warned."""
    handler = _Records()
    mani_skill_logger.addHandler(handler)  # ManiSkill's logger does not propagate to the root
    try:
        env = _make(spec, obs_mode="rgb")
        try:
            obs, _ = env.reset(seed=0)
            obs, *_ = env.step(env.action_space.sample())
            rendered = obs["sensor_data"]["head_camera"]["rgb"]
            assert int(rendered.max()) > 0  # rendering is on
        finally:
            env.close()
    finally:
        mani_skill_logger.removeHandler(handler)
    assert [r.getMessage() for r in handler.records] == []
    assert "WARNING" not in capfd.readouterr().err


def test_renderer_stays_warm_after_the_env_is_closed(spec):
    """The next env must not recompile the shaders (tens of seconds on lavapipe): a RenderSystem
    on the env's device outlives the env."""
    env = _make(spec, obs_mode="rgb")
    device = repr(env.unwrapped._render_device)
    env.reset(seed=0)
    env.close()
    del env
    gc.collect()
    assert device in warm_render_devices()


def test_explicit_render_backend_is_kept(spec):
    env = _make(spec, obs_mode="state_dict", render_backend="none")
    try:
        env.reset(seed=0)
        env.step(env.action_space.sample())
        assert env.unwrapped.backend.render_backend == "none"
        assert env.unwrapped.backend.render_device is None
    finally:
        env.close()


def test_module_prefixed_id_makes_the_env():
    """``gym.make("mopor_maniskill.tasks:MoPOR-Rearrange-v1")``: gymnasium imports the module
    before the id is looked up, so the env needs no import of its own (and no entry point)."""
    env = gym.make(f"mopor_maniskill.tasks:{ENV_ID}", obs_mode="none", n_rooms=2, n_objects=3)
    try:
        env.reset(seed=0)
        assert isinstance(env.unwrapped, MoPORRearrangeEnv)
    finally:
        env.close()
