"""At run time the agent side reads nothing of the episode spec
(docs/design.md, "Agent side and skills"): ``ours`` with perceived maps runs one episode while the env's spec raises on any
attribute read made from an agent-side module (the skills, the env, the scorer and
``eval/privileged.py`` read it as before)."""

from __future__ import annotations

import sys
import types

import pytest

from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.eval.episode_task import make_env
from mopor_maniskill.eval.runner import EpisodeRunner
from mopor_maniskill.eval.task import EvalConfig

pytestmark = [pytest.mark.sim, pytest.mark.slow]

AGENT_SIDE = ("mopor_maniskill.eval.runner", "mopor_maniskill.eval.resolution", "mopor_maniskill.eval.searchers",
              "mopor_maniskill.core.belief", "mopor_maniskill.core.world_model", "mopor_maniskill.core.planning",
              "mopor_maniskill.core.agent_episode", "mopor_maniskill.policies")


class AgentReadSpec(AssertionError):
    """An agent-side module read the episode spec."""


class GuardedSpec:
    """The spec, for every reader but the agent side: an attribute read made from an agent-side
    module is recorded and raises."""

    def __init__(self, spec):
        object.__setattr__(self, "_spec", spec)
        object.__setattr__(self, "reads", [])

    def __getattr__(self, name):
        caller = sys._getframe(1)
        module = caller.f_globals.get("__name__", "")
        if module.startswith(AGENT_SIDE):
            where = f"{module}:{caller.f_lineno} read spec.{name}"
            self.reads.append(where)
            raise AgentReadSpec(where)
        return getattr(self._spec, name)


def _guarded_env(spec):
    env = make_env(spec, CONFIG)
    env.reset()
    guard = GuardedSpec(spec)
    env.unwrapped._spec = guard
    return env, guard


CONFIG = EvalConfig(maps="perceived")


def test_the_guard_catches_a_read_from_an_agent_side_module():
    guard = GuardedSpec(generate_episode("single-room-5", 11, 2))
    assert len(guard.objects) == 5  # a test module may read it
    def read(spec):
        return spec.objects

    # the same code as if it were the runner's: its frame's module is the agent side
    as_runner = types.FunctionType(read.__code__, {"__name__": "mopor_maniskill.eval.runner"})
    with pytest.raises(AgentReadSpec, match=r"eval.runner:\d+ read spec.objects"):
        as_runner(guard)
    assert len(guard.reads) == 1


def test_ours_with_perceived_maps_runs_an_episode_without_reading_the_spec():
    spec = generate_episode("single-room-5", 11, 2)
    env, guard = _guarded_env(spec)
    try:
        runner = EpisodeRunner(env, "ours", CONFIG, seed=1)
        out = runner.run()
    finally:
        env.close()
    assert guard.reads == []
    assert "crash" not in out.error, out.error
    assert runner.agent.maps == "perceived" and runner.agent.occupancy is not runner.ctx.grid
    assert out.success, out.error  # the episode the eval tests solve with privileged maps
