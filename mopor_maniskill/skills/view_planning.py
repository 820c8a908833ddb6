"""Looks that complete the coverage of a receptacle's surfaces during the goal-state exploration.

The exploration's fixed looks (:mod:`.explore`) see almost every object; what they miss sits
where no fixed stand shows it at enough pixels: the back of a low shelf under a higher one when
the stand far enough out is taken by an island, a spot behind a tall object, the far end of a
long counter. After a receptacle's fixed looks, :meth:`CoveragePlanner.looks` asks the phase's
:class:`~.coverage.SurfaceCoverage` (every view so far, occlusion by the rendered depth included)
which sample points of its surfaces are still not seen at the pixel density a *probe* object
needs (:attr:`CoverageConfig.probe_sizes`, smallest first), leaving out the spots under objects
already perceived. For each reachable stand on a ring around the receptacle it predicts by ray
casting (the furniture's geometry, its open door panels and the perceived objects' boxes as
occluders: :func:`mopor_maniskill.core.visibility.points_in_view`) how many of those points a
look from there would cover, and drives to the best stand per metre of detour; it stops when
nothing is left uncovered, no stand covers enough (:attr:`CoverageConfig.min_gain_points`,
:attr:`CoverageConfig.min_gain_fraction`) for any probe, or after :attr:`CoverageConfig.max_looks`
looks. A look that adds no unseen surface is never planned.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from mopor_maniskill.core.boxes import BoxArray
from mopor_maniskill.core.episode import Pose2D
from mopor_maniskill.core.status import SkillStatus
from mopor_maniskill.core.visibility import VisibilityConfig, points_in_view, scene_boxes
from mopor_maniskill.core.world_model import SkillResult

from . import motion
from .coverage import SurfaceCoverage, object_pixels
from .primitives import SkillContext, navigate
from .scene import open_door_footprints

__all__ = ["COVERAGE_LOOK", "CoverageConfig", "CoveragePlanner", "candidate_stands"]

COVERAGE_LOOK = "coverage_look"
"""The ``skill`` of a completion look's :class:`SkillResult` (an exploration report counts them)."""


@dataclass(frozen=True)
class CoverageConfig:
    """How the exploration completes the coverage of receptacle surfaces."""

    probe_sizes: tuple[tuple[float, float, float], ...] = ((0.05, 0.05, 0.04), (0.08, 0.08, 0.08))
    """The objects a covered spot must show at :attr:`min_pixels` (x, y, h in metres), smallest
    first; a look is planned for the smallest probe some reachable stand can still cover. At 128
    pixels the first is covered out to about 1.6 m (where a marker seen end-on still spans 4
    pixels), the second, a cup or a can, out to about 2.6 m (the back of a low shelf under a
    higher one is seen only from far out)."""
    min_pixels: float = 5.0
    """Pixels a probe must span at a covered spot (detection needs 4)."""
    distances_m: tuple[float, ...] = (0.45, 0.8, 1.15, 1.55, 2.0)
    """Stand distances from the receptacle's side, on the candidate ring."""
    bearing_step_deg: float = 20.0
    """Angular step of the candidate ring (round an open receptacle; within
    :attr:`front_arc_deg` of the front of an articulated one, whose doors open forward)."""
    front_arc_deg: float = 70.0
    """Half-angle of the candidate arc in front of an articulated receptacle."""
    max_looks: int = 2
    """Completion looks per call (per receptacle, per opened door group)."""
    min_gain_points: int = 1
    """A look is planned only when it is predicted to cover at least this many sample points..."""
    min_gain_fraction: float = 0.1
    """... and, for every probe but the last, this share of the points still uncovered for its
    probe (a look that shows 3 of 86 uncovered spots is not worth a detour; the next probe's far
    stands may show the rest). The last probe has no next one: any look it is predicted to
    cover :attr:`min_gain_points` from is taken, within :attr:`max_looks` (a pitcher in the
    middle of a cabinet's bottom shelf, under the shelf above, showed from one far stand only,
    which covered 3 of the 76 spots still open)."""
    detour_weight_m: float = 2.0
    """A look's score is its newly covered points divided by ``1 + metres / detour_weight_m``."""

    def __post_init__(self):
        if not self.probe_sizes or any(len(p) != 3 or min(p) <= 0 for p in self.probe_sizes):
            raise ValueError(f"CoverageConfig.probe_sizes must be triples of positive extents, got {self.probe_sizes!r}")
        if self.max_looks < 0:
            raise ValueError(f"CoverageConfig.max_looks must be >= 0, got {self.max_looks}")


def candidate_stands(rec, config: CoverageConfig, front_only: bool) -> list[tuple[float, float]]:
    """Stand points on rings round ``rec`` (its footprint grown by each of ``distances_m``), at
    every ``bearing_step_deg`` of the bearing from its centre; only within ``front_arc_deg`` of its
    front with ``front_only``."""
    w, d = rec.size[0] / 2, rec.size[1] / 2
    out = []
    step = math.radians(config.bearing_step_deg)
    arc = math.radians(config.front_arc_deg)
    n = round(2 * math.pi / step)
    for k in range(n):
        b = -math.pi / 2 + k * step  # local bearing; the front is -y
        off = (b + math.pi / 2 + math.pi) % (2 * math.pi) - math.pi
        if front_only and abs(off) > arc + 1e-9:
            continue
        dx, dy = math.cos(b), math.sin(b)
        # where the ray from the centre leaves the footprint rectangle
        t = min(w / abs(dx) if abs(dx) > 1e-9 else math.inf, d / abs(dy) if abs(dy) > 1e-9 else math.inf)
        for dist in config.distances_m:
            out.append(rec.pose.transform(dx * (t + dist), dy * (t + dist)))
    return out


