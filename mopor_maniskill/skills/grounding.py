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

import math

import numpy as np

from mopor_maniskill.core.boxes import Box3D

from .scene import object_yaw

__all__ = ["PositionGrounder"]


class PositionGrounder:
    """Grounds perceived boxes to the simulator ids of ``env`` (positions read at each call)."""

    def __init__(self, env, object_gap_m: float = 0.05, receptacle_margin_m: float = 0.2):
        self.env = env
        self.object_gap_m = float(object_gap_m)
        self.receptacle_margin_m = float(receptacle_margin_m)

    def __call__(self, kind: str, box: Box3D) -> tuple[str, str] | None:
        spec = self.env.unwrapped.episode_spec
        c = np.asarray(box.center, dtype=float)
        half = np.asarray(box.size, dtype=float) / 2
        if kind == "object":
            best, best_d = None, math.inf
            for oid, p in self.env.unwrapped.object_positions().items():
                o = spec.object(oid)
                yaw = object_yaw(self.env, oid)
                cy, sy = abs(math.cos(yaw)), abs(math.sin(yaw))
                oh = np.array([cy * o.size[0] + sy * o.size[1], sy * o.size[0] + cy * o.size[1], o.size[2]]) / 2
                gap = np.maximum(0.0, np.abs(c - np.asarray(p, float)) - half - oh)
                if float(np.linalg.norm(gap)) <= self.object_gap_m:
                    d = float(np.linalg.norm(c - np.asarray(p, float)))
                    if d < best_d:
                        best, best_d = (oid, ""), d
            return best
        if kind == "receptacle":
            best, best_d = None, math.inf
            m = self.receptacle_margin_m
            for r in spec.receptacles:
                lx, ly = r.pose.inverse_transform(float(c[0]), float(c[1]))
                if abs(lx) <= r.size[0] / 2 + m and abs(ly) <= r.size[1] / 2 + m:
                    d = math.hypot(c[0] - r.pose.x, c[1] - r.pose.y)
                    if d < best_d:
                        best, best_d = (r.id, r.room), d
            return best
        return None
