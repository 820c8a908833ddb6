"""The exploration closes what it opened from the stand in front, round the open doors."""

from __future__ import annotations

from types import SimpleNamespace

import mopor_maniskill.skills.explore as explore_mod
import mopor_maniskill.skills.primitives as prim
from mopor_maniskill.core.status import SkillStatus
from mopor_maniskill.core.world_model import SkillResult


def _patch(monkeypatch, close_statuses):
    calls = []
    drawn = object()
    statuses = list(close_statuses)

    def navigate(ctx, target, distance_m=None, geodesics=None, **kw):
        calls.append(("navigate", target, geodesics))
        return SkillResult("navigate", True)

    def close(ctx, rid, joint=None, sought=()):
        st = statuses.pop(0)
        calls.append(("close", rid, joint))
        return SkillResult("close", st is SkillStatus.OK, "" if st is SkillStatus.OK else "stalled", status=st)

    monkeypatch.setattr(prim, "navigate", navigate)  # the drive round the doors is primitives'
    monkeypatch.setattr(explore_mod, "close_receptacle", close)
    monkeypatch.setattr(prim, "doors_drawn_in", lambda ctx, rid: drawn)
    monkeypatch.setattr(explore_mod, "open_stand_distance", lambda rec: 0.9)
    return calls, drawn


def test_the_way_back_to_close_is_planned_round_the_open_doors(monkeypatch):
    calls, drawn = _patch(monkeypatch, [SkillStatus.OK])
    rec = SimpleNamespace(id="kitchen_0/sideboard_0")
    out = explore_mod._close_from_front(SimpleNamespace(), rec, ("door_0_joint", "door_1_joint"))
    assert [r.skill for r in out] == ["navigate", "close"] and out[-1].success
    assert calls[0] == ("navigate", rec.id, drawn)


def test_a_stalled_close_is_tried_once_more_from_the_stand(monkeypatch):
    _patch(monkeypatch, [SkillStatus.JOINT_STALLED, SkillStatus.OK])
    rec = SimpleNamespace(id="kitchen_0/sideboard_0")
    out = explore_mod._close_from_front(SimpleNamespace(), rec, ("door_0_joint",))
    assert [r.skill for r in out] == ["navigate", "close", "navigate", "close"] and out[-1].success
    _patch(monkeypatch, [SkillStatus.JOINT_STALLED, SkillStatus.JOINT_STALLED, SkillStatus.OK])
    out = explore_mod._close_from_front(SimpleNamespace(), rec, ("door_0_joint",))
    assert len(out) == 4 and out[-1].status is SkillStatus.JOINT_STALLED  # two tries, then it reports


def test_a_base_inside_the_drawn_in_swing_drives_on_the_plain_map(monkeypatch):
    calls, drawn = _patch(monkeypatch, [SkillStatus.OK])

    def navigate(ctx, target, distance_m=None, geodesics=None, **kw):
        calls.append(("navigate", target, geodesics))
        if geodesics is drawn:  # the base stands where the drawn-in panels are
            return SkillResult("navigate", False, "no path", status=SkillStatus.NAV_NO_PATH)
        return SkillResult("navigate", True)

    monkeypatch.setattr(prim, "navigate", navigate)
    rec = SimpleNamespace(id="kitchen_0/fridge_0")
    out = explore_mod._close_from_front(SimpleNamespace(), rec, ("door_0_joint",))
    assert [c[2] for c in calls if c[0] == "navigate"] == [drawn, None]
    assert [r.skill for r in out] == ["navigate", "close"] and out[0].success and out[-1].success
