"""A carry backs off an open receptacle round its open door panels before closing it."""

from __future__ import annotations

from types import SimpleNamespace

import mopor_maniskill.skills.primitives as prim
from mopor_maniskill.core.status import SkillStatus
from mopor_maniskill.core.world_model import SkillResult


def _patch(monkeypatch, drawn, no_path_on_drawn=False):
    calls = []

    def navigate(ctx, target, sought=(), distance_m=None, geodesics=None, **kw):
        calls.append((target, distance_m, geodesics))
        if no_path_on_drawn and geodesics is drawn and drawn is not None:
            return SkillResult("navigate", False, "no path", status=SkillStatus.NAV_NO_PATH)
        return SkillResult("navigate", True)

    monkeypatch.setattr(prim, "navigate", navigate)
    monkeypatch.setattr(prim, "doors_drawn_in", lambda ctx, rid: drawn)
    return calls


def test_the_back_off_is_planned_round_the_open_doors(monkeypatch):
    # seed 6565 multi-10-fo #8: backing off a kitchen cabinet on the plain map drove the base
    # through an open door's swing and wedged it against the island; every method, the oracle too
    drawn = object()
    calls = _patch(monkeypatch, drawn)
    nav = prim.navigate_round_doors(SimpleNamespace(), "kitchen_0/kitchen_cabinet_0", 0.9)
    assert nav.success and calls == [("kitchen_0/kitchen_cabinet_0", 0.9, drawn)]


def test_inside_the_drawn_in_swing_or_with_no_door_open_the_plain_map_is_used(monkeypatch):
    drawn = object()
    calls = _patch(monkeypatch, drawn, no_path_on_drawn=True)
    assert prim.navigate_round_doors(SimpleNamespace(), "kitchen_0/kitchen_cabinet_0", 0.9).success
    assert [g for _t, _d, g in calls] == [drawn, None]
    calls = _patch(monkeypatch, None)
    assert prim.navigate_round_doors(SimpleNamespace(), "kitchen_0/kitchen_cabinet_0", 0.9).success
    assert [g for _t, _d, g in calls] == [None]
