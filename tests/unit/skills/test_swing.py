"""Where a base may stand to open a receptacle: out of its doors' swing and drawers' travel."""

from __future__ import annotations

import math

import pytest

from mopor_maniskill.core.agent_model import AGENT_RADIUS_M
from mopor_maniskill.core.episode import Pose2D, ReceptacleSpec
from mopor_maniskill.core.furniture import build_furniture
from mopor_maniskill.core.receptacle_catalog import receptacle_category
from mopor_maniskill.skills.scene import (
    clear_of_swing,
    open_door_clearance,
    swept_parts,
    swing_clearance,
)


def _rec(category, size, yaw=0.7):
    cat = receptacle_category(category)
    model = build_furniture(cat.kind, size, **cat.params)
    return ReceptacleSpec(id=f"{category}_0", category=category, room="a", pose=Pose2D(3.0, -2.0, yaw),
                          size=size, surfaces=model.surfaces, joints=model.joint_specs())


def _at(rec, lx, ly):
    return rec.pose.transform(lx, ly)


def test_a_single_door_sweeps_its_width_in_front_of_its_hinge():
    fridge = _rec("fridge", (0.77, 0.68, 1.7))
    (kind, (hx, hy), radius, *_), = swept_parts(fridge.category, fridge.size)
    assert kind == "revolute" and abs(abs(hx) - 0.385) < 0.01 and hy < -0.33
    assert 0.76 < radius < 0.8  # the door's width, handle included
    # right in front, 0.75 m out: the door's free edge passes through the base
    assert not clear_of_swing(fridge, _at(fridge, 0.0, -1.09))
    assert swing_clearance(fridge, _at(fridge, 0.0, -1.09)) < AGENT_RADIUS_M
    # far enough out in front, or beside the side the door does not swing to
    assert clear_of_swing(fridge, _at(fridge, 0.0, -1.45))
    assert clear_of_swing(fridge, _at(fridge, -hx + math.copysign(0.5, -hx), -0.6))
    # on the hinge side the open door (past 90 degrees) comes back toward the side
    assert swing_clearance(fridge, _at(fridge, hx + math.copysign(0.3, hx), -0.8)) < \
        swing_clearance(fridge, _at(fridge, -hx + math.copysign(0.3, -hx), -0.8))


def test_two_doors_each_sweep_half_the_width_and_drawers_slide_straight_out():
    cab = _rec("kitchen_cabinet", (1.16, 0.57, 0.86), yaw=-1.2)
    parts = swept_parts(cab.category, cab.size)
    assert [p[0] for p in parts] == ["revolute", "revolute"]
    assert all(0.57 < p[2] < 0.62 for p in parts)
    # the stand where a door stalled against the carried object (0.62 m aside, 0.98 m out)
    assert not clear_of_swing(cab, _at(cab, 0.62, -0.98))
    assert clear_of_swing(cab, _at(cab, 0.0, -1.2))
    dresser = _rec("dresser", (1.0, 0.5, 0.9))
    assert {p[0] for p in swept_parts(dresser.category, dresser.size)} == {"prismatic"}
    assert not clear_of_swing(dresser, _at(dresser, 0.0, -0.45))  # where the drawers come out
    assert clear_of_swing(dresser, _at(dresser, 0.0, -1.2))
    assert clear_of_swing(dresser, _at(dresser, 0.85, -0.3))  # beside them


def test_furniture_without_joints_has_no_swing():
    table = _rec("dining_table", (1.2, 0.8, 0.75))
    assert math.isinf(swing_clearance(table, _at(table, 0.0, -0.4)))


def test_an_open_door_panel_is_where_its_angle_puts_it():
    fridge = _rec("fridge", (0.77, 0.68, 1.7))
    (_, (hx, hy), *_), = swept_parts(fridge.category, fridge.size)
    # closed, the panel lies along the front: a point 0.5 m in front of its middle is 0.5 m off
    assert abs(open_door_clearance(fridge, _at(fridge, 0.0, hy - 0.5), [0.0]) - 0.5) < 0.02
    # open a quarter turn, the panel sticks straight out of the front at the hinge: 0.75 m out
    # level with the hinge the base is on it; level with the other corner it is a width away
    q = [math.pi / 2]
    assert open_door_clearance(fridge, _at(fridge, hx, hy - 0.75), q) < 0.03  # the panel is 4 cm thick
    assert abs(open_door_clearance(fridge, _at(fridge, -hx, hy - 0.75), q) - 2 * abs(hx)) < 0.02
    # while the swept region covers both places (the door passes through them)
    assert not clear_of_swing(fridge, _at(fridge, hx, hy - 0.75))


