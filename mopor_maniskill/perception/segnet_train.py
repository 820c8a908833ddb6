"""Training the segmenter (:class:`~.segnet.SegNet`) on labelled frames, from scratch or warm.

Frames come from ``mopor perception data`` (one ``.npz`` per episode: rgb, depth, label). Each
batch holds ``crop`` x ``crop`` crops, most of them centred near an object pixel (objects
cover a fraction of a percent of the pixels; a marker 4-20 px; the category of the centre is
drawn uniformly among the frame's object categories), the rest anywhere; crops are
flipped left-right at random and their brightness jittered. The loss is cross-entropy with
class weights ``freq ** -0.5`` (normalised to a pixel mean of 1, capped at ``max_weight``), so
small classes count without drowning the background; with ``kind_loss`` > 0 a second
cross-entropy over the three kinds (background / object / receptacle: the softmax summed over
each kind's classes, the probability the learned mode forms instances from) is added with that
weight, its kinds weighted ``freq ** -0.5`` alike. The class term alone lets an object read as
the receptacle it stands on cost little more than one read as another object; the kind term
prices that mistake on its own. The learning rate follows a cosine over
the time budget; the weights are written every few minutes and at the end (float16 tensors). With
``balance='dataset'`` an object crop's category is drawn over the whole data, not per frame; with
``balance='support'`` half the object crops are drawn so, the other half by the receptacle the
object stands on (the receptacle class bordering it most: a support class uniformly, then one of
its objects), so objects on furniture that few frames show them on (a sofa's seat) are centres as
often as those on counters. Several data
folders (e.g. one per asset tier) are pooled; ``init`` warm-starts from earlier weights.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from torch.nn import functional as F

from .classes import CLASS_NAMES, FIRST_RECEPTACLE, N_CLASSES, class_kind
from .segnet import DEPTH_SCALE_M, MAX_DEPTH_M, SegNet, read_segnet

__all__ = ["Frames", "TrainConfig", "class_weights", "kind_weights", "load_frames", "objects_by_support", "save_weights",
           "segmentation_loss", "train"]

_IS_OBJECT = np.array([class_kind(k) == "object" for k in range(N_CLASSES)])


@dataclass(frozen=True)
class TrainConfig:
    """Training settings (see :mod:`.segnet_train`)."""

    minutes: float = 40.0
    """Wall-clock budget."""
    batch: int = 12
    """Crops per batch, in units of full 128 px frames (``batch * (128 / crop) ** 2`` crops)."""
    crop: int = 64
    """Crop side (pixels)."""
    object_crops: float = 0.7
    """Share of the crops centred near an object pixel (of an object category of the frame
    drawn uniformly, so a small object is as likely a centre as a large one)."""
    balance: Literal["frame", "dataset", "support"] = "frame"
    """How an object crop's category is drawn: 'frame' (a frame with objects, then one of its
    categories), 'dataset' (a category of the whole data, then a frame that shows it: every
    category is a centre equally often, however few frames show it) or 'support' (half as
    'dataset', half a supporting receptacle class of the whole data, then an object seen on it:
    every support is a centre equally often)."""
    lr: float = 3e-3
    """Peak AdamW learning rate."""
    weight_decay: float = 1e-4
    """AdamW weight decay."""
    max_weight: float = 30.0
    """Cap on a class's loss weight (relative to a pixel mean of 1)."""
    width: int = 12
    """U-Net width."""
    seed: int = 0
    """Seed of initialisation and sampling."""
    threads: int = 1
    """Torch threads."""
    save_every_s: float = 300.0
    """Write the weights this often while training."""
    init: str = ""
    """Weights file to start from (warm start; its width is used); '' trains from scratch."""
    kind_loss: float = 0.0
    """Weight of the kind cross-entropy term (0: the class term alone)."""

    def __post_init__(self):
        if self.balance not in ("frame", "dataset", "support"):  # before the frames are loaded
            raise ValueError(f"TrainConfig.balance must be 'frame', 'dataset' or 'support', got {self.balance!r}")
        if not self.kind_loss >= 0.0:
            raise ValueError(f"TrainConfig.kind_loss must be >= 0, got {self.kind_loss!r}")