class CoveragePlanner:
    """Plans completion looks for one exploration (one phase's :class:`SurfaceCoverage`)."""

    def __init__(self, ctx: SkillContext, coverage: SurfaceCoverage, config: CoverageConfig = CoverageConfig()):
        self.ctx = ctx
        self.coverage = coverage
        self.config = config
        self._static: dict[str | None, np.ndarray] = {}

    def covered(self, rec, surface_ids: Sequence[str], objects=()) -> bool:
        """Whether every spot of ``surface_ids`` of ``rec`` (closed enclosures aside) was seen at
        the pixels the smallest probe needs, the spots under ``objects`` (boxes) left out."""
        probe = self.config.probe_sizes[0]
        return not len(self.coverage.uncovered_points(rec.id, set(surface_ids), probe, self.config.min_pixels,
                                                      list(objects)))

    def occluders(self, rec, objects) -> np.ndarray:
        """Furniture and walls (``rec``'s moving parts where they stand when closed left out
        while any of its joints is open, its open door panels where they stand then) and
        ``objects`` (boxes), as (M, 6) AABBs."""
        is_open = rec.articulated and bool(np.any(np.abs(self.ctx.env.unwrapped.receptacle_qpos(rec.id)) > 1e-2))
        key = rec.id if is_open else None
        if key not in self._static:
            self._static[key] = scene_boxes(self.ctx.spec, opened=key)
        boxes = [self._static[key]]
        if is_open:  # the open door panels, standing out in front, occlude what is behind them
            for fp in open_door_footprints(rec, self.ctx.env.unwrapped.receptacle_qpos(rec.id)):
                c = np.asarray(fp.corners(), dtype=float)
                boxes.append(np.array([[*c.min(axis=0), 0.0, *c.max(axis=0), rec.size[2]]]))
        if objects:
            a = BoxArray.from_boxes(list(objects)).aabb()
            boxes.append(np.concatenate([a.center - a.half, a.center + a.half], axis=1))
        return np.concatenate(boxes)

    def _best_stand(self, rec, pts, probe, objects, maps, used, vis, fxfy):
        """(stand, face, map) of the reachable candidate stand (not near one ``used``) whose look is
        predicted to cover the most of ``pts`` for ``probe`` per metre of detour, or None."""
        config = self.config
        last = probe == config.probe_sizes[-1]
        min_gain = config.min_gain_points if last else max(config.min_gain_points, config.min_gain_fraction * len(pts))
        occ = self.occluders(rec, objects)
        face = (float(pts[:, 0].mean()), float(pts[:, 1].mean()))
        p = motion.base_pose(self.ctx.env)
        here = (float(p[0]), float(p[1]))
        best = None
        for stand in candidate_stands(rec, config, front_only=rec.articulated):
            # the first map with a way there: where the base stands inside the drawn-in swing of
            # open doors, that map has none from here and the plain one is asked
            for geo in maps:
                app = geo.approach(stand, max_snap_m=0.15)
                if app.ok and math.isfinite(metres := float(geo.distance(here, app.xy))):
                    break
            else:
                continue
            if any(math.dist(app.xy, u) < 0.3 for u in used):
                continue
            yaw = math.atan2(face[1] - app.xy[1], face[0] - app.xy[0])
            seen, rays = points_in_view(pts, Pose2D(app.xy[0], app.xy[1], yaw), occ, vis)
            if not seen.any():
                continue
            rho = np.linalg.norm(rays[seen], axis=1)
            gain = int(np.sum(object_pixels(fxfy / rho ** 2, rays[seen, 2] / rho, probe) >= config.min_pixels))
            if gain < min_gain:
                continue
            score = gain / (1.0 + metres / config.detour_weight_m)
            if best is None or score > best[0]:
                best = (score, (float(app.xy[0]), float(app.xy[1])), face, geo)
        return None if best is None else best[1:]

    def looks(self, rec, surface_ids: Sequence[str], objects=(), geodesics=None) -> list[SkillResult]:
        """Looks that cover what is still uncovered of ``surface_ids`` of ``rec`` (see the module
        docstring). ``objects``: the boxes of the perceived objects, whose footprints are left out
        and which occlude. ``geodesics``: plan on this map first (e.g. with
        open doors drawn in), then on the context's. A look that does not reach its stand counts
        as a look from where the base stopped."""
        ctx, config, cov = self.ctx, self.config, self.coverage
        out: list[SkillResult] = []
        if cov.intrinsic is None:
            return out
        h, w = cov.image_size
        vis = VisibilityConfig(width=w, height=h)
        fxfy = float(cov.intrinsic[0, 0] * cov.intrinsic[1, 1])
        maps = [ctx.geodesics] if geodesics is None or geodesics is ctx.geodesics else [geodesics, ctx.geodesics]
        boxes = list(objects)
        used: list[tuple[float, float]] = []
        for _ in range(config.max_looks):
            plan = None
            for probe in config.probe_sizes:
                pts = cov.uncovered_points(rec.id, set(surface_ids), probe, config.min_pixels, boxes)
                if len(pts):
                    plan = self._best_stand(rec, pts, probe, objects, maps, used, vis, fxfy)
                    if plan is not None:
                        break
            if plan is None:
                break
            xy, face, geo = plan
            used.append(xy)
            r = navigate(ctx, xy, face=face, geodesics=None if geo is ctx.geodesics else geo)
            out.append(replace(r, skill=COVERAGE_LOOK) if r.success else
                       replace(r, skill=COVERAGE_LOOK, success=True, reason="", status=SkillStatus.OK))
            if r.status is SkillStatus.NAV_NO_PATH:
                break
        return out
