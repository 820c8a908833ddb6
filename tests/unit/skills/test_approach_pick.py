"""The approach to a pick behind open doors goes round their swing, as a place's does.

A base driven into an open door pushes it shut, and the pick behind it then fails: on multi-10-fo
seed 4949 #17 the fridge door shut on every approach to an orange on a lower shelf, and every
method, the oracle included, gave the episode up. Stand-in skills (no simulator).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from mopor_maniskill.core.world_model import SkillResult
from mopor_maniskill.skills import carry


def _ctx():
    env = SimpleNamespace(unwrapped=SimpleNamespace(object_positions=lambda: {"orange_0": np.array([1.0, 2.0, 0.4])},
                                                    receptacle_qpos=lambda rid: np.zeros(2)))
    return SimpleNamespace(env=env, spec=SimpleNamespace(receptacle=lambda rid: SimpleNamespace(id=rid)))


def _patch(monkeypatch, joints, doors_open):
    calls = []
    monkeypatch.setattr(carry, "enclosure_joints", lambda spec, rid, sid: joints)
    monkeypatch.setattr(carry, "open_door_footprints", lambda rec, qpos: ["door panel"] if doors_open else [])
    monkeypatch.setattr(carry, "navigate_to_place",
                        lambda ctx, dst, target: calls.append(("place-stand", dst, tuple(target))) or SkillResult("navigate", True))
    monkeypatch.setattr(carry, "navigate",
                        lambda ctx, target, **k: calls.append(("navigate", target)) or SkillResult("navigate", True))
    return calls


def test_behind_open_doors_the_stand_is_chosen_round_their_swing(monkeypatch):
    calls = _patch(monkeypatch, ("door_l", "door_r"), doors_open=True)
    carry.approach_pick(_ctx(), "orange_0", ("kitchen_0/fridge_0", "inside_2"), ("orange_0",))
    assert calls == [("place-stand", ("kitchen_0/fridge_0", "inside_2"), (1.0, 2.0, 0.4))]


def test_on_an_open_top_or_with_no_door_open_the_drive_goes_to_the_object(monkeypatch):
    calls = _patch(monkeypatch, (), doors_open=False)
    carry.approach_pick(_ctx(), "orange_0", ("kitchen_0/counter_0", "top"), ("orange_0",))
    carry.approach_pick(_ctx(), "orange_0", None, ("orange_0",))
    calls2 = _patch(monkeypatch, ("drawer_0",), doors_open=False)  # a drawer: nothing swings
    carry.approach_pick(_ctx(), "orange_0", ("bedroom_0/dresser_0", "drawer_0_inside"), ("orange_0",))
    assert calls == [("navigate", "orange_0")] * 2 and calls2 == [("navigate", "orange_0")]
