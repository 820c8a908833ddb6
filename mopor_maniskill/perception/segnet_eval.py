"""How well the segmenter labels held-out frames: per-category instance precision / recall,
per-class IoU and the frame time on one core.

- **recall** of a category: among its instances visible in a frame with at least
  ``min_pixels`` pixels, the share whose pixels the network labels with their class for at
  least ``cover`` of them;
- **precision** of a category: among the connected regions the network labels with that class
  (at least ``min_pixels`` pixels), the share whose pixels mostly (more than half) are that
  class in truth;
- **IoU** of a class: intersection over union of its pixels over all frames (mean IoU: over the
  classes present in the truth, separately for objects and receptacles).
"""

from __future__ import annotations

import csv
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from scipy import ndimage

from .classes import CLASS_NAMES, N_CLASSES, class_kind
from .segnet import SegNet, frame_input, load_segnet

__all__ = ["CategoryScore", "SegScores", "evaluate_folders", "score_frames"]


@dataclass
class CategoryScore:
    """Counts of one class."""

    n_instances: int = 0
    n_found: int = 0
    n_predicted: int = 0
    n_correct: int = 0

    @property
    def recall(self) -> float:
        return self.n_found / self.n_instances if self.n_instances else float("nan")

    @property
    def precision(self) -> float:
        return self.n_correct / self.n_predicted if self.n_predicted else float("nan")


@dataclass
class SegScores:
    """Scores of one set of frames at one ``min_pixels``."""

    min_pixels: int
    categories: list[CategoryScore] = field(default_factory=lambda: [CategoryScore() for _ in range(N_CLASSES)])
    confusion: np.ndarray = field(default_factory=lambda: np.zeros((N_CLASSES, N_CLASSES), dtype=np.int64))
    n_frames: int = 0

    def iou(self) -> np.ndarray:
        tp = np.diag(self.confusion).astype(float)
        union = self.confusion.sum(0) + self.confusion.sum(1) - tp
        return np.where(union > 0, tp / np.maximum(union, 1), np.nan)

    def mean_iou(self, kind: str) -> float:
        iou = self.iou()
        present = self.confusion.sum(1) > 0
        ks = [k for k in range(N_CLASSES) if present[k] and class_kind(k) == kind]
        return float(np.nanmean(iou[ks])) if ks else float("nan")

    def pooled(self, kind: str) -> CategoryScore:
        out = CategoryScore()
        for k, c in enumerate(self.categories):
            if class_kind(k) == kind:
                out.n_instances += c.n_instances
                out.n_found += c.n_found
                out.n_predicted += c.n_predicted
                out.n_correct += c.n_correct
        return out


def _predict(net: SegNet, rgb: np.ndarray, depth: np.ndarray, min_confidence: float = 0.0) -> np.ndarray:
    return _predict_all(net, rgb, depth, (min_confidence,))[0]


def _predict_all(net: SegNet, rgb: np.ndarray, depth: np.ndarray, min_confidence: Sequence[float]) -> list[np.ndarray]:
    """The classes of a frame at each confidence threshold (one forward pass)."""
    with torch.inference_mode():
        conf, cls = torch.softmax(net(frame_input(rgb, depth.astype(np.float32))), 1)[0].max(0)
    return [torch.where(conf >= c, cls, 0).numpy() for c in min_confidence]


def score_frames(pred: np.ndarray, label: np.ndarray, instance: np.ndarray, scores: SegScores,
                 cover: float) -> None:
    """Add one frame (predicted classes, true classes, true instance codes) to ``scores``."""
    scores.n_frames += 1
    scores.confusion += np.bincount(label.reshape(-1).astype(np.int64) * N_CLASSES + pred.reshape(-1),
                                    minlength=N_CLASSES * N_CLASSES).reshape(N_CLASSES, N_CLASSES)
    codes, counts = np.unique(instance, return_counts=True)
    for code, n in zip(codes.tolist(), counts.tolist()):
        if code == 0 or n < scores.min_pixels:
            continue
        m = instance == code
        k = int(np.bincount(label[m]).argmax())
        if k == 0:
            continue
        c = scores.categories[k]
        c.n_instances += 1
        c.n_found += int(np.mean(pred[m] == k) >= cover)
    for k in np.unique(pred).tolist():
        if k == 0:
            continue
        regions, n = ndimage.label(pred == k)
        if n == 0:
            continue
        sizes = np.bincount(regions.reshape(-1), minlength=n + 1)
        right = np.bincount(regions.reshape(-1), weights=(label == k).reshape(-1), minlength=n + 1)
        big = sizes[1:] >= scores.min_pixels
        c = scores.categories[k]
        c.n_predicted += int(big.sum())
        c.n_correct += int((big & (right[1:] > 0.5 * sizes[1:])).sum())


