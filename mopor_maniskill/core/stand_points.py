"""Where the base stands to reach a point on a receptacle, and travel measured between stands.

Pure geometry on a receptacle's footprint (anything with ``pose``, ``size`` and ``articulated``:
an ``EpisodeSpec``'s ``ReceptacleSpec`` or the agent's ``ReceptacleModel``) and an occupancy
grid's geodesics; no simulator. The skills stand where these rules say, the oracle and the
agent's planner measure travel with :class:`StandPointMetric`, and the planner's training MDPs
can too (docs/design.md, "Episode runner").
"""

from __future__ import annotations

import math

import numpy as np

from .agent_model import REACH_M
from .boxes import BoxArray, points_in_footprints
from .episode import EpisodeSpec, ReceptacleSpec

__all__ = ["StandPointMetric", "reach_is_clear", "reach_stand_points", "stand_candidates"]


def stand_candidates(rec: ReceptacleSpec, target_xy=None, distance_m: float = 0.6,
                     front_only: bool = False) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """(stand xy, face xy) in front of each side of a receptacle, front first.

    The stand point is ``distance_m`` from that face, level with ``target_xy`` along it.
    """
    w, d = rec.size[0], rec.size[1]
    tx, ty = (0.0, 0.0) if target_xy is None else rec.pose.inverse_transform(*target_xy)
    lx = float(np.clip(tx, -w / 2 + 0.05, w / 2 - 0.05)) if w > 0.1 else 0.0
    ly = float(np.clip(ty, -d / 2 + 0.05, d / 2 - 0.05)) if d > 0.1 else 0.0
    sides = [(lx, -d / 2 - distance_m)]
    if not front_only:
        sides += [(w / 2 + distance_m, ly), (-w / 2 - distance_m, ly), (lx, d / 2 + distance_m)]
    face = (rec.pose.x, rec.pose.y) if target_xy is None else (float(target_xy[0]), float(target_xy[1]))
    return [(rec.pose.transform(*s), face) for s in sides]


def reach_is_clear(grid, rec, stand, xy) -> bool:
    """Whether the arm reaches from ``stand`` to ``xy`` over nothing but ``rec`` and the floor:
    every occupied cell of ``grid`` (an ``M2D``: walls, other furniture) that the straight segment
    passes lies on ``rec``'s footprint (a cell counts as the footprint's when its square can touch
    it). A stand behind the wall that ``rec`` stands against is therefore no stand."""
    a, b = np.asarray(stand, dtype=np.float64), np.asarray(xy, dtype=np.float64)
    res = grid.resolution_m
    n = math.ceil(math.hypot(*(b - a)) / (res / 2)) + 1
    rc = grid.world_to_cell(a[None] + np.linspace(0.0, 1.0, n)[:, None] * (b - a)[None])
    rc = rc[grid.in_bounds(rc)]
    occ = grid.occupied[rc[:, 0], rc[:, 1]]
    if not occ.any():
        return True
    grow = 0.75 * res
    footprint = BoxArray(np.array([[rec.pose.x, rec.pose.y, 0.0]]),
                         np.array([[rec.size[0] / 2 + grow, rec.size[1] / 2 + grow, 1.0]]), np.array([rec.pose.yaw]))
    return bool(points_in_footprints(grid.cell_to_world(rc[occ]), footprint).all())


def reach_stand_points(geodesics, rec: ReceptacleSpec, xy) -> list[tuple[float, float]]:
    """Where the base can stand to reach ``xy`` on ``rec``: the reachable stand points beside
    it (in front only for articulated receptacles) within arm's reach and not behind a wall or
    other furniture (:func:`reach_is_clear`), as the pick and place skills choose among them
    (they take the one nearest to where the agent comes from). ``rec`` is anything with
    ``pose``, ``size`` and ``articulated`` (a ``ReceptacleSpec`` or the agent's model of one)."""
    cands = stand_candidates(rec, xy, 0.7 if rec.articulated else 0.55, front_only=rec.articulated)
    out = []
    for stand, _face in cands:
        app = geodesics.approach(stand, max_snap_m=0.4)
        # a free pocket cut off from the apartment (e.g. between furniture and a wall) is no
        # stand: no path reaches it, and a metric through it is infinite
        if app.ok and app.component == geodesics.main_component \
                and math.hypot(app.xy[0] - xy[0], app.xy[1] - xy[1]) <= REACH_M - 0.1 \
                and reach_is_clear(geodesics.grid, rec, app.xy, xy):
            out.append((float(app.xy[0]), float(app.xy[1])))
    return out


