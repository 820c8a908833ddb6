"""A base that no longer moves ends the run with an error that says so.

Seed 41 multi-20-po ep 14, ours-gt: the base wedged against a wardrobe at step 27 and the next
63 steps, each a drive that stopped short, moved it 0 m until the step limit.
"""

from __future__ import annotations

from types import SimpleNamespace

from mopor_maniskill.eval.runner import STUCK_STEPS, EpisodeRunner, StepRecord


def _runner(poses):
    """The runner state ``_note_stall`` reads; ``poses`` are the base poses after each step."""
    it = iter(poses)
    return SimpleNamespace(_stalls=0, _stall_pose=None, _stuck="", _pose=lambda: next(it),
                           u=SimpleNamespace(agent_contacts=lambda: ("bedroom_0/wardrobe_0",)))


def _short(i: int) -> StepRecord:
    return StepRecord(i, "search", "cup_0", "kitchen_0/counter_0", False,
                      "stopped 1.11 m short of 'kitchen_0/counter_0'", 0.0)


def test_steps_that_stop_short_in_place_end_the_run_naming_what_the_base_touches():
    r = _runner([(3.822, 7.276, -1.36)] * STUCK_STEPS)
    for i in range(STUCK_STEPS - 1):
        EpisodeRunner._note_stall(r, _short(i))
        assert r._stuck == ""
    EpisodeRunner._note_stall(r, _short(STUCK_STEPS))
    assert r._stuck.startswith("base stuck at (3.82, 7.28)")
    assert "bedroom_0/wardrobe_0" in r._stuck


def test_a_base_that_still_moves_is_not_stuck():
    r = _runner([(1.0 + 0.5 * k, 2.0, 0.0) for k in range(2 * STUCK_STEPS)])
    for i in range(2 * STUCK_STEPS):
        EpisodeRunner._note_stall(r, _short(i))
    assert r._stuck == "" and r._stalls == 1


def test_a_step_that_succeeds_or_fails_otherwise_resets_the_count():
    r = _runner([(3.822, 7.276, 0.0)] * (2 * STUCK_STEPS))
    occupied = StepRecord(0, "pick-place", "cup_0", "goal", False, "place: target is occupied by mug_0", 0.5)
    for i in range(STUCK_STEPS - 1):
        EpisodeRunner._note_stall(r, _short(i))
    EpisodeRunner._note_stall(r, occupied)
    assert r._stalls == 0
    for i in range(STUCK_STEPS - 1):
        EpisodeRunner._note_stall(r, _short(i))
    assert r._stuck == ""
