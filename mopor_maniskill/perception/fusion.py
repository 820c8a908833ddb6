"""Fusing detections over many views into ``O`` (objects) and ``R`` (receptacles).

In gt mode an instance's entry is its simulator box. In rgbd mode the world points of every
view are pooled per instance, cleaned (open3d's statistical outlier removal, then DBSCAN keeping
the largest cluster, its radius growing with the point spacing: :mod:`.dbscan` gives open3d's
labels) and boxed: the axis-aligned box of the remaining points (objects
and furniture in these scenes are axis-aligned; only the visible surfaces contribute, so boxes
of partly seen things are smaller than the truth; each object entry keeps the mean camera
position that saw it, so a user of the box knows which side was hidden). Labels are a majority vote over views, which
undoes occasional label confusion.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping

import numpy as np

from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.core.world_model import ObjectEntry, ReceptacleEntry

from .dbscan import dbscan_labels
from .detect import Detection, PerceptionConfig

__all__ = ["SceneMemory", "box_from_points", "clean_points"]

_MIN_EXTENT_M = 0.01


def clean_points(points: np.ndarray, config: PerceptionConfig) -> np.ndarray:
    """Statistical outlier removal and largest DBSCAN cluster (open3d); returns kept points."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) < max(8, config.outlier_neighbours + 1):
        return pts
    import open3d as o3d  # heavy import, only in rgbd mode

    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    pc, _ = pc.remove_statistical_outlier(nb_neighbors=config.outlier_neighbours, std_ratio=config.outlier_std_ratio)
    kept = np.asarray(pc.points)
    if len(kept) < 8:
        return kept if len(kept) else pts
    # far views sample sparsely: the radius follows the point spacing so one object stays one cluster
    spacing = float(np.median(np.asarray(pc.compute_nearest_neighbor_distance())))
    eps = max(config.cluster_eps_m, 3.0 * spacing)
    lab = dbscan_labels(kept, eps, 3)  # open3d's cluster_dbscan labels, faster on dense clouds
    if (lab >= 0).any():
        best = np.bincount(lab[lab >= 0]).argmax()
        kept = kept[lab == best]
    return kept


