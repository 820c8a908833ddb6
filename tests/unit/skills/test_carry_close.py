"""A carry whose place succeeded is not undone by a door that will not shut again.

``carry`` is driven with stand-in skills (no simulator): the sequence of skill calls is the
contract under test.
"""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from mopor_maniskill.core.status import SkillStatus
from mopor_maniskill.core.world_model import SkillResult
from mopor_maniskill.skills import carry


def _ok(name):
    return lambda *a, **k: SkillResult(name, True)


@pytest.fixture
def fake_skills(monkeypatch):
    calls = []

    def rec(name, result):
        def f(*a, **k):
            calls.append(name)
            return result(*a, **k)
        return f

    monkeypatch.setattr(carry, "support_of", lambda env, oid: None)  # picked from an open surface
    monkeypatch.setattr(carry, "is_enclosure_open", lambda env, rid, sid: True)
    monkeypatch.setattr(carry, "open_stand_distance", lambda rec, *a: 0.9)
    monkeypatch.setattr(carry, "open_for", lambda run, rid, sid, sought: ("door_0_joint",))
    monkeypatch.setattr(carry, "navigate_to_place", rec("navigate_to_place", _ok("navigate")))
    monkeypatch.setattr(carry, "navigate", rec("navigate", _ok("navigate")))
    # the back-offs round the open doors are drives like any other here
    monkeypatch.setattr(carry, "navigate_round_doors",
                        lambda ctx, rid, distance_m, sought=(): carry.navigate(ctx, rid, sought=sought, distance_m=distance_m))
    monkeypatch.setattr(carry, "pick", rec("pick", _ok("pick")))
    state = SimpleNamespace(calls=calls, close_ok=[True], place_ok=True)

    def close(*a, **k):  # the n-th close attempt succeeds as state.close_ok[n] says (last repeats)
        n = min(calls.count("close") - 1, len(state.close_ok) - 1)
        ok = state.close_ok[n]
        return SkillResult("close", ok, "" if ok else "stopped at [0.74]",
                           status=None if ok else SkillStatus.JOINT_STALLED)

    monkeypatch.setattr(carry, "close_receptacle", rec("close", close))
    monkeypatch.setattr(carry, "place", rec(
        "place", lambda *a, **k: SkillResult("place", state.place_ok, "" if state.place_ok else "fell off",
                                      status=None if state.place_ok else SkillStatus.PLACE_OFF_TARGET)))
    ctx = SimpleNamespace(env=None, spec=SimpleNamespace(receptacle=lambda rid: None))
    return state, carry.SkillRun(ctx)


def _carry(run):
    return carry.carry(run, "peach_0", ("kitchen_0/fridge_0", "inside_2"), lambda: (8.4, 6.4, 1.2), 0.0)


def test_close_after_place_is_attempted(fake_skills):
    state, run = fake_skills
    assert _carry(run) == ""
    assert state.calls[-3:] == ["place", "navigate", "close"]


def test_a_stalled_close_is_retried_from_further_back(fake_skills):
    state, run = fake_skills
    state.close_ok = [False, True]
    assert _carry(run) == ""
    assert state.calls[-5:] == ["place", "navigate", "close", "navigate", "close"]


def test_a_back_off_that_stops_short_still_tries_the_close_from_where_it_stopped(fake_skills, monkeypatch):
    """Regression: on multi-10-po seed 2727 episode 2 a kitchen island stood behind the close
    stand of a cabinet; the door was left open and walled every method's base in against the
    island, the oracle's too."""
    state, run = fake_skills
    drives = []

    def back_off(ctx, rid, distance_m, sought=()):
        drives.append(distance_m)
        state.calls.append("back off")
        return SkillResult("navigate", len(drives) > 1, "" if len(drives) > 1 else "stopped 0.44 m short",
                           status=None if len(drives) > 1 else SkillStatus.NAV_SHORT)

    monkeypatch.setattr(carry, "navigate_round_doors", back_off)
    assert _carry(run) == ""
    assert state.calls[-3:] == ["place", "back off", "close"]


def test_close_failure_after_place_leaves_the_door_open_not_the_carry_failed(fake_skills):
    state, run = fake_skills
    state.close_ok = [False]
    note = _carry(run)
    assert "close" in note and "0.74" in note
    assert state.calls.count("close") == 2
    assert [r.skill for r in run.results][-1] == "close" and not run.results[-1].success


