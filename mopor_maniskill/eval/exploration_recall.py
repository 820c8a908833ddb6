"""How completely the goal-state exploration perceives the objects: recall per object.

One benchmark episode at a time, the env is reset to its goal phase and explored exactly as
:meth:`~mopor_maniskill.eval.runner.EpisodeRunner.explore_goal` does for a method (its perception
settings included); every object of the episode becomes one :class:`ObjectRecall` row: whether
the method's perception put it in ``O``, and, from a ground-truth pipeline fed the same views,
in how many views it showed at least the detection threshold of pixels and at most how many
pixels it ever covered. Rows are grouped by object size (:func:`size_bucket`) and by where the
object sits (:func:`location_class`). ``mopor skills recall`` runs this over splits and writes
``objects.csv`` and ``episodes.csv``.
"""

from __future__ import annotations

import csv
import time
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from mopor_maniskill.core.episode import EpisodeSpec, ReceptacleSpec, SurfaceSpec

__all__ = [
    "LOCATION_CLASSES",
    "SIZE_BUCKETS",
    "EpisodeRecall",
    "ObjectRecall",
    "location_class",
    "read_rows",
    "recall_table",
    "size_bucket",
    "write_rows",
]

LOCATION_CLASSES = ("open_top", "shelf", "drawer", "cabinet", "fridge")
"""Where a goal placement is: an open top (a receptacle's upper surface), an open shelf below
it, inside a drawer, behind a cabinet's doors, inside a fridge."""

SIZE_BUCKETS = (("small", 0.05), ("medium", 0.10), ("large", float("inf")))
"""Buckets of an object's middle extent (m), the width it shows from its best side: below 5 cm
(a marker, keys, a screwdriver), below 10 cm, the rest."""


def location_class(rec: ReceptacleSpec, surface: SurfaceSpec) -> str:
    """The :data:`LOCATION_CLASSES` entry of ``surface`` of ``rec``."""
    joints = {j.name: j for j in rec.joints}
    if surface.joint is not None and surface.joint in joints and joints[surface.joint].kind == "prismatic":
        return "drawer"
    if surface.enclosed:
        return "fridge" if rec.category == "fridge" else "cabinet"
    return "open_top" if surface.z >= rec.size[2] - 0.05 else "shelf"


def size_bucket(size: Sequence[float]) -> str:
    """The :data:`SIZE_BUCKETS` name of an object of extents ``size``."""
    m = float(np.median(size))
    return next(name for name, limit in SIZE_BUCKETS if m < limit)


@dataclass(frozen=True)
class ObjectRecall:
    """One object of one explored episode."""

    split: str
    seed: int
    index: int
    episode_id: str
    object_id: str
    category: str
    size_m: float
    """The object's middle extent (see :data:`SIZE_BUCKETS`)."""
    size_bucket: str
    location: str
    """Its goal placement's :data:`LOCATION_CLASSES` entry."""
    receptacle: str
    """The goal receptacle's category."""
    found: bool
    """Whether the method's perception put it in the goal object list ``O``."""
    views: int
    """Views in which it covered at least the detection threshold of pixels (ground truth)."""
    max_pixels: int
    """The most pixels it covered in any one view (ground truth)."""
    observable: bool
    """Whether some stand the exploration could reach shows it (ray cast over the furniture and
    every other object at its goal; at least a quarter of its surface samples and 4 estimated
    pixels): False for an object hidden behind others from everywhere. Computed for missed
    objects; True for found ones."""


@dataclass(frozen=True)
class EpisodeRecall:
    """One explored episode: its objects found, and what the exploration cost."""

    split: str
    seed: int
    index: int
    episode_id: str
    n_objects: int
    n_found: int
    exploration_m: float
    n_views: int
    seconds: float
    coverage_looks: int
    """Completion looks the exploration planned (:mod:`mopor_maniskill.skills.view_planning`)."""
    coverage_m: float
    """Metres driven for them."""
    missed: str
    """The ids of the objects not found, space-separated."""

    @property
    def complete(self) -> bool:
        return self.n_found == self.n_objects