def box_from_points(points: np.ndarray) -> Box3D:
    """Axis-aligned box of ``points`` (extents at least 1 cm)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0:
        raise ValueError("box_from_points: no points")
    lo, hi = pts.min(0), pts.max(0)
    size = np.maximum(hi - lo, _MIN_EXTENT_M)
    return Box3D(tuple(float(v) for v in (lo + hi) / 2), tuple(float(v) for v in size), 0.0)


class SceneMemory:
    """Accumulates detections of one phase (goal or current) and summarises them.

    ``articulated`` names receptacle categories/ids known to have joints (for R's flag);
    ``room_names`` maps room ids to the names used in receptacle labels (e.g. room types).
    """

    def __init__(self, config: PerceptionConfig, articulated: Iterable[str] = (),
                 room_names: Mapping[str, str] | None = None):
        self.config = config
        self.articulated = set(articulated)
        self.room_names = dict(room_names or {})
        self._labels: dict[tuple[str, str], Counter] = {}
        self._room: dict[tuple[str, str], str] = {}
        self._boxes: dict[tuple[str, str], Box3D] = {}
        self._points: dict[tuple[str, str], list[np.ndarray]] = {}
        self._n_points: dict[tuple[str, str], int] = {}
        self._views: Counter = Counter()
        self._view_sum: dict[tuple[str, str], np.ndarray] = {}  # point-weighted sum of viewpoints
        self._cache: dict[tuple[str, str], Box3D] = {}
        self._rough: dict[tuple[str, str], Box3D] = {}
        self._rng = np.random.default_rng(config.seed + 7919)
        self.n_frames = 0

    def add(self, detections: Iterable[Detection]) -> None:
        self.n_frames += 1
        for d in detections:
            key = (d.kind, d.instance_id)
            self._labels.setdefault(key, Counter())[d.label] += 1
            self._room[key] = d.room
            self._views[key] += 1
            if d.box is not None:
                self._boxes[key] = d.box
            if d.points is not None and len(d.points):
                self._points.setdefault(key, []).append(np.asarray(d.points, dtype=np.float32))
                self._n_points[key] = self._n_points.get(key, 0) + len(d.points)
                if d.viewpoint is not None:
                    acc = self._view_sum.setdefault(key, np.zeros(4))
                    acc[:3] += len(d.points) * np.asarray(d.viewpoint, dtype=np.float64)
                    acc[3] += len(d.points)
                if self._n_points[key] > 2 * self.config.max_points_per_instance:
                    self._thin(key)
                self._cache.pop(key, None)
                self._rough.pop(key, None)

    def _thin(self, key) -> None:
        pts = np.concatenate(self._points[key])
        keep = self._rng.choice(len(pts), self.config.max_points_per_instance, replace=False)
        self._points[key] = [pts[keep]]
        self._n_points[key] = len(keep)

    def forget(self, kind: str, instance_id: str) -> None:
        """Drop everything fused for one instance (e.g. an object the agent just moved: its old
        points would otherwise be fused with the new ones into one box spanning both places)."""
        key = (kind, instance_id)
        for store in (self._labels, self._room, self._boxes, self._points, self._n_points, self._cache,
                      self._view_sum, self._rough):
            store.pop(key, None)
        self._views.pop(key, None)

    def seen(self, kind: str) -> set[str]:
        return {k[1] for k in self._views if k[0] == kind}

    def _box(self, key) -> Box3D | None:
        if key in self._boxes:
            return self._boxes[key]
        if key not in self._points:
            return None
        if key not in self._cache:
            pts = clean_points(np.concatenate(self._points[key]), self.config)
            self._cache[key] = box_from_points(pts)
        return self._cache[key]

    def _viewpoint(self, key) -> tuple[float, float, float] | None:
        acc = self._view_sum.get(key)
        if acc is None or acc[3] <= 0:
            return None
        return tuple(float(v) for v in acc[:3] / acc[3])

    def _label(self, key) -> str:
        return min(self._labels[key].items(), key=lambda kv: (-kv[1], kv[0]))[0]

    def rough_boxes(self, kind: str = "object") -> list[Box3D]:
        """A box per instance of ``kind`` seen so far, cheaply: the simulator box in gt mode, else
        the 2nd-98th percentile box of the pooled points (no outlier removal, no clustering),
        for planning the next views while the views come in."""
        out = []
        for key in (k for k in self._views if k[0] == kind):
            if key in self._boxes:
                out.append(self._boxes[key])
                continue
            if key not in self._points:
                continue
            if key not in self._rough:
                pts = np.concatenate(self._points[key])
                lo, hi = np.percentile(pts, [2, 98], axis=0)
                self._rough[key] = box_from_points(np.stack([lo, hi]))
            out.append(self._rough[key])
        return out

    def objects(self) -> tuple[ObjectEntry, ...]:
        """``O``: one entry per object instance seen."""
        out = []
        for key in sorted(k for k in self._views if k[0] == "object"):
            box = self._box(key)
            if box is not None:
                out.append(ObjectEntry(key[1], self._label(key), box.center, box, int(self._views[key]),
                                       viewpoint=self._viewpoint(key)))
        return tuple(out)

    def receptacles(self) -> tuple[ReceptacleEntry, ...]:
        """``R``: one entry per receptacle instance seen, labelled ``room|category``."""
        out = []
        for key in sorted(k for k in self._views if k[0] == "receptacle"):
            box = self._box(key)
            if box is None:
                continue
            cat = self._label(key)
            room = self.room_names.get(self._room[key], self._room[key])
            art = key[1] in self.articulated or cat in self.articulated
            out.append(ReceptacleEntry(key[1], room, cat, box.center, box, art))
        return tuple(out)
