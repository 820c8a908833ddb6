"""Grounding: the one step that maps a perceived entry of learned perception to a simulator id.

The skills act on simulator ids (pick and place take an object id, the scorer reads them), so
the learned memory (:class:`~mopor_maniskill.perception.tracks.LearnedMemory`) asks a grounder
which simulator object or receptacle sits where a track's fused box is. The rule uses positions
only (never a label or the segmentation): an object box grounds to the simulator object whose
box comes within ``object_gap_m`` of it (the nearest centre among several); a receptacle box
grounds to the receptacle whose footprint, grown by ``receptacle_margin_m``, holds the box's
centre (the nearest centre among several). Nothing there: None, a false detection. See
docs/design.md, "Learned perception".
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mopor_maniskill.core.boxes import Box3D

from .scene import object_yaw

__all__ = ["PositionGrounder"]


class PositionGrounder:
    """Grounds perceived boxes to the simulator ids of ``env`` (positions read at each call;
    :meth:`ground_all` reads them once for many boxes: the learned memory's reads)."""

    def __init__(self, env, object_gap_m: float = 0.05, receptacle_margin_m: float = 0.2):
        self.env = env
        self.object_gap_m = float(object_gap_m)
        self.receptacle_margin_m = float(receptacle_margin_m)
        self._receptacles = None  # the spec's receptacles as arrays (they do not move)

    def __call__(self, kind: str, box: Box3D) -> tuple[str, str] | None:
        return self.ground_all(kind, [box])[0]

    def ground_all(self, kind: str, boxes: Sequence[Box3D]) -> list[tuple[str, str] | None]:
        """The grounding of each box of ``kind`` (the rule of the module docstring)."""
        if kind not in ("object", "receptacle") or not boxes:
            return [None] * len(boxes)
        c = np.array([b.center for b in boxes], dtype=float).reshape(-1, 3)
        half = np.array([b.size for b in boxes], dtype=float).reshape(-1, 3) / 2
        if kind == "object":
            return self._objects(c, half)
        return self._receptacles_at(c)

    def _objects(self, c: np.ndarray, half: np.ndarray) -> list[tuple[str, str] | None]:
        u = self.env.unwrapped
        spec = u.episode_spec
        pos = u.object_positions()
        if not pos:
            return [None] * len(c)
        ids = list(pos)
        p = np.array([pos[i] for i in ids], dtype=float)
        size = np.array([spec.object(i).size for i in ids], dtype=float)
        yaw = np.array([object_yaw(self.env, i) for i in ids])
        cy, sy = np.abs(np.cos(yaw)), np.abs(np.sin(yaw))
        oh = np.stack([cy * size[:, 0] + sy * size[:, 1], sy * size[:, 0] + cy * size[:, 1], size[:, 2]], 1) / 2
        d = c[:, None, :] - p[None]  # boxes x objects x 3
        gap = np.maximum(0.0, np.abs(d) - half[:, None, :] - oh[None])
        near = np.linalg.norm(gap, axis=2) <= self.object_gap_m
        dist = np.where(near, np.linalg.norm(d, axis=2), np.inf)
        best = dist.argmin(axis=1)  # the nearest centre; ties: the first object
        return [(ids[int(j)], "") if near[k, j] else None for k, j in enumerate(best)]

    def _receptacles_at(self, c: np.ndarray) -> list[tuple[str, str] | None]:
        if self._receptacles is None:
            recs = list(self.env.unwrapped.episode_spec.receptacles)
            self._receptacles = (recs, np.array([[r.pose.x, r.pose.y, r.pose.yaw, r.size[0], r.size[1]] for r in recs],
                                                dtype=float).reshape(-1, 5))
        recs, a = self._receptacles
        if not recs:
            return [None] * len(c)
        m = self.receptacle_margin_m
        dx, dy = c[:, 0:1] - a[None, :, 0], c[:, 1:2] - a[None, :, 1]  # boxes x receptacles
        co, si = np.cos(a[:, 2]), np.sin(a[:, 2])
        lx, ly = co * dx + si * dy, -si * dx + co * dy
        inside = (np.abs(lx) <= a[:, 3] / 2 + m) & (np.abs(ly) <= a[:, 4] / 2 + m)
        dist = np.where(inside, np.hypot(dx, dy), np.inf)
        best = dist.argmin(axis=1)
        return [(recs[int(j)].id, recs[int(j)].room) if inside[k, j] else None for k, j in enumerate(best)]
