"""How far rgbd perception is from ground truth: centroid error, box IoU, missed instances."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mopor_maniskill.core.boxes import Box3D, BoxArray
from mopor_maniskill.core.world_model import ObjectEntry

__all__ = ["PerceptionErrors", "aabb_iou", "compare_entries"]


def aabb_iou(a: Box3D, b: Box3D) -> float:
    """3D IoU of the axis-aligned boxes enclosing ``a`` and ``b``."""
    arr = BoxArray.from_boxes([a, b]).aabb()
    lo, hi = arr.center - arr.half, arr.center + arr.half
    inter = np.clip(np.minimum(hi[0], hi[1]) - np.maximum(lo[0], lo[1]), 0, None).prod()
    vol = (2 * arr.half).prod(axis=1)
    union = vol.sum() - inter
    return float(inter / union) if union > 0 else 0.0


@dataclass(frozen=True)
class PerceptionErrors:
    """Estimated entries compared with reference entries of the same ids."""

    n_reference: int
    n_found: int
    missed: tuple[str, ...]
    mean_centroid_error_m: float
    max_centroid_error_m: float
    mean_box_iou: float
    wrong_labels: tuple[str, ...]

    @property
    def recall(self) -> float:
        return self.n_found / self.n_reference if self.n_reference else 1.0

    def summary(self) -> str:
        return (f"found {self.n_found}/{self.n_reference} (recall {self.recall:.3f}), "
                f"mean centroid error {self.mean_centroid_error_m * 100:.1f} cm "
                f"(max {self.max_centroid_error_m * 100:.1f} cm), mean box IoU {self.mean_box_iou:.3f}, "
                f"missed {list(self.missed)}, wrong labels {list(self.wrong_labels)}")


def compare_entries(estimate: Sequence[ObjectEntry], reference: Sequence[ObjectEntry]) -> PerceptionErrors:
    """Match by object id; missed = reference ids absent from ``estimate``."""
    est = {e.object_id: e for e in estimate}
    errs, ious, missed, wrong = [], [], [], []
    for r in reference:
        e = est.get(r.object_id)
        if e is None:
            missed.append(r.object_id)
            continue
        errs.append(float(np.linalg.norm(np.subtract(e.centroid, r.centroid))))
        ious.append(aabb_iou(e.box, r.box))
        if e.label != r.label:
            wrong.append(r.object_id)
    return PerceptionErrors(len(reference), len(errs), tuple(missed),
                            float(np.mean(errs)) if errs else float("nan"),
                            float(np.max(errs)) if errs else float("nan"),
                            float(np.mean(ious)) if ious else float("nan"), tuple(wrong))
