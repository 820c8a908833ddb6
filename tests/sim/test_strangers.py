"""An object the goal-state exploration missed, standing on a known object's goal, is moved off
it once (as an obstacle: its own goal is unknown) and the row says why it failed.

Seed 53 multi-10-po episode 1: teddy_bear_0 and pillow_0 swap places. The goal list is made to
lack the teddy bear, as when the exploration misses an object; before, the pillow's place failed
on the occupied goal until its carries were given up.
"""

from __future__ import annotations

import pytest

from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.core.status import EpisodeFailure, SkillStatus
from mopor_maniskill.eval.config import EvalConfig
from mopor_maniskill.eval.episode_task import make_env
from mopor_maniskill.eval.runner import EpisodeRunner

pytestmark = [pytest.mark.sim, pytest.mark.slow]

MISSED, BLOCKED = "teddy_bear_0", "pillow_0"


def test_a_missed_object_on_a_known_goal_is_moved_off_it_once():
    spec = generate_episode("multi-10-po", 53, 1)
    config = EvalConfig(navigation="kinematic")
    env = make_env(spec, config)
    try:
        env.reset()
        runner = EpisodeRunner(env, "ours-gt", config, seed=53001)
        explore = runner.explore_goal

        def explore_missing_one():
            rep = explore()
            runner.goal_objects = tuple(o for o in runner.goal_objects if o.object_id != MISSED)
            runner.outcome.goal_missed = (MISSED,)
            return rep

        runner.explore_goal = explore_missing_one
        out = runner.run()
    finally:
        env.close()
    moves = [s for s in out.steps if s.object_id == MISSED]
    assert len(moves) == 1 and moves[0].kind == "buffer" and moves[0].success, moves
    placed = [s for s in out.steps if s.object_id == BLOCKED and s.kind == "pick-place" and s.success]
    assert placed and placed[0].index > moves[0].index
    assert runner.wm.object(BLOCKED).status == "done"
    assert out.failure is EpisodeFailure.GOAL_MISSED and MISSED in out.error


def test_an_occupant_named_by_a_failed_place_is_taken_as_seen_there(monkeypatch):
    # seed 53 multi-10-po episode 0: cereal_box_0 starts on lemon_0's goal. Current-state
    # perception is made blind to the cereal box (a thin, dark object the views do not resolve);
    # the lemon's place fails on it, and the named occupant is then known to stand there
    # (Algorithm 1, 18-19) instead of being searched for in every receptacle of the house.
    import mopor_maniskill.eval.runner as runner_module

    hidden, blocked = "cereal_box_0", "lemon_0"
    spec = generate_episode("multi-10-po", 53, 0)
    config = EvalConfig(navigation="kinematic")
    env = make_env(spec, config)
    try:
        env.reset()
        runner = EpisodeRunner(env, "ours-gt", config, seed=53000)

        class Blind(runner_module.Perceiver):
            def __init__(self, *a, **k):
                super().__init__(*a, **k)
                objects = self.memory.objects
                self.memory.objects = lambda: tuple(e for e in objects() if e.object_id != hidden)

        monkeypatch.setattr(runner_module, "Perceiver", Blind)  # the goal perceiver is built already
        out = runner.run()
    finally:
        env.close()
    occupied = [s for s in out.steps if s.object_id == blocked and SkillStatus.TARGET_OCCUPIED in s.failures]
    assert occupied, "the lemon's place never met the cereal box"
    after = [s for s in out.steps if s.index > occupied[0].index]
    assert any(s.object_id == hidden and s.kind in ("pick-place", "buffer") and s.success for s in after)
    assert not any(s.kind == "search" and s.object_id == hidden for s in after)
    assert runner.wm.object(blocked).status == "done"