@dataclass(frozen=True, eq=False)
class Frames:
    """Stacked frames: ``rgb`` (N, H, W, 3) uint8, ``depth`` (N, H, W) float16, ``label`` (N, H, W) uint8."""

    rgb: np.ndarray
    depth: np.ndarray
    label: np.ndarray

    def __len__(self) -> int:
        return len(self.label)


def load_frames(folders: Path | Sequence[Path], limit: int = 0) -> Frames:
    """Every frame of the ``.npz`` files in ``folders`` (one folder or several, e.g. one per
    asset tier; at most ``limit`` frames in all when > 0)."""
    folders = [Path(folders)] if isinstance(folders, (str, Path)) else [Path(f) for f in folders]
    rgb, depth, label = [], [], []
    n = 0
    for folder in folders:
        files = sorted(p for p in folder.glob("*.npz") if not p.name.endswith(".tmp.npz"))
        if not files:
            raise FileNotFoundError(f"no .npz frames in {folder} (render them: mopor perception data)")
        for f in files:
            with np.load(f) as d:
                rgb.append(d["rgb"])
                depth.append(d["depth"])
                label.append(d["label"])
            n += len(label[-1])
            if limit and n >= limit:
                break
        if limit and n >= limit:
            break
    out = Frames(np.concatenate(rgb), np.concatenate(depth), np.concatenate(label))
    return Frames(out.rgb[:limit], out.depth[:limit], out.label[:limit]) if limit else out


def class_weights(label: np.ndarray, max_weight: float) -> np.ndarray:
    """Per-class loss weights ``freq ** -0.5``, pixel mean 1, at most ``max_weight`` (absent
    classes get the cap)."""
    counts = np.bincount(label.reshape(-1), minlength=N_CLASSES).astype(np.float64)
    freq = counts / counts.sum()
    w = np.where(freq > 0, 1.0 / np.sqrt(np.maximum(freq, 1e-12)), 0.0)
    w /= (w * freq).sum()
    return np.where(freq > 0, np.minimum(w, max_weight), max_weight)


def kind_weights(label: np.ndarray) -> np.ndarray:
    """Per kind (background, object, receptacle) loss weights ``freq ** -0.5``, pixel mean 1
    (an absent kind gets the largest weight of the present ones)."""
    lab = label.reshape(-1)
    counts = np.bincount((lab >= 1).astype(np.int64) + (lab >= FIRST_RECEPTACLE), minlength=3).astype(np.float64)
    freq = counts / counts.sum()
    w = np.where(freq > 0, 1.0 / np.sqrt(np.maximum(freq, 1e-12)), 0.0)
    w /= (w * freq).sum()
    return np.where(freq > 0, w, w.max())


def segmentation_loss(logits: torch.Tensor, y: torch.Tensor, class_w: torch.Tensor, kind_w: torch.Tensor | None = None,
                      kind_loss: float = 0.0) -> torch.Tensor:
    """The training loss of one batch (see :mod:`.segnet_train`): the weighted class
    cross-entropy, plus ``kind_loss`` times the weighted cross-entropy of the per-kind summed
    softmax against the pixels' kinds."""
    if kind_loss <= 0.0:
        return F.cross_entropy(logits, y, weight=class_w)
    logp = F.log_softmax(logits, 1)
    loss = F.nll_loss(logp, y, weight=class_w)
    # the classes are background, then the objects, then the receptacles (perception.classes)
    kind_logp = torch.stack([logp[:, 0], torch.logsumexp(logp[:, 1:FIRST_RECEPTACLE], 1),
                             torch.logsumexp(logp[:, FIRST_RECEPTACLE:], 1)], 1)
    kinds = (y >= 1).long() + (y >= FIRST_RECEPTACLE).long()
    return loss + kind_loss * F.nll_loss(kind_logp, kinds, weight=kind_w)