def _frame_time_s(net: SegNet, rgb: np.ndarray, depth: np.ndarray, repeats: int = 10) -> float:
    _predict(net, rgb, depth)
    t = time.perf_counter()
    for _ in range(repeats):
        _predict(net, rgb, depth)
    return (time.perf_counter() - t) / repeats


def evaluate_folders(folders: Sequence[Path], weights: Path | None, out: Path, min_pixels: Sequence[int],
                     cover: float, max_frames: int = 0, min_confidence: float | Sequence[float] = 0.0,
                     log=print) -> list[dict]:
    """Score every folder of held-out frames; print a table, write the per-category CSV.
    Pixels whose class has a softmax probability below ``min_confidence`` count as background
    (as in learned perception); several thresholds: one block of rows each (one forward pass)."""
    confs = (float(min_confidence),) if isinstance(min_confidence, (int, float)) else tuple(map(float, min_confidence))
    torch.set_num_threads(1)
    net = load_segnet(weights)
    rows: list[dict] = []
    for folder in folders:
        files = sorted(p for p in Path(folder).glob("*.npz") if not p.name.endswith(".tmp.npz"))
        if not files:
            raise FileNotFoundError(f"no .npz frames in {folder} (render them: mopor perception data)")
        sets = {(c, int(m)): SegScores(int(m)) for c in confs for m in min_pixels}
        n, side, sample, t_pred = 0, 0, None, 0.0
        for f in files:
            with np.load(f) as d:
                rgb, depth, label, inst = d["rgb"], d["depth"], d["label"], d["instance"]
            for i in range(len(label)):
                if max_frames and n >= max_frames:
                    break
                t = time.perf_counter()
                preds = dict(zip(confs, _predict_all(net, rgb[i], depth[i], confs)))
                t_pred += time.perf_counter() - t
                for (c, _m), s in sets.items():
                    score_frames(preds[c], label[i], inst[i], s, cover)
                n += 1
                side, sample = label.shape[1], (rgb[i], depth[i])
        frame_s = _frame_time_s(net, *sample) if sample is not None else float("nan")
        log(f"\n{folder}: {n} frames at {side} px; frame time on one core {frame_s * 1000:.0f} ms "
            f"(mean over the run {t_pred / max(n, 1) * 1000:.0f} ms)")
        for (conf, _m), s in sets.items():
            log(f"  min_confidence {conf:g}, min_pixels {s.min_pixels}: objects recall {s.pooled('object').recall:.3f} precision "
                f"{s.pooled('object').precision:.3f} mIoU {s.mean_iou('object'):.3f} | receptacles recall "
                f"{s.pooled('receptacle').recall:.3f} precision {s.pooled('receptacle').precision:.3f} "
                f"mIoU {s.mean_iou('receptacle'):.3f}")
            iou = s.iou()
            base = {"data": str(folder), "px": side, "frames": n, "min_pixels": s.min_pixels, "cover": cover,
                    "min_confidence": conf,
                    "frame_ms": round(frame_s * 1000, 1)}
            for kind in ("object", "receptacle"):
                p = s.pooled(kind)
                rows.append(base | {"category": f"ALL {kind}s", "kind": kind, "instances": p.n_instances,
                                    "recall": p.recall, "predicted": p.n_predicted, "precision": p.precision,
                                    "iou": s.mean_iou(kind)})
            for k in range(1, N_CLASSES):
                c = s.categories[k]
                if c.n_instances == 0 and c.n_predicted == 0:
                    continue
                rows.append(base | {"category": CLASS_NAMES[k], "kind": class_kind(k), "instances": c.n_instances,
                                    "recall": c.recall, "predicted": c.n_predicted, "precision": c.precision,
                                    "iou": iou[k]})
        (c0, _m), s = next(iter(sets.items()))
        log(f"  per category (min_confidence {c0:g}, min_pixels {s.min_pixels}): category instances recall precision IoU")
        iou = s.iou()
        for k in range(1, N_CLASSES):
            c = s.categories[k]
            if c.n_instances:
                log(f"    {CLASS_NAMES[k]:<18} {c.n_instances:5d} {c.recall:6.3f} {c.precision:6.3f} {iou[k]:6.3f}")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.4f}" if isinstance(v, float) else v) for k, v in r.items()})
    log(f"\nwrote {out}")
    return rows
