"""Importing ``mopor_maniskill.tasks`` (and only that) registers the env with ManiSkill and
gymnasium; ``tests/unit/test_layering.py`` checks that nothing else loads the simulator."""

import gymnasium as gym
import mopor_maniskill.tasks  # noqa: F401  (registers the env)
import pytest
from mani_skill.utils.registration import REGISTERED_ENVS

pytestmark = pytest.mark.sim


def test_importing_tasks_registers_the_env():
    assert "MoPOR-Rearrange-v1" in gym.registry
    assert "MoPOR-Rearrange-v1" in REGISTERED_ENVS