class StandPointMetric:
    """Geodesic metres between the places the base stands to reach two points.

    The skills never drive to an object: they stop beside its receptacle within arm's reach, so
    two objects on one table cost nothing to go between, whatever the metres between their
    centres, and an object on a stand against a wall is reached from its own room, not from the
    nearest floor cell, which may lie behind the wall. ``metric(p, q)`` is the shortest ``base``
    distance between a stand point for ``p`` and one for ``q`` (a point on no receptacle, like
    the agent's start, is its own stand; one with no reachable stand falls back to itself), a
    lower bound on what the skills drive. The oracle plans with it (:meth:`from_spec`) so that its
    order is optimal for the motion that is executed; the agent plans with one over its own
    receptacle models. :meth:`pairwise` is memoised per pair of stand points.
    """

    def __init__(self, receptacles, geodesics, base, placements=None):
        """``receptacles``: anything with ``pose``, ``size`` and ``articulated`` (a spec's
        ``ReceptacleSpec``, the agent's ``ReceptacleModel``); a point's receptacle is the one
        whose footprint holds it, or ``placements[(x, y)]`` (rounded to 0.1 mm) where given."""
        self.geodesics = geodesics
        self.base = base
        self._receptacles = list(receptacles)
        self._on = dict(placements or {})
        self._stands: dict[tuple[float, float], list[tuple[float, float]]] = {}
        self._rows: dict[tuple[float, float], dict[tuple[float, float], float]] = {}

    @classmethod
    def from_spec(cls, spec: EpisodeSpec, geodesics, base) -> StandPointMetric:
        """The oracle's: the spec's receptacles, every object's current and goal place on the
        receptacle the spec says."""
        on = {(round(pl.position[0], 4), round(pl.position[1], 4)): spec.receptacle(pl.receptacle_id)
              for o in spec.objects for pl in (o.current, o.goal)}
        return cls(spec.receptacles, geodesics, base, on)

    def _receptacle_at(self, xy):
        rec = self._on.get((round(xy[0], 4), round(xy[1], 4)))
        if rec is not None:
            return rec
        for r in self._receptacles:  # a buffer or any other point on a footprint
            lx, ly = r.pose.inverse_transform(xy[0], xy[1])
            if abs(lx) <= r.size[0] / 2 and abs(ly) <= r.size[1] / 2:
                return r
        return None

    def stands(self, xy) -> list[tuple[float, float]]:
        key = (float(xy[0]), float(xy[1]))
        if key not in self._stands:
            rec = self._receptacle_at(key)
            pts = reach_stand_points(self.geodesics, rec, key) if rec is not None else []
            self._stands[key] = pts or [key]
        return self._stands[key]

    def __call__(self, a, b) -> float:
        return min(self.base(s, t) for s in self.stands(a) for t in self.stands(b))

    def pairwise(self, a, b) -> np.ndarray:
        """(N, M) metres from each of ``a`` to each of ``b``: the shortest ``base`` distance
        between their stand points; base rows are computed once per stand point and target."""
        a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
        b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
        sa = [self.stands(p) for p in a]
        sb = [self.stands(q) for q in b]
        ua = list(dict.fromkeys(s for ss in sa for s in ss))
        ub = list(dict.fromkeys(s for ss in sb for s in ss))
        if not ua or not ub:
            return np.zeros((len(a), len(b)))
        missing = [p for p in ua if any(q not in self._rows.get(p, ()) for q in ub)]
        if missing:
            d = np.asarray(self.base.pairwise(np.array(missing), np.array(ub)), dtype=np.float64)
            for p, row in zip(missing, d):
                r = self._rows.setdefault(p, {})
                for q, v in zip(ub, row):
                    r[q] = float(v)
        table = np.array([[self._rows[p][q] for q in ub] for p in ua]).reshape(len(ua), len(ub))
        ia, ib = {p: k for k, p in enumerate(ua)}, {q: k for k, q in enumerate(ub)}
        rows = np.stack([table[[ia[s] for s in ss]].min(axis=0) for ss in sa])
        return np.stack([rows[:, [ib[t] for t in tt]].min(axis=1) for tt in sb], axis=1)

    def precompute(self, points) -> np.ndarray:
        """All-pairs matrix for ``points`` (later calls on these points are lookups)."""
        return self.pairwise(points, points)

    def route_m(self, start, legs) -> float:
        """Metres the skills drive for pick-place ``legs`` ``[(source xy, target xy), ...]`` in
        order from ``start``: each pick and each place stands at the stand point nearest to where
        the base comes from, as the skills choose at run time. Summing :meth:`__call__` per leg
        is a lower bound only, since it may leave a receptacle from another side than it arrived
        at; this follows the base (door back-offs and physics are not modelled)."""
        pos = (float(start[0]), float(start[1]))
        total = 0.0
        for src, dst in legs:
            s = min(self.stands(src), key=lambda p: self.base(pos, p))
            t = min(self.stands(dst), key=lambda p: self.base(s, p))
            total += self.base(pos, s) + self.base(s, t)
            pos = t
        return total
