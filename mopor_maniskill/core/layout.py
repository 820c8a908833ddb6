"""Seeded apartment generator (pure numpy): rooms sharing walls, doorways, furniture.

Rooms are cells of a two-row grid with random column widths and row heights, so neighbouring
rooms share walls exactly. Doorways form a spanning tree over the adjacency graph (plus a few
extra loops), so the whole floor is connected. Furniture from
:mod:`~mopor_maniskill.core.receptacle_catalog` is placed with its back to a wall (or free-standing
for tables), keeping a clear band in front of every piece and every doorway so the agent can
reach it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .episode import Doorway, Layout, Pose2D, ReceptacleSpec, Room
from .furniture import build_furniture
from .receptacle_catalog import ROOM_FURNISHING, receptacle_category

__all__ = ["LayoutConfig", "furnish", "generate_layout", "room_types_for"]

CORE_ROOMS = ("living_room", "kitchen", "bedroom", "bathroom")
EXTRA_ROOMS = ("bedroom", "dining_room", "office", "hallway", "kids_room", "laundry_room",
               "bathroom", "storage_room", "bedroom", "office")
ROOM_SIZE = {  # (min side, max side) in metres
    "living_room": (4.5, 6.0), "kitchen": (3.8, 5.0), "bedroom": (4.0, 5.2), "bathroom": (3.0, 3.6),
    "dining_room": (3.8, 4.8), "office": (3.5, 4.5), "hallway": (3.0, 3.6), "kids_room": (3.6, 4.6),
    "laundry_room": (3.0, 3.5), "storage_room": (3.0, 3.5),
}


@dataclass(frozen=True)
class LayoutConfig:
    """Apartment generator settings."""

    n_rooms: int = 4
    """Number of rooms (>= 1). The first four are living room, kitchen, bedroom, bathroom."""
    door_width: float = 1.0
    """Doorway width in metres."""
    extra_door_prob: float = 0.3
    """Probability of a doorway on each adjacency beyond the spanning tree."""
    clearance_m: float = 0.9
    """Free band kept in front of each receptacle and doorway (agent approach space)."""
    wall_height: float = 2.5
    wall_thickness: float = 0.1


def room_types_for(n_rooms: int) -> list[str]:
    types = list(CORE_ROOMS[: max(1, n_rooms)])
    i = 0
    while len(types) < n_rooms:
        types.append(EXTRA_ROOMS[i % len(EXTRA_ROOMS)])
        i += 1
    return types


def generate_layout(seed: int, config: LayoutConfig = LayoutConfig()) -> Layout:
    """A connected apartment of ``config.n_rooms`` rectangular rooms, deterministic in ``seed``."""
    if config.n_rooms < 1:
        raise ValueError("n_rooms must be >= 1")
    rng = np.random.default_rng(seed)
    n = config.n_rooms
    types = room_types_for(n)
    rng.shuffle(types_arr := np.array(types, dtype=object))
    types = list(types_arr)
    n_rows = 1 if n <= 2 else 2
    n_cols = math.ceil(n / n_rows)
    # cells filled row-major; the last row may be shorter (its last room stretches)
    grid = [[None] * n_cols for _ in range(n_rows)]
    for k in range(n):
        grid[k // n_cols][k % n_cols] = types[k]
    col_w = []
    for c in range(n_cols):
        sizes = [ROOM_SIZE[grid[r][c]] for r in range(n_rows) if grid[r][c] is not None]
        lo = max(s[0] for s in sizes)
        hi = max(lo, min(s[1] for s in sizes))
        col_w.append(round(float(rng.uniform(lo, hi)), 2))
    row_h = []
    for r in range(n_rows):
        sizes = [ROOM_SIZE[t] for t in grid[r] if t is not None]
        lo = max(s[0] for s in sizes)
        hi = max(lo, min(s[1] for s in sizes))
        row_h.append(round(float(rng.uniform(lo, hi)), 2))
    xs = np.concatenate([[0.0], np.cumsum(col_w)])
    ys = np.concatenate([[0.0], np.cumsum(row_h)])
    rooms: list[Room] = []
    cell_room: dict[tuple[int, int], str] = {}
    counters: dict[str, int] = {}
    for r in range(n_rows):
        last_c = max(c for c in range(n_cols) if grid[r][c] is not None)
        for c in range(n_cols):
            t = grid[r][c]
            if t is None:
                continue
            k = counters.get(t, 0)
            counters[t] = k + 1
            rid = f"{t}_{k}"
            x1 = xs[n_cols] if c == last_c else xs[c + 1]
            rooms.append(Room(rid, t, float(xs[c]), float(ys[r]), float(x1), float(ys[r + 1])))
            for cc in range(c, n_cols if c == last_c else c + 1):
                cell_room[(r, cc)] = rid
    # adjacency between rooms with their shared wall segment
    adj: dict[tuple[str, str], tuple[str, float, float, float]] = {}
    for a in rooms:
        for b in rooms:
            if a.id >= b.id:
                continue
            seg = _shared_wall(a, b)
            if seg is not None and seg[2] - seg[1] >= config.door_width + 0.6:
                adj[(a.id, b.id)] = seg
    # spanning tree (randomised Prim) + extra loops
    ids = [rm.id for rm in rooms]
    in_tree = {ids[int(rng.integers(len(ids)))]}
    doors_on: list[tuple[str, str]] = []
    edges = sorted(adj)
    while len(in_tree) < len(ids):
        frontier = [e for e in edges if (e[0] in in_tree) != (e[1] in in_tree)]
        if not frontier:
            raise RuntimeError("layout: rooms are not connected by shareable walls")
        e = frontier[int(rng.integers(len(frontier)))]
        doors_on.append(e)
        in_tree |= set(e)
    for e in edges:
        if e not in doors_on and rng.random() < config.extra_door_prob:
            doors_on.append(e)
    doorways = []
    for k, e in enumerate(sorted(doors_on)):
        axis, lo, hi, coord = adj[e]
        margin = config.door_width / 2 + 0.3
        t = float(rng.uniform(lo + margin, hi - margin))
        t = round(t, 2)
        x, y = (t, coord) if axis == "x" else (coord, t)
        doorways.append(Doorway(f"door_{k}", e[0], e[1], x, y, config.door_width, axis))
    return Layout(seed=int(seed), rooms=tuple(rooms), doorways=tuple(doorways),
                  wall_height=config.wall_height, wall_thickness=config.wall_thickness)


def _shared_wall(a: Room, b: Room):
    """(axis, lo, hi, coord) of the wall segment shared by two rooms, or None."""
    eps = 1e-6
    for ya, yb in ((a.y1, b.y0), (a.y0, b.y1)):
        if abs(ya - yb) < eps:
            lo, hi = max(a.x0, b.x0), min(a.x1, b.x1)
            if hi - lo > eps:
                return ("x", lo, hi, ya)
    for xa, xb in ((a.x1, b.x0), (a.x0, b.x1)):
        if abs(xa - xb) < eps:
            lo, hi = max(a.y0, b.y0), min(a.y1, b.y1)
            if hi - lo > eps:
                return ("y", lo, hi, xa)
    return None


# --------------------------------------------------------------------------- furniture
def _rect_of(pose: Pose2D, w: float, d: float) -> tuple[float, float, float, float]:
    """Axis-aligned world rectangle of a footprint whose yaw is a multiple of 90 degrees."""
    c, s = abs(math.cos(pose.yaw)), abs(math.sin(pose.yaw))
    ex = (c * w + s * d) / 2
    ey = (s * w + c * d) / 2
    return (pose.x - ex, pose.y - ey, pose.x + ex, pose.y + ey)


def _overlap(a, b, pad=0.0) -> bool:
    return not (a[2] + pad <= b[0] or b[2] + pad <= a[0] or a[3] + pad <= b[1] or b[3] + pad <= a[1])


def _front_band(pose: Pose2D, w: float, d: float, clear: float):
    """Rectangle in front of a wall piece (its local -y side) that must stay free."""
    fx, fy = pose.transform(0.0, -(d / 2 + clear / 2))
    return _rect_of(Pose2D(fx, fy, pose.yaw), w, clear)


def furnish(layout: Layout, seed: int, config: LayoutConfig = LayoutConfig(),
            max_per_room: int | None = None) -> tuple[ReceptacleSpec, ...]:
    """Place receptacles in every room, deterministic in ``seed``.

    Pieces are tried in the room type's priority order; a piece that does not fit is skipped.
    Every placed piece keeps ``config.clearance_m`` free in front of it (wall pieces) or around
    it (free-standing pieces), and nothing blocks a doorway.
    """
    rng = np.random.default_rng(seed + 7919)
    t = layout.wall_thickness / 2
    out: list[ReceptacleSpec] = []
    for room in layout.rooms:
        inner = (room.x0 + t, room.y0 + t, room.x1 - t, room.y1 - t)
        blocked: list[tuple[float, float, float, float]] = []   # footprints + clear bands
        solid: list[tuple[float, float, float, float]] = []     # footprints only
        for dw in layout.doorways:
            if room.id not in (dw.room_a, dw.room_b):
                continue
            half = dw.width / 2 + 0.1
            c = config.clearance_m + 0.3
            blocked.append((dw.x - half, dw.y - c, dw.x + half, dw.y + c) if dw.axis == "x"
                           else (dw.x - c, dw.y - half, dw.x + c, dw.y + half))
        names = ROOM_FURNISHING.get(room.type, ())
        if max_per_room is not None:
            names = names[:max_per_room]
        counts: dict[str, int] = {}
        for name in names:
            cat = receptacle_category(name)
            lo, hi = np.array(cat.size_min), np.array(cat.size_max)
            w, d, h = (round(float(v), 3) for v in rng.uniform(lo, hi))
            placed = None
            for _attempt in range(40):
                pose = _sample_pose(cat.placement, inner, w, d, rng, config.clearance_m)
                if pose is None:
                    continue
                rect = _rect_of(pose, w, d)
                if not _inside(rect, inner):
                    continue
                if any(_overlap(rect, b) for b in blocked):
                    continue
                if cat.placement == "wall":
                    band = _front_band(pose, w, d, config.clearance_m)
                    if any(_overlap(band, s) for s in solid) or not _inside(band, inner):
                        continue
                    keep = [rect, band]
                else:
                    c = config.clearance_m
                    ring = (rect[0] - c, rect[1] - c, rect[2] + c, rect[3] + c)
                    if any(_overlap(ring, s) for s in solid) or not _inside(ring, inner):
                        continue
                    keep = [ring]
                placed = pose
                blocked.extend(keep)
                solid.append(rect)
                break
            if placed is None:
                continue
            k = counts.get(name, 0)
            counts[name] = k + 1
            model = build_furniture(cat.kind, (w, d, h), **cat.params)
            out.append(ReceptacleSpec(
                id=f"{room.id}/{name}_{k}", category=name, room=room.id, pose=placed,
                size=(w, d, h), surfaces=model.surfaces, joints=model.joint_specs()))
    return tuple(out)


def _inside(r, inner) -> bool:
    return r[0] >= inner[0] - 1e-9 and r[1] >= inner[1] - 1e-9 and r[2] <= inner[2] + 1e-9 and r[3] <= inner[3] + 1e-9


def _sample_pose(placement: str, inner, w: float, d: float, rng, clear: float) -> Pose2D | None:
    x0, y0, x1, y1 = inner
    if placement == "center":
        cx0, cx1 = x0 + w / 2 + clear, x1 - w / 2 - clear
        cy0, cy1 = y0 + d / 2 + clear, y1 - d / 2 - clear
        if cx1 < cx0 or cy1 < cy0:
            return None
        yaw = 0.0 if rng.random() < 0.5 else math.pi / 2
        return Pose2D(round(float(rng.uniform(cx0, cx1)), 3), round(float(rng.uniform(cy0, cy1)), 3), yaw)
    wall = int(rng.integers(4))
    # front faces local -y, so the back (+y) goes against the wall: yaw rotates +y onto the wall normal
    if wall == 0:   # south wall (y = y0), back toward -y: local +y -> world -y, yaw = pi
        lo, hi = x0 + w / 2, x1 - w / 2
        if hi < lo:
            return None
        return Pose2D(round(float(rng.uniform(lo, hi)), 3), y0 + d / 2, math.pi)
    if wall == 1:   # north wall (y = y1), yaw 0
        lo, hi = x0 + w / 2, x1 - w / 2
        if hi < lo:
            return None
        return Pose2D(round(float(rng.uniform(lo, hi)), 3), y1 - d / 2, 0.0)
    if wall == 2:   # west wall (x = x0): local +y -> world -x, yaw = +pi/2
        lo, hi = y0 + w / 2, y1 - w / 2
        if hi < lo:
            return None
        return Pose2D(x0 + d / 2, round(float(rng.uniform(lo, hi)), 3), math.pi / 2)
    lo, hi = y0 + w / 2, y1 - w / 2   # east wall (x = x1): local +y -> world +x, yaw = -pi/2
    if hi < lo:
        return None
    return Pose2D(x1 - d / 2, round(float(rng.uniform(lo, hi)), 3), -math.pi / 2)