def observable_from_stands(spec: EpisodeSpec, object_id: str, geodesics, width: int = 128) -> bool:
    """Whether a reachable stand round the object's goal receptacle (the completion looks'
    candidate stands, :func:`mopor_maniskill.skills.view_planning.candidate_stands`) shows it in
    the goal state: its receptacle open, the furniture and every other object occluding."""
    import math

    from mopor_maniskill.core.episode import Pose2D
    from mopor_maniskill.core.visibility import (
        VisibilityConfig,
        estimated_pixels,
        object_box,
        object_sample_points,
        points_in_view,
        scene_boxes,
    )
    from mopor_maniskill.skills.view_planning import CoverageConfig, candidate_stands

    o = spec.object(object_id)
    rec = spec.receptacle(o.goal.receptacle_id)
    pts = object_sample_points(o, o.goal)
    occ = np.concatenate([scene_boxes(spec, opened=rec.id if rec.articulated else None),
                          np.array([object_box(x, x.goal) for x in spec.objects if x.id != object_id]).reshape(-1, 6)])
    cfg = VisibilityConfig(width=width, height=width)
    for stand in candidate_stands(rec, CoverageConfig(), front_only=rec.articulated):
        app = geodesics.approach(stand, max_snap_m=0.15)
        if not app.ok:
            continue
        pose = Pose2D(app.xy[0], app.xy[1], math.atan2(o.goal.position[1] - app.xy[1], o.goal.position[0] - app.xy[0]))
        seen, rays = points_in_view(pts, pose, occ, cfg)
        frac = float(seen.mean())
        dist = float(np.linalg.norm(rays.mean(axis=0)))
        if frac >= cfg.min_fraction and estimated_pixels(o.size, frac, dist, cfg) >= cfg.min_pixels:
            return True
    return False


def objects_of(spec: EpisodeSpec, seed: int, index: int, found: Iterable[str], views: dict[str, int],
               max_pixels: dict[str, int], observable: dict[str, bool] | None = None) -> list[ObjectRecall]:
    """The :class:`ObjectRecall` rows of one explored episode (``observable``: per missed object,
    see :func:`observable_from_stands`; True where absent)."""
    found = set(found)
    observable = observable or {}
    rows = []
    for o in spec.objects:
        rec = spec.receptacle(o.goal.receptacle_id)
        surface = next(s for s in rec.surfaces if s.id == o.goal.surface_id)
        rows.append(ObjectRecall(spec.split, seed, index, spec.episode_id, o.id, o.category,
                                 round(float(np.median(o.size)), 4), size_bucket(o.size), location_class(rec, surface),
                                 rec.category, o.id in found, int(views.get(o.id, 0)),
                                 int(max_pixels.get(o.id, 0)), bool(observable.get(o.id, True))))
    return rows


def explore_episode(env, spec: EpisodeSpec, method: str, seed: int, index: int, config=None
                    ) -> tuple[EpisodeRecall, list[ObjectRecall]]:
    """Reset ``env`` to ``spec`` (episode ``index`` of generator seed ``seed``), explore its goal
    state as ``method``'s runner in ``mopor eval`` does (same runner seed), and grade it."""
    from mopor_maniskill.eval.runner import EpisodeRunner
    from mopor_maniskill.perception import PerceptionConfig
    from mopor_maniskill.perception.detect import detect
    from mopor_maniskill.perception.frames import CameraFrame
    from mopor_maniskill.skills.scene import gt_boxes
    from mopor_maniskill.skills.view_planning import COVERAGE_LOOK

    env.reset(options={"episode": spec.to_dict(), "phase": "goal"})
    runner = EpisodeRunner(env, method, config, seed=seed * 1000 + index)
    watch = PerceptionConfig(mode="gt")
    views: dict[str, int] = defaultdict(int)
    max_px: dict[str, int] = defaultdict(int)
    process = runner.ctx.process

    def graded(obs):
        out = process(obs)
        frame = CameraFrame.from_obs(obs)
        for d in detect(frame, env.unwrapped.segment_table, watch, gt_boxes=gt_boxes(env)):
            if d.kind == "object":
                views[d.instance_id] += 1
                max_px[d.instance_id] = max(max_px[d.instance_id], d.pixels)
        return out

    runner.ctx.process = graded
    t0 = time.perf_counter()
    rep = runner.explore_goal()
    seconds = time.perf_counter() - t0
    found = {o.object_id for o in runner.goal_objects}
    hidden = {o.id: observable_from_stands(spec, o.id, runner.ctx.geodesics, runner.config.camera)
              for o in spec.objects if o.id not in found}
    objs = objects_of(spec, seed, index, found, views, max_px, hidden)
    missed = " ".join(r.object_id for r in objs if not r.found)
    looks = [r for r in rep.results if r.skill == COVERAGE_LOOK]
    ep = EpisodeRecall(spec.split, seed, index, spec.episode_id, len(objs), sum(r.found for r in objs),
                       round(rep.traversal_m, 2), rep.n_views, round(seconds, 2), len(looks),
                       round(sum(r.traversal_m for r in looks), 2), missed)
    return ep, objs


