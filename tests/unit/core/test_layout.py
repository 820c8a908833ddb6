"""Apartment generator: connected rooms sharing walls, furniture that keeps its clearances."""

import math
from collections import deque

import pytest

from mopor_maniskill.core.furniture import FURNITURE_KINDS, build_furniture
from mopor_maniskill.core.layout import LayoutConfig, furnish, generate_layout
from mopor_maniskill.core.receptacle_catalog import RECEPTACLE_CATEGORIES, ROOM_FURNISHING


def _connected(layout):
    adj = {r.id: set() for r in layout.rooms}
    for d in layout.doorways:
        adj[d.room_a].add(d.room_b)
        adj[d.room_b].add(d.room_a)
    start = layout.rooms[0].id
    seen, q = {start}, deque([start])
    while q:
        for n in adj[q.popleft()]:
            if n not in seen:
                seen.add(n)
                q.append(n)
    return seen == set(adj)


@pytest.mark.parametrize("n_rooms", [1, 4, 6, 8, 10])
@pytest.mark.parametrize("seed", range(6))
def test_layout_connected_and_non_overlapping(n_rooms, seed):
    lay = generate_layout(seed, LayoutConfig(n_rooms=n_rooms))
    assert len(lay.rooms) == n_rooms
    assert _connected(lay)
    for a in lay.rooms:
        for b in lay.rooms:
            if a.id < b.id:
                ox = min(a.x1, b.x1) - max(a.x0, b.x0)
                oy = min(a.y1, b.y1) - max(a.y0, b.y0)
                assert ox <= 1e-9 or oy <= 1e-9, f"{a.id} overlaps {b.id}"
    # doorways lie on the wall the two rooms share
    for d in lay.doorways:
        ra, rb = lay.room(d.room_a), lay.room(d.room_b)
        if d.axis == "x":
            assert d.y in (ra.y0, ra.y1) and d.y in (rb.y0, rb.y1)
        else:
            assert d.x in (ra.x0, ra.x1) and d.x in (rb.x0, rb.x1)


def test_core_room_types_present():
    lay = generate_layout(0, LayoutConfig(n_rooms=4))
    assert {r.type for r in lay.rooms} == {"living_room", "kitchen", "bedroom", "bathroom"}
    assert len(generate_layout(0, LayoutConfig(n_rooms=9)).rooms) >= 8


@pytest.mark.parametrize("seed", range(8))
def test_furniture_inside_rooms_and_apart(seed):
    lay = generate_layout(seed, LayoutConfig(n_rooms=6))
    recs = furnish(lay, seed)
    rects = []
    for r in recs:
        room = lay.room(r.room)
        c, s = abs(math.cos(r.pose.yaw)), abs(math.sin(r.pose.yaw))
        ex = (c * r.size[0] + s * r.size[1]) / 2
        ey = (s * r.size[0] + c * r.size[1]) / 2
        rect = (r.pose.x - ex, r.pose.y - ey, r.pose.x + ex, r.pose.y + ey)
        t = lay.wall_thickness / 2
        assert rect[0] >= room.x0 + t - 1e-6 and rect[2] <= room.x1 - t + 1e-6
        assert rect[1] >= room.y0 + t - 1e-6 and rect[3] <= room.y1 - t + 1e-6
        rects.append(rect)
    for i in range(len(rects)):
        for j in range(i + 1, len(rects)):
            a, b = rects[i], rects[j]
            assert a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1]
    assert any(r.articulated for r in recs)


def test_catalog_has_twenty_plus_receptacles_and_every_kind_builds():
    assert len(RECEPTACLE_CATEGORIES) >= 20
    for cat in RECEPTACLE_CATEGORIES.values():
        assert cat.kind in FURNITURE_KINDS
        m = build_furniture(cat.kind, cat.size_max, **cat.params)
        assert m.surfaces
        assert bool(m.joints) == cat.articulated
    for names in ROOM_FURNISHING.values():
        assert all(n in RECEPTACLE_CATEGORIES for n in names)


def test_joint_conventions_open_out_of_the_front():
    """Doors hinge on the front edge with axes that swing the panel toward -y; drawers slide to -y."""
    cab = build_furniture("cabinet", (1.0, 0.6, 0.9), n_doors=2)
    for j in cab.joints:
        door = cab.links[j.child][0]
        lever_x = door.center[0] - j.origin[0]
        sign = {"+z": 1, "-z": -1}[j.axis]
        # rotating the lever (lever_x, 0) by a small positive angle about sign*z moves it by sign*lever_x in y
        assert sign * lever_x < 0, f"{j.name} would swing inward"
        assert j.origin[1] <= -0.3 + 1e-9
    dr = build_furniture("drawers", (0.9, 0.5, 0.85), n_drawers=3)
    assert all(j.kind == "prismatic" and j.axis == "-y" and j.upper > 0 for j in dr.joints)
    enclosed = [s for s in dr.surfaces if s.enclosed]
    assert len(enclosed) == 3 and all(s.joint and s.link.startswith("drawer_") for s in enclosed)
