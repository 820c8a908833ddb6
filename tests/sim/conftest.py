"""Fixtures of the simulator tests."""

import pytest


@pytest.fixture
def make_small_env():
    """A factory of small MoPOR-Rearrange-v1 envs in ``pd_base_pos`` (layout seed 3, 32² camera,
    reset with seed 0, frames rendered only when asked for)."""
    import gymnasium as gym
    import mopor_maniskill.tasks  # noqa: F401  (registers the env)

    def make():
        env = gym.make("MoPOR-Rearrange-v1", obs_mode="rgb+depth+segmentation", control_mode="pd_base_pos",
                       layout_seed=3, camera_width=32, camera_height=32)
        env.reset(seed=0)
        env.unwrapped.render_sensors_on_step = False
        return env

    return make