def write_rows(path: Path, rows: Sequence, append: bool = True) -> None:
    """Append dataclass ``rows`` to the CSV at ``path`` (header written when the file is new)."""
    if not rows:
        return
    path = Path(path)
    new = not path.exists() or not append
    with path.open("w" if new else "a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=[fl.name for fl in fields(rows[0])])
        if new:
            w.writeheader()
        for r in rows:
            w.writerow(asdict(r))


def read_rows(path: Path, cls):
    """Rows of dataclass ``cls`` from a CSV written by :func:`write_rows`."""
    types = {f.name: f.type for f in fields(cls)}
    conv = {"int": int, "float": float, "bool": lambda s: s == "True", "str": str}
    with Path(path).open(newline="") as f:
        return [cls(**{k: conv[types[k]](v) for k, v in row.items()}) for row in csv.DictReader(f)]


def recall_table(objects: Sequence[ObjectRecall], episodes: Sequence[EpisodeRecall]) -> str:
    """A plain-text summary: recall overall, by size bucket, by location, by split; episodes
    complete; exploration metres per split."""
    lines = []

    def rate(rows) -> str:
        n = len(rows)
        k = sum(r.found for r in rows)
        return f"{k}/{n} = {k / n:.4f}" if n else "-"

    lines.append(f"objects found: {rate(objects)}")
    n_missed = sum(not o.found for o in objects)
    n_hidden = sum(not o.found and not o.observable for o in objects)
    lines.append(f"missed: {n_missed}, of which hidden from every reachable stand: {n_hidden}")
    lines.append(f"episodes complete: {sum(e.complete for e in episodes)}/{len(episodes)}")
    for key, values in (("size_bucket", [b for b, _ in SIZE_BUCKETS]), ("location", LOCATION_CLASSES),
                        ("split", sorted({o.split for o in objects}))):
        lines.append(f"by {key}:")
        for v in values:
            rows = [o for o in objects if getattr(o, key) == v]
            if rows:
                lines.append(f"  {v:12s} {rate(rows)}")
    lines.append("exploration per split (means: metres, views, seconds, coverage looks and their metres):")
    for s in sorted({e.split for e in episodes}):
        es = [e for e in episodes if e.split == s]
        lines.append(f"  {s:12s} {np.mean([e.exploration_m for e in es]):7.1f} m "
                     f"{np.mean([e.n_views for e in es]):6.0f} views {np.mean([e.seconds for e in es]):6.1f} s "
                     f"{np.mean([e.coverage_looks for e in es]):5.1f} looks {np.mean([e.coverage_m for e in es]):5.1f} m"
                     f"  (n={len(es)})")
    missed = [o for o in objects if not o.found]
    if missed:
        lines.append("missed objects (split index id category size location receptacle views max_px observable):")
        for o in missed:
            lines.append(f"  {o.split} {o.index} {o.object_id} {o.category} {o.size_m:.3f} {o.location} "
                         f"{o.receptacle} {o.views} {o.max_pixels} {o.observable}")
    return "\n".join(lines)