def frames_by_category(frames: Frames) -> dict[int, np.ndarray]:
    """Per object class present in ``frames``: the indices of the frames that show it."""
    out: dict[int, list[int]] = {}
    for i, lab in enumerate(frames.label):
        for k in np.flatnonzero(np.bincount(lab.reshape(-1), minlength=N_CLASSES) * _IS_OBJECT):
            out.setdefault(int(k), []).append(i)
    return {k: np.array(v) for k, v in sorted(out.items())}


_RING_PX = 3


def objects_by_support(frames: Frames) -> dict[int, np.ndarray]:
    """Per receptacle class: the objects it supports, as rows (frame, object class, row, column
    of one of the object's pixels). An object is a connected region of one object class; its
    support is the receptacle class most common in a ring of ``_RING_PX`` pixels round it
    (objects bordered by no receptacle pixel are left out)."""
    from scipy import ndimage

    out: dict[int, list[tuple[int, int, int, int]]] = {}
    H, W = frames.label.shape[1:]
    for i, lab in enumerate(frames.label):
        for k in np.flatnonzero(np.bincount(lab.reshape(-1), minlength=N_CLASSES) * _IS_OBJECT):
            regions, _ = ndimage.label(lab == k)
            for j, (rs, cs) in enumerate(ndimage.find_objects(regions), start=1):
                r0, r1 = max(0, rs.start - _RING_PX), min(H, rs.stop + _RING_PX)
                c0, c1 = max(0, cs.start - _RING_PX), min(W, cs.stop + _RING_PX)
                mask = regions[r0:r1, c0:c1] == j
                ring = ndimage.binary_dilation(mask, iterations=_RING_PX) & ~mask
                around = lab[r0:r1, c0:c1][ring]
                around = around[around >= FIRST_RECEPTACLE]
                if len(around):
                    rr, cc = np.nonzero(mask)
                    out.setdefault(int(np.bincount(around).argmax()), []).append(
                        (i, int(k), r0 + int(rr[len(rr) // 2]), c0 + int(cc[len(cc) // 2])))
    return {r: np.array(v, dtype=np.int64) for r, v in sorted(out.items())}


def _batch(frames: Frames, rng: np.random.Generator, n: int, crop: int, object_share: float,
           with_objects: np.ndarray, by_category: dict[int, np.ndarray] | None = None,
           by_support: dict[int, np.ndarray] | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    H, W = frames.label.shape[1:]
    xs = np.empty((n, 4, crop, crop), dtype=np.float32)
    ys = np.empty((n, crop, crop), dtype=np.int64)
    cats = list(by_category) if by_category else []
    supports = list(by_support) if by_support else []
    for k in range(n):
        if len(with_objects) and rng.random() < object_share:
            if supports and rng.random() < 0.5:
                rows = by_support[supports[int(rng.integers(len(supports)))]]
                i, _cat, r, c = (int(v) for v in rows[rng.integers(len(rows))])
            else:
                if cats:
                    cat = cats[int(rng.integers(len(cats)))]
                    i = int(by_category[cat][rng.integers(len(by_category[cat]))])
                    lab = frames.label[i]
                else:
                    i = int(with_objects[rng.integers(len(with_objects))])
                    lab = frames.label[i]
                    present = np.unique(lab[_IS_OBJECT[lab]])
                    cat = present[rng.integers(len(present))]  # each object category of the frame alike: small ones too
                rr, cc = np.nonzero(lab == cat)
                j = int(rng.integers(len(rr)))
                r, c = int(rr[j]), int(cc[j])
            r0 = int(np.clip(r - crop // 2 + rng.integers(-crop // 3, crop // 3 + 1), 0, H - crop))
            c0 = int(np.clip(c - crop // 2 + rng.integers(-crop // 3, crop // 3 + 1), 0, W - crop))
        else:
            i = int(rng.integers(len(frames)))
            r0, c0 = int(rng.integers(H - crop + 1)), int(rng.integers(W - crop + 1))
        sl = (i, slice(r0, r0 + crop), slice(c0, c0 + crop))
        rgb = frames.rgb[sl].astype(np.float32) / 255.0 * rng.uniform(0.85, 1.15)
        d = np.clip(frames.depth[sl].astype(np.float32), 0.0, MAX_DEPTH_M) / DEPTH_SCALE_M
        y = frames.label[sl]
        if rng.random() < 0.5:
            rgb, d, y = rgb[:, ::-1], d[:, ::-1], y[:, ::-1]
        xs[k, :3] = np.clip(rgb, 0.0, 1.0).transpose(2, 0, 1)
        xs[k, 3] = d
        ys[k] = y
    return torch.from_numpy(xs), torch.from_numpy(ys)


def save_weights(net: SegNet, path: Path, meta: dict) -> None:
    """Write the weights (float16 tensors) with the class list and ``meta``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: (v.half() if v.is_floating_point() else v).contiguous() for k, v in net.state_dict().items()}
    tmp = path.with_suffix(".tmp")
    torch.save({"width": net.width, "classes": list(CLASS_NAMES), "state_dict": state, "meta": meta}, tmp)
    tmp.replace(path)


def train(data: Path | Sequence[Path], out: Path, config: TrainConfig = TrainConfig(), log=print) -> SegNet:
    """Train on the frames in ``data`` (one folder or several: e.g. one per asset tier) for
    ``config.minutes``, from scratch or from ``config.init``; write ``out``."""
    torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    folders = [Path(data)] if isinstance(data, (str, Path)) else [Path(f) for f in data]
    frames = load_frames(folders)
    with_objects = np.flatnonzero([_IS_OBJECT[lab].any() for lab in frames.label])  # frame by frame: no N x H x W copy
    weights = torch.tensor(class_weights(frames.label, config.max_weight), dtype=torch.float32)
    kind_w = torch.tensor(kind_weights(frames.label), dtype=torch.float32)
    by_category = frames_by_category(frames) if config.balance in ("dataset", "support") else None
    by_support = objects_by_support(frames) if config.balance == "support" else None
    log(f"{len(frames)} frames ({len(with_objects)} with objects) from {', '.join(map(str, folders))}")
    if by_support:
        log("objects per support: " + ", ".join(f"{CLASS_NAMES[r]} {len(v)}" for r, v in by_support.items()))
    net = read_segnet(config.init) if config.init else SegNet(config.width)
    if config.init:
        log(f"warm start from {config.init} (width {net.width})")
    opt = torch.optim.AdamW(net.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    n_crops = max(1, round(config.batch * (128 / config.crop) ** 2))
    budget_s = config.minutes * 60.0
    t0 = last_save = time.perf_counter()
    it, run_loss = 0, 0.0
    meta = {"config": asdict(config), "data": [str(f) for f in folders], "frames": len(frames)}
    net = net.to(memory_format=torch.channels_last)  # about a fifth faster on one CPU thread
    net.train()
    while True:
        el = time.perf_counter() - t0
        if el >= budget_s:
            break
        for g in opt.param_groups:
            g["lr"] = config.lr * (0.02 + 0.98 * 0.5 * (1 + math.cos(math.pi * el / budget_s)))
        x, y = _batch(frames, rng, n_crops, config.crop, config.object_crops, with_objects, by_category, by_support)
        loss = segmentation_loss(net(x.contiguous(memory_format=torch.channels_last)), y, weights, kind_w,
                                 config.kind_loss)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        it += 1
        run_loss = 0.95 * run_loss + 0.05 * loss.item() if it > 1 else loss.item()
        if it % 50 == 0:
            log(f"iter {it}  loss {run_loss:.3f}  {el / 60:.1f} min")
        if time.perf_counter() - last_save > config.save_every_s:
            save_weights(net, out, meta | {"iterations": it, "minutes": el / 60})
            last_save = time.perf_counter()
    net.eval()
    save_weights(net, out, meta | {"iterations": it, "minutes": (time.perf_counter() - t0) / 60})
    log(f"wrote {out} after {it} iterations")
    return net
