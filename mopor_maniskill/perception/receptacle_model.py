"""Receptacles as the agent perceived them: a pose and size fitted to the perceived box, the
catalog's resting surfaces on it (``M^R``), and which surface an object's box rests on.

The fused box of a receptacle (:mod:`.fusion`) is the axis-aligned box of its points; an
articulated one also holds the doors and drawers the exploration opened, which stand out of its
front. :func:`fit_receptacle` turns it into a footprint pose and a ``(width, depth, height)``
with the receptacle catalog (category -> geometry kind, size range, wall or free-standing):

- **Heading.** Furniture in these apartments is axis-aligned, so one of four quarter turns. A
  wall receptacle's back is the side of its box with the least seen floor beyond it in the
  agent's map ``M^2D`` (a wall, or the floor hidden behind it); among the four, the one whose
  width and depth fit the category's size ranges best and has the wall behind wins.
- **Size.** The measured extents, clamped to the category's ranges (a box seen only in part is
  smaller than the thing: grown to the category's least size from the face the views saw, its
  front, and sideways to where the agent saw no floor). For an articulated one the depth is measured from the back (the opened fronts stood
  in front) and its width is that of the occupied map cells along its back half (open doors
  swing out of its sides, the map holds the closed carcass). The height is the box's top,
  clamped likewise (its bottom is often hidden by a plinth).
- **Surfaces.** The catalog geometry's resting surfaces for that size (the same
  :func:`~mopor_maniskill.core.furniture.build_furniture` the scene is built from, so surface ids
  are the scene's), placed by the fitted pose; enclosed ones included (flagged). A drawer's
  surface keeps its travel, so an object seen in the open drawer still finds its support.

:func:`~mopor_maniskill.core.agent_episode.support_of_box` then says which of these surfaces an
object's perceived box rests on.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from mopor_maniskill.core.agent_episode import AgentEpisode, ReceptacleModel, support_of_box
from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.core.episode import Pose2D
from mopor_maniskill.core.furniture import build_furniture
from mopor_maniskill.core.navgrid import M2D
from mopor_maniskill.core.receptacle_catalog import RECEPTACLE_CATEGORIES
from mopor_maniskill.core.receptacle_grid import SurfaceRect
from mopor_maniskill.core.world_model import ObjectEntry, ReceptacleEntry

from .floor_map import FloorEvidence

__all__ = ["agent_episode_from_perception", "fit_receptacle", "fit_receptacles"]

_QUARTER_TURNS = (0.0, math.pi / 2, math.pi, -math.pi / 2)


def _misfit(value: float, lo: float, hi: float) -> float:
    """Relative distance of ``value`` outside ``[lo, hi]``."""
    return max(lo - value, 0.0, value - hi) / max(hi, 1e-6)


def _unseen_fraction(grid: M2D, free_seen: np.ndarray, pts: np.ndarray) -> float:
    """Share of the world points ``pts`` (N, 2) that fall outside the map or on cells whose
    floor was not seen (``free_seen`` false)."""
    rc = grid.world_to_cell(pts)
    ok = grid.in_bounds(rc)
    if not ok.any():
        return 1.0
    seen = np.zeros(len(pts), bool)
    seen[ok] = free_seen[rc[ok, 0], rc[ok, 1]]
    return float(1.0 - seen.mean())


def _strip(pose: Pose2D, w: float, d: float, near: float, far: float, n: int = 12) -> np.ndarray:
    """World points of a strip behind the back (+y local) of a ``w`` x ``d`` footprint."""
    xs = np.linspace(-w / 2 + 0.05, w / 2 - 0.05, n) if w > 0.1 else np.zeros(1)
    ys = d / 2 + np.array([near, (near + far) / 2, far])
    return np.array([pose.transform(float(x), float(y)) for x in xs for y in ys])


def _inside(pose: Pose2D, w: float, d: float, n: int = 8) -> np.ndarray:
    """World points spread over a ``w`` x ``d`` footprint, 5 cm in from its edges."""
    xs = np.linspace(-w / 2 + 0.05, w / 2 - 0.05, n) if w > 0.1 else np.zeros(1)
    ys = np.linspace(-d / 2 + 0.05, d / 2 - 0.05, 3) if d > 0.1 else np.zeros(1)
    return np.array([pose.transform(float(x), float(y)) for x in xs for y in ys])


def fit_receptacle(entry: ReceptacleEntry, grid: M2D) -> ReceptacleModel:
    """The pose, size and surfaces of one perceived receptacle (see the module docstring)."""
    cat = RECEPTACLE_CATEGORIES.get(entry.category)
    box = entry.box if entry.box is not None else Box3D(entry.centroid, (0.3, 0.3, 2 * entry.centroid[2]), 0.0)
    (cx, cy, cz), (sx, sy, sz) = box.center, box.size
    top = cz + sz / 2
    if cat is None:  # a category the catalog lacks: a box with its top as the one surface
        pose = Pose2D(cx, cy, 0.0)
        surf = SurfaceRect(entry.receptacle_id, "top", (cx, cy), 0.0, (max(sx / 2 - 0.03, 0.01),
                                                                         max(sy / 2 - 0.03, 0.01)), top)
        return ReceptacleModel(entry.receptacle_id, entry.category, pose, (sx, sy, top), (surf,))
    free_seen = ~grid.occupied  # cells whose floor the agent saw most (unknown counts as occupied)
    articulated = cat.articulated
    best = None
    for yaw in _QUARTER_TURNS:
        along_x = abs(math.cos(yaw)) > 0.5  # local width along world x
        w_m, d_m = (sx, sy) if along_x else (sy, sx)
        # the back of the box (+y local) in the world
        back_dir = np.array([-math.sin(yaw), math.cos(yaw)])
        centre = np.array([cx, cy])
        back = centre + back_dir * d_m / 2
        w_lo, d_lo, _ = cat.size_min
        w_hi, d_hi, _ = cat.size_max
        if articulated:
            d = float(np.clip(d_m, d_lo, d_hi))
            w = _carcass_width(grid, back, back_dir, w_m, d, yaw) or w_m
        else:
            d = float(np.clip(d_m, d_lo, d_hi))
            w = w_m
        w = float(np.clip(w, w_lo, w_hi))
        # an articulated one keeps its back (its opened fronts stood in front); a box deeper than
        # the category keeps its back too (the wall); one seen shallower than the category keeps
        # its front, the face the views saw (the back was hidden)
        c = back - back_dir * d / 2 if articulated or d_m >= d else centre - back_dir * d_m / 2 + back_dir * d / 2
        if articulated:  # centred on the carcass found along the back
            c = c + _along(yaw) * _carcass_offset(grid, back, back_dir, w_m, d, yaw)
        elif w > w_m + 1e-6:  # seen narrower than the category: grown where no floor was seen
            grow = (w - w_m) / 2
            c = min((c + _along(yaw) * k for k in (0.0, -grow, grow)),
                    key=lambda p: 1.0 - _unseen_fraction(grid, free_seen, _inside(Pose2D(p[0], p[1], yaw), w, d)))
        pose = Pose2D(float(c[0]), float(c[1]), yaw)
        fit = _misfit(w_m if not articulated else w, w_lo, w_hi) + (0.0 if articulated else _misfit(d_m, d_lo, d_hi))
        score = 2.0 * fit
        if cat.placement == "wall":
            score += 1.0 - _unseen_fraction(grid, free_seen, _strip(pose, w, d, 0.08, 0.25))
            front = _strip(Pose2D(pose.x, pose.y, yaw + math.pi), w, d, 0.15, 0.4)
            score += _unseen_fraction(grid, free_seen, front)  # the front faces seen floor
        if best is None or score < best[0] - 1e-9:
            best = (score, pose, w, d)
    _, pose, w, d = best
    h = float(np.clip(top, cat.size_min[2], cat.size_max[2]))
    model = build_furniture(cat.kind, (w, d, h), **cat.params)
    travel = {}
    joints = {j.name: j for j in model.joints}
    surfaces = []
    for s in model.surfaces:
        xy = pose.transform(s.cx, s.cy)
        surfaces.append(SurfaceRect(entry.receptacle_id, s.id, (float(xy[0]), float(xy[1])), pose.yaw,
                                    (s.hx, s.hy), s.z, enclosed=s.enclosed))
        if s.link != "body" and s.joint in joints and joints[s.joint].kind == "prismatic":
            travel[s.id] = float(joints[s.joint].upper)
    return ReceptacleModel(entry.receptacle_id, entry.category, pose, (w, d, h), tuple(surfaces), travel)


def _along(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw), math.sin(yaw)])


def _occupied_run(grid: M2D, back: np.ndarray, back_dir: np.ndarray, w_m: float, d: float,
                  yaw: float) -> tuple[float, float] | None:
    """(lo, hi) along the width of the occupied cells on a line a third of the depth in front of
    the back, within the measured width: the closed carcass in the map."""
    line = back - back_dir * min(d / 3, 0.2)
    xs = np.arange(-w_m / 2, w_m / 2 + 1e-9, grid.resolution_m / 2)
    pts = line[None, :] + xs[:, None] * _along(yaw)[None, :]
    rc = grid.world_to_cell(pts)
    ok = grid.in_bounds(rc)
    occ = np.zeros(len(xs), bool)
    occ[ok] = grid.occupied[rc[ok, 0], rc[ok, 1]]
    if not occ.any():
        return None
    k = np.flatnonzero(occ)
    return float(xs[k[0]]), float(xs[k[-1]])


def _carcass_width(grid, back, back_dir, w_m, d, yaw) -> float | None:
    run = _occupied_run(grid, back, back_dir, w_m, d, yaw)
    return None if run is None else run[1] - run[0] + grid.resolution_m


def _carcass_offset(grid, back, back_dir, w_m, d, yaw) -> float:
    run = _occupied_run(grid, back, back_dir, w_m, d, yaw)
    return 0.0 if run is None else (run[0] + run[1]) / 2


def fit_receptacles(entries: Sequence[ReceptacleEntry], grid: M2D) -> tuple[ReceptacleModel, ...]:
    """:func:`fit_receptacle` for each entry of ``R``."""
    return tuple(fit_receptacle(e, grid) for e in entries)


def agent_episode_from_perception(episode_id: str, split: str, start: Pose2D, objects: Sequence[ObjectEntry],
                                  receptacles: Sequence[ReceptacleEntry], floor: FloorEvidence) -> AgentEpisode:
    """The agent's view of an episode from its goal-state exploration: ``M^2D`` from the depth
    of every view it processed (``floor``), the receptacles of ``R`` fitted to the catalog
    (:func:`fit_receptacle`), each goal object's support from its box, a point per room (the
    mean centre of the room's receptacles: the agent knows rooms by what it saw in them), the
    walls from the points seen above any furniture (:meth:`FloorEvidence.walls`)."""
    grid = floor.to_m2d()
    models = fit_receptacles(receptacles, grid)
    support = {}
    for o in objects:
        s = support_of_box(o.box, models)
        if s is not None:
            support[o.object_id] = s
    rooms: dict[str, list[tuple[float, float]]] = {}
    for r, m in zip(receptacles, models):
        rooms.setdefault(r.room, []).append((m.pose.x, m.pose.y))
    centres = {k: (float(np.mean([p[0] for p in v])), float(np.mean([p[1] for p in v]))) for k, v in rooms.items()}
    return AgentEpisode(episode_id, split, start, tuple(objects), tuple(receptacles), models, grid, support,
                        centres, "perceived", walls=floor.walls(grid) & grid.occupied)