def test_side_looks_behind_an_open_door_stand_clear_of_it():
    from mopor_maniskill.skills.explore import SIDE_LOOK_M, side_stands

    fridge = _rec("fridge", (0.77, 0.68, 1.7))
    (_, (hx, _), *_), = swept_parts(fridge.category, fridge.size)
    stands = side_stands(fridge, [1.75])  # the door wide open
    local = [fridge.pose.inverse_transform(*s) for s, _ in stands]
    free = [lx for lx, _ in local if math.copysign(1, lx) != math.copysign(1, hx)]
    hinge = [lx for lx, _ in local if math.copysign(1, lx) == math.copysign(1, hx)]
    assert free == [pytest.approx(-hx)]  # level with the corner away from the hinge
    # on the hinge side the corner is on the door panel: a quarter width in, or nothing
    assert all(abs(lx) == pytest.approx(0.77 / 4) for lx in hinge)
    for (s, face), (_, ly) in zip(stands, local):
        assert ly == pytest.approx(-0.34 - SIDE_LOOK_M) and face == (fridge.pose.x, fridge.pose.y)
        assert open_door_clearance(fridge, s, [1.75]) >= AGENT_RADIUS_M + 0.05
    # with the door shut both corners are free
    assert len(side_stands(fridge, [0.0])) == 2


def test_an_articulated_top_is_looked_at_from_beyond_its_front_corners():
    from mopor_maniskill.skills.explore import TOP_DIAGONAL_M, top_corner_stands

    cab = _rec("kitchen_cabinet", (0.935, 0.57, 0.855))
    got = sorted(tuple(round(v, 6) for v in cab.pose.inverse_transform(*s)) for s, _ in top_corner_stands(cab))
    m = TOP_DIAGONAL_M
    assert got == sorted([(round(0.4675 + m, 6), round(-0.285 - m, 6)), (round(-0.4675 - m, 6), round(-0.285 - m, 6))])


def test_an_open_door_is_drawn_into_a_map_and_a_path_goes_round_it():
    from mopor_maniskill.core.navgrid import M2D
    from mopor_maniskill.skills.scene import open_door_footprints

    fridge = _rec("fridge", (0.77, 0.68, 1.7))
    (_, (hx, hy), radius, *_), = swept_parts(fridge.category, fridge.size)
    assert open_door_footprints(fridge, [0.0]) == [] and open_door_footprints(fridge, [0.2]) == []
    fp, = open_door_footprints(fridge, [math.pi / 2])  # straight out of the front at the hinge
    local = [fridge.pose.inverse_transform(*c) for c in fp.corners()]
    assert all(abs(lx - hx) < 0.06 for lx, _ in local)  # 6 cm thick, the closed panel a little askew
    assert min(ly for _, ly in local) == pytest.approx(hy - radius, abs=0.01)
    assert max(ly for _, ly in local) == pytest.approx(hy, abs=0.01)
    x0, y0 = fridge.pose.x - 3, fridge.pose.y - 3
    grid = M2D.empty((x0, y0, x0 + 6, y0 + 6), resolution_m=0.05, agent_radius_m=AGENT_RADIUS_M)
    out = math.copysign(1, hx)
    a, b = _at(fridge, hx + out * 0.6, hy - 0.4), _at(fridge, hx - out * 0.6, hy - 0.4)
    straight = grid.geodesics.path(a, b)
    assert straight.length_m == pytest.approx(1.2, abs=0.02)
    doors = grid.with_footprints([fp])
    assert doors.occupied.sum() > grid.occupied.sum()
    round_it = doors.geodesics.path(a, b)
    assert round_it.reachable and round_it.length_m > 1.5
    # the way round passes beyond the panel's free end, a base radius clear of it
    ys = [fridge.pose.inverse_transform(*w)[1] for w in round_it.waypoints]
    assert min(ys) < hy - radius - AGENT_RADIUS_M + 0.02