def test_failed_place_still_fails_the_carry_and_shuts_the_door_it_opened(fake_skills):
    state, run = fake_skills
    state.place_ok = False
    with pytest.raises(carry.CarryFailed, match="fell off"):
        _carry(run)
    # a door left open is found open by later carries, which then never close it
    assert state.calls[-3:] == ["place", "navigate", "close"]


def test_a_stalled_close_after_a_failed_place_reports_the_place(fake_skills):
    state, run = fake_skills
    state.place_ok, state.close_ok = False, [False]
    with pytest.raises(carry.CarryFailed, match="fell off"):
        _carry(run)
    assert state.calls.count("close") == 1


def test_a_failed_place_closes_the_door_it_found_open_and_nothing_on_an_open_surface(fake_skills, monkeypatch):
    state, run = fake_skills
    monkeypatch.setattr(carry, "open_for", lambda run, rid, sid, sought: ())  # found open (or never shut)
    monkeypatch.setattr(carry, "enclosure_joints", lambda spec, rid, sid: ())  # an open surface
    state.place_ok = False
    with pytest.raises(carry.CarryFailed, match="fell off"):
        _carry(run)
    assert "close" not in state.calls
    monkeypatch.setattr(carry, "enclosure_joints", lambda spec, rid, sid: ("door_0_joint",))  # a door left open
    state.calls.clear()
    with pytest.raises(carry.CarryFailed, match="fell off"):
        _carry(run)
    assert state.calls[-3:] == ["place", "navigate", "close"]


# ------------------------------------------------------------------ stash after a failed carry
@pytest.fixture
def stash_skills(monkeypatch):
    calls = []
    state = SimpleNamespace(calls=calls, buffer=("living_room_0/side_table_0", "top", (1.0, 2.0, 0.5)),
                            drive_ok=True, place_ok=True)
    monkeypatch.setattr(carry, "find_buffer", lambda ctx, oid, near_xy: state.buffer)

    def drive(ctx, dst, xyz):
        calls.append(("navigate", dst))
        return SkillResult("navigate", state.drive_ok, "" if state.drive_ok else "stopped 0.3 m short",
                           status=None if state.drive_ok else SkillStatus.NAV_SHORT)

    def put(ctx, oid, xyz, yaw):
        calls.append(("place", oid, tuple(xyz)))
        return SkillResult("place", state.place_ok, "" if state.place_ok else "settled 9 cm from the target",
                           status=None if state.place_ok else SkillStatus.PLACE_OFF_TARGET)

    monkeypatch.setattr(carry, "navigate_to_place", drive)
    monkeypatch.setattr(carry, "place", put)
    return state, carry.SkillRun(SimpleNamespace(env=None))


def test_stash_puts_the_object_on_the_free_surface_found(stash_skills):
    state, run = stash_skills
    xyz = carry.stash(run, "pillow_0", (7.7, 4.3))
    assert tuple(xyz) == (1.0, 2.0, 0.5)
    assert state.calls == [("navigate", ("living_room_0/side_table_0", "top")), ("place", "pillow_0", (1.0, 2.0, 0.5))]


@pytest.mark.parametrize("what", ["no spot", "drive", "place"])
def test_stash_says_none_when_it_cannot_put_it_down(stash_skills, what):
    state, run = stash_skills
    if what == "no spot":
        state.buffer = None
    elif what == "drive":
        state.drive_ok = False
    else:
        state.place_ok = False
    assert carry.stash(run, "pillow_0", (7.7, 4.3)) is None
    assert ("place" in [c[0] for c in state.calls]) == (what == "place")


def test_a_destination_found_open_is_closed_after_the_place_too(fake_skills, monkeypatch):
    """A door an earlier failed carry left open is shut by the next carry that finds it open (left
    open, it walled the base in at a fridge: multi-10-fo seed 6363 episode 5)."""
    state, run = fake_skills
    monkeypatch.setattr(carry, "open_for", lambda run, rid, sid, sought: ())  # nothing to open: it stands open
    monkeypatch.setattr(carry, "enclosure_joints", lambda spec, rid, sid: ("door_0_joint",))
    assert _carry(run) == ""
    assert state.calls[-3:] == ["place", "navigate", "close"]
    monkeypatch.setattr(carry, "enclosure_joints", lambda spec, rid, sid: ())  # an open surface: nothing to close
    state.calls.clear()
    assert _carry(run) == "" and "close" not in state.calls
