"""Simple floor layouts for random planning problems: open floor, or a grid of rooms with doorways.

A grid of convex (rectangular) rooms joined by point-like doorways has an exact geodesic: inside
one room a straight line; between rooms the shortest chain of doorways (Dijkstra over doorway
nodes, precomputed all-pairs). That gives the MDP "varied layouts" with walls without needing
an occupancy grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mopor_maniskill.core.planning import Point


@dataclass(frozen=True)
class RoomGridMetric:
    """Geodesic distance in a ``cols x rows`` grid of equal rooms over ``[0, width] x [0, height]``.

    ``doors``: (k, 2) doorway centres; ``door_rooms``: (k, 2) the two room indices each joins.
    Points are assigned to the room that contains them (clamped to the bounds).
    """

    width_m: float
    height_m: float
    cols: int
    rows: int
    doors: np.ndarray
    door_rooms: np.ndarray

    def __post_init__(self):
        k = len(self.doors)
        n_rooms = self.cols * self.rows
        big = 1e9
        # door-to-door distances through a shared room, then all-pairs shortest paths
        dd = np.full((k, k), big)
        for a in range(k):
            dd[a, a] = 0.0
            for b in range(k):
                if a != b and set(self.door_rooms[a]) & set(self.door_rooms[b]):
                    dd[a, b] = float(np.hypot(*(self.doors[a] - self.doors[b])))
        for m in range(k):
            dd = np.minimum(dd, dd[:, m:m + 1] + dd[m:m + 1, :])
        if n_rooms > 1 and (dd >= big).any():
            raise ValueError("RoomGridMetric: the doorways do not connect every room")
        member = np.zeros((n_rooms, k), dtype=bool)
        for d, (ra, rb) in enumerate(self.door_rooms):
            member[ra, d] = True
            member[rb, d] = True
        object.__setattr__(self, "_door_dist", dd)
        object.__setattr__(self, "_member", member)

    def room_of(self, pts: np.ndarray) -> np.ndarray:
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        cx = np.clip((pts[:, 0] / self.width_m * self.cols).astype(int), 0, self.cols - 1)
        cy = np.clip((pts[:, 1] / self.height_m * self.rows).astype(int), 0, self.rows - 1)
        return cy * self.cols + cx

    def room_id(self, p: Point) -> str:
        return f"room{int(self.room_of(np.array([p]))[0])}"

    def __call__(self, p: Point, q: Point) -> float:
        return float(self.pairwise(np.array([p]), np.array([q]))[0, 0])

    def pairwise(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
        b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
        direct = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1))
        if len(self.doors) == 0:
            return direct
        ra, rb = self.room_of(a), self.room_of(b)
        big = 1e9
        da = np.sqrt(((a[:, None, :] - self.doors[None]) ** 2).sum(-1))  # (n, k)
        db = np.sqrt(((b[:, None, :] - self.doors[None]) ** 2).sum(-1))  # (m, k)
        da = np.where(self._member[ra], da, big)
        db = np.where(self._member[rb], db, big)
        via = (da[:, :, None] + self._door_dist[None]).min(1)  # (n, k): a -> exit door b'
        through = (via[:, None, :] + db[None, :, :]).min(-1)  # (n, m)
        same = ra[:, None] == rb[None, :]
        return np.where(same, direct, through)


def room_grid(width_m: float, height_m: float, cols: int, rows: int, rng: np.random.Generator,
              extra_door_p: float = 0.3) -> RoomGridMetric:
    """A random grid of rooms: a spanning tree of doorways plus a few extra ones."""
    n = cols * rows
    cw, ch = width_m / cols, height_m / rows
    walls = []  # (room_a, room_b, door centre)
    for r in range(rows):
        for c in range(cols):
            i = r * cols + c
            if c + 1 < cols:
                y = (r + rng.uniform(0.2, 0.8)) * ch
                walls.append((i, i + 1, ((c + 1) * cw, y)))
            if r + 1 < rows:
                x = (c + rng.uniform(0.2, 0.8)) * cw
                walls.append((i, i + cols, (x, (r + 1) * ch)))
    order = rng.permutation(len(walls))
    parent = list(range(n))

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    chosen = []
    for w in order:
        a, b, _ = walls[w]
        if find(a) != find(b):
            parent[find(a)] = find(b)
            chosen.append(w)
        elif rng.random() < extra_door_p:
            chosen.append(w)
    doors = np.array([walls[w][2] for w in chosen], dtype=np.float64).reshape(-1, 2)
    door_rooms = np.array([walls[w][:2] for w in chosen], dtype=np.int64).reshape(-1, 2)
    return RoomGridMetric(width_m, height_m, cols, rows, doors, door_rooms)
