"""Random obstacle maps for the navigation-grid tests and ``benchmarks/geodesic_speed.py``.

Not used by the benchmark: its apartments come from
:func:`mopor_maniskill.core.layout.generate_layout`, the planner's training floors from
``policies/planner/layouts.py``. A :class:`PartitionMap` is a rectangle split into rooms by
binary space partition, one doorway per partition wall, and random furniture.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import get_args

import numpy as np

from ..episode import Doorway, Layout, Pose2D, Room, RoomType
from .errors import NavGridError
from .geodesics import Geodesics
from .grid import DEFAULT_AGENT_RADIUS_M, DEFAULT_RESOLUTION_M, M2D, Footprint
from .raster import Raster

__all__ = ["PartitionMap", "random_partition_map"]


@dataclass(frozen=True, eq=False)
class PartitionMap:
    """A random apartment-like obstacle map: rooms from a binary space partition, one doorway
    per partition wall (so every room is reachable), furniture footprints, and their grid."""

    layout: Layout
    footprints: tuple[Footprint, ...]
    grid: M2D


def random_partition_map(rng: np.random.Generator | int, *,
                         size_m: tuple[float, float] = (20.0, 15.0),
                         n_rooms: tuple[int, int] = (3, 7),
                         min_room_m: float = 3.0,
                         door_width_m: float = 0.9,
                         furniture_per_room: tuple[int, int] = (1, 4),
                         resolution_m: float = DEFAULT_RESOLUTION_M,
                         agent_radius_m: float = DEFAULT_AGENT_RADIUS_M,
                         max_attempts: int = 50) -> PartitionMap:
    """Draw a :class:`PartitionMap` in ``[0, size_m[0]] x [0, size_m[1]]``.

    ``n_rooms`` is an inclusive range for the number of rooms, ``furniture_per_room`` for the
    number of rectangular footprints per room (against a wall or free-standing, kept clear of
    doorways). Every room keeps free floor in the largest free component.
    """
    rng = np.random.default_rng(rng)
    W, H = (float(v) for v in size_m)
    if not (W >= min_room_m and H >= min_room_m > 2 * door_width_m):
        raise NavGridError(f"size_m {size_m} cannot hold rooms of min_room_m={min_room_m} with "
                           f"doors of {door_width_m} m")
    types = get_args(RoomType)
    for _ in range(max_attempts):
        target = int(rng.integers(n_rooms[0], n_rooms[1] + 1))
        leaves = [(0.0, 0.0, W, H)]
        splits = []                       # (axis, coordinate, lo, hi)
        while len(leaves) < target:
            cand = [r for r in leaves if max(r[2] - r[0], r[3] - r[1]) >= 2 * min_room_m]
            if not cand:
                break
            r = max(cand, key=lambda q: (q[2] - q[0]) * (q[3] - q[1]))
            leaves.remove(r)
            x0, y0, x1, y1 = r
            if (x1 - x0) >= (y1 - y0):
                s = float(np.round(rng.uniform(x0 + min_room_m, x1 - min_room_m), 2))
                leaves += [(x0, y0, s, y1), (s, y0, x1, y1)]
                splits.append(("v", s, y0, y1))
            else:
                s = float(np.round(rng.uniform(y0 + min_room_m, y1 - min_room_m), 2))
                leaves += [(x0, y0, x1, s), (x0, s, x1, y1)]
                splits.append(("h", s, x0, x1))
        rooms = tuple(Room(f"room_{i}", types[i % len(types)], *r) for i, r in enumerate(leaves))
        doors = []
        clear = door_width_m / 2 + 0.3
        for axis, s, lo, hi in splits:
            best = None
            for ra in rooms:
                for rb in rooms:
                    if axis == "v" and abs(ra.x1 - s) < 1e-9 and abs(rb.x0 - s) < 1e-9:
                        a, b = max(ra.y0, rb.y0, lo), min(ra.y1, rb.y1, hi)
                    elif axis == "h" and abs(ra.y1 - s) < 1e-9 and abs(rb.y0 - s) < 1e-9:
                        a, b = max(ra.x0, rb.x0, lo), min(ra.x1, rb.x1, hi)
                    else:
                        continue
                    if b - a > 2 * clear and (best is None or b - a > best[3] - best[2]):
                        best = (ra, rb, a, b)
            if best is None:
                break
            ra, rb, a, b = best
            c = float(rng.uniform(a + clear, b - clear))
            x, y, ax = (s, c, "y") if axis == "v" else (c, s, "x")
            doors.append(Doorway(f"door_{len(doors)}", ra.id, rb.id, x, y, door_width_m, ax))
        else:
            layout = Layout(int(rng.integers(2**31)), rooms, tuple(doors))
            fps = _random_furniture(rng, layout, furniture_per_room)
            if fps is None:
                continue
            grid = M2D.from_layout(layout, fps, resolution_m=resolution_m,
                                   agent_radius_m=agent_radius_m)
            if _rooms_connected(grid, rooms):
                return PartitionMap(layout, tuple(fps), grid)
    raise NavGridError(f"no connected partition map found in {max_attempts} attempts "
                       f"(size_m={size_m}, min_room_m={min_room_m})")


def _random_furniture(rng, layout: Layout, per_room) -> list[Footprint] | None:
    t = layout.wall_thickness
    out: list[Footprint] = []
    boxes: list[tuple[float, float, float, float]] = []
    for room in layout.rooms:
        want = int(rng.integers(per_room[0], per_room[1] + 1))
        for _ in range(want * 10):
            if sum(1 for b in boxes if room.contains((b[0] + b[2]) / 2, (b[1] + b[3]) / 2)) >= want:
                break
            w, d = float(rng.uniform(0.5, 2.0)), float(rng.uniform(0.4, 1.0))
            gap = t / 2 + 0.02
            if rng.random() < 0.7:      # against a wall, front facing the room
                side = int(rng.integers(4))
                yaw = (0.0, math.pi / 2, math.pi, -math.pi / 2)[side]
                ex, ey = (w, d) if side % 2 == 0 else (d, w)
                if side == 0:
                    x, y = rng.uniform(room.x0 + gap + ex / 2, room.x1 - gap - ex / 2), room.y1 - gap - ey / 2
                elif side == 2:
                    x, y = rng.uniform(room.x0 + gap + ex / 2, room.x1 - gap - ex / 2), room.y0 + gap + ey / 2
                elif side == 1:
                    x, y = room.x0 + gap + ex / 2, rng.uniform(room.y0 + gap + ey / 2, room.y1 - gap - ey / 2)
                else:
                    x, y = room.x1 - gap - ex / 2, rng.uniform(room.y0 + gap + ey / 2, room.y1 - gap - ey / 2)
            else:                        # free-standing, any heading
                yaw = float(rng.uniform(-math.pi, math.pi))
                e = math.hypot(w, d) / 2
                if room.x1 - room.x0 < 2 * (e + 1.0) or room.y1 - room.y0 < 2 * (e + 1.0):
                    continue
                x = rng.uniform(room.x0 + e + 1.0, room.x1 - e - 1.0)
                y = rng.uniform(room.y0 + e + 1.0, room.y1 - e - 1.0)
            fp = Footprint(Pose2D(float(x), float(y), yaw), w, d)
            c = fp.corners()
            box = (c[:, 0].min(), c[:, 1].min(), c[:, 0].max(), c[:, 1].max())
            if box[0] < room.x0 or box[2] > room.x1 or box[1] < room.y0 or box[3] > room.y1:
                continue
            if any(box[0] < b[2] + 0.7 and b[0] < box[2] + 0.7 and box[1] < b[3] + 0.7
                   and b[1] < box[3] + 0.7 for b in boxes):
                continue
            if any(box[0] < dr.x + 1.3 and dr.x - 1.3 < box[2] and box[1] < dr.y + 1.3
                   and dr.y - 1.3 < box[3] for dr in layout.doorways):
                continue
            out.append(fp)
            boxes.append(box)
    return out


def _rooms_connected(grid: M2D, rooms: Sequence[Room]) -> bool:
    geo = Geodesics(grid)
    lab = geo.labels
    main = geo.main_component
    if main == 0:
        return False
    r = Raster(grid.origin_xy, grid.resolution_m, grid.shape)
    for room in rooms:
        m = np.zeros(grid.shape, dtype=bool)
        r.fill_rect(m, room.x0, room.y0, room.x1, room.y1, touch=False)
        if not (m & (lab == main)).any():
            return False
    return True
