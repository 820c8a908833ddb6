"""The learned segmenter: a small U-Net on RGB-D, trained from scratch, that labels every pixel
with a class of :mod:`.classes` (background, an object category, a receptacle category).

Fully convolutional: any frame whose sides are multiples of 16 (128 and 256 px cameras). Input
channels: RGB scaled to [0, 1] and depth in metres divided by 4 (0: no return), clipped at
``max_depth_m``. The shipped weights (``weights/segnet.pt``, package data) are what
``mopor perception train`` writes; :func:`load_segnet` reads them once per process. See
docs/design.md, "Learned perception".
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from .classes import CLASS_NAMES, FIRST_RECEPTACLE, N_CLASSES
from .frames import CameraFrame

__all__ = ["SHIPPED_WEIGHTS", "SegNet", "SegNetError", "Segmentation", "frame_input", "kind_class_labels",
           "kind_class_labels_of_logits", "load_segnet", "read_segnet", "segment"]

SHIPPED_WEIGHTS = Path(__file__).parent / "weights" / "segnet.pt"
MAX_DEPTH_M = 8.0
DEPTH_SCALE_M = 4.0


class SegNetError(ValueError):
    """Missing or mismatched segmenter weights, or a frame the network cannot take."""


def _conv(cin: int, cout: int) -> list[nn.Module]:
    return [nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True)]


def _block(cin: int, cout: int, convs: int = 2) -> nn.Sequential:
    return nn.Sequential(*_conv(cin, cout), *[m for _ in range(convs - 1) for m in _conv(cout, cout)])


class SegNet(nn.Module):
    """A four-level U-Net: ``width``, 2x, 4x, 8x, 8x channels down (two 3x3 convolutions per
    level), one 3x3 convolution per level up over the upsampled features and the skip, a 1x1
    head with one logit per class."""

    def __init__(self, width: int = 12, n_classes: int = N_CLASSES, in_channels: int = 4):
        super().__init__()
        self.width, self.n_classes = int(width), int(n_classes)
        w = self.width
        chans = [w, 2 * w, 4 * w, 8 * w, 8 * w]
        self.down = nn.ModuleList([_block(in_channels, chans[0])] +
                                  [_block(chans[i], chans[i + 1]) for i in range(4)])
        self.up = nn.ModuleList([_block(chans[i + 1] + chans[i], chans[i], 1) for i in reversed(range(4))])
        self.head = nn.Conv2d(chans[0], n_classes, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(x))

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """The last decoder level's features (what the 1x1 head turns into logits)."""
        skips = []
        for i, block in enumerate(self.down):
            x = block(x if i == 0 else F.max_pool2d(x, 2))
            skips.append(x)
        x = skips.pop()
        for block in self.up:
            s = skips.pop()
            x = block(torch.cat([F.interpolate(x, size=s.shape[-2:], mode="bilinear", align_corners=False), s], 1))
        return x


def frame_input(rgb: np.ndarray, depth_m: np.ndarray) -> torch.Tensor:
    """The (1, 4, H, W) float input of one frame (``rgb`` H x W x 3 uint8, depth in metres)."""
    rgb_t = torch.as_tensor(np.asarray(rgb), dtype=torch.float32).permute(2, 0, 1) / 255.0
    d = torch.as_tensor(np.asarray(depth_m, dtype=np.float32)).clamp(0.0, MAX_DEPTH_M) / DEPTH_SCALE_M
    return torch.cat([rgb_t, d[None]], 0)[None]


@dataclass(frozen=True, eq=False)
class Segmentation:
    """The network's reading of one frame.

    - ``classes`` (H x W int64): the most probable class of each pixel, ``confidence`` its
      softmax probability;
    - ``kinds`` (H x W int64): the most probable kind (0 background, 1 object, 2 receptacle: the
      summed probability of its classes), ``kind_confidence`` that sum;
    - ``logits`` ((H * W) x classes float32, row-major pixels): the head's output, from which the
      most probable class of a kind is read.
    """

    classes: np.ndarray
    confidence: np.ndarray
    kinds: np.ndarray
    kind_confidence: np.ndarray
    logits: np.ndarray


def _pixel_logits(net: SegNet, frame: CameraFrame) -> torch.Tensor:
    """The head's logits of every pixel, (H * W) x classes, row-major pixels. The head runs as one
    product over pixel rows, so every per-pixel reduction over the classes reads contiguous
    memory (a softmax over the channel axis of the logits image took a third of a frame's time)."""
    if frame.rgb is None:
        raise SegNetError("the learned segmenter needs the frame's RGB (obs_mode rgb+depth+segmentation)")
    h, w = frame.shape
    if h % 16 or w % 16:
        raise SegNetError(f"frame sides must be multiples of 16, got {h} x {w}")
    with torch.inference_mode():
        f = net.features(frame_input(frame.rgb, frame.depth_m).contiguous(memory_format=torch.channels_last))[0]
        return F.linear(f.permute(1, 2, 0).reshape(h * w, f.shape[0]),
                        net.head.weight.reshape(net.head.weight.shape[0], -1), net.head.bias)


def _kinds(logits: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """(top class, its probability, most probable kind, that kind's probability) per row of
    ``logits``. The softmax is never normalised class by class: the kinds need only its sums."""
    with torch.inference_mode():
        top, cls = logits.max(1, keepdim=True)
        e = (logits - top).exp_()  # in place: out of place, a fresh 7 MB buffer a frame took 4x as long
        per_kind = torch.stack([e[:, 0], e[:, 1:FIRST_RECEPTACLE].sum(1), e[:, FIRST_RECEPTACLE:].sum(1)], 1)
        total = per_kind.sum(1)
        kconf, kind = (per_kind / total[:, None]).max(1)
        return cls[:, 0], 1.0 / total, kind, kconf  # the top class's exp is 1


def segment(net: SegNet, frame: CameraFrame) -> Segmentation:
    """Classes of every pixel of ``frame`` (needs its RGB); sides must be multiples of 16."""
    logits = _pixel_logits(net, frame)
    cls, conf, kind, kconf = _kinds(logits)
    shape = frame.shape
    return Segmentation(cls.numpy().astype(np.int64).reshape(shape), conf.numpy().reshape(shape),
                        kind.numpy().astype(np.int64).reshape(shape), kconf.numpy().reshape(shape), logits.numpy())


_KIND_SIZES = np.array([1.0, FIRST_RECEPTACLE - 1.0, N_CLASSES - FIRST_RECEPTACLE])
"""Classes per kind (background, object, receptacle)."""
_BOUND_MARGIN = 1e-5
"""How far a bound must clear a threshold to decide a pixel without the softmax (float32's
rounding of the exact figure is ~1e-7)."""


def kind_class_labels(net: SegNet, frame: CameraFrame, min_confidence: float) -> np.ndarray:
    """``detect.kind_classes(seg.kinds, seg.logits, seg.kind_confidence, min_confidence)`` of
    ``seg = segment(net, frame)``: the same labels, at a fraction of the head's cost. What ``ours``
    labels a frame with.

    A kind's probability lies between its best class's and ``n`` times that (``n`` its classes),
    so the best logit of each kind bounds every kind's probability: a pixel whose leading kind has
    at least ``max(min_confidence, 0.5)`` by the lower bound is that kind and confident, one whose
    kinds all fall below ``min_confidence`` by the upper bound is unlabelled, and only the rest
    (~2% of the pixels of an exploration's frames) have their softmax summed per kind, as
    :func:`segment` does."""
    return kind_class_labels_of_logits(_pixel_logits(net, frame), min_confidence).reshape(frame.shape)


def kind_class_labels_of_logits(logits: torch.Tensor, min_confidence: float) -> np.ndarray:
    """:func:`kind_class_labels` of pixel logits ((H * W) x classes): one label per row."""
    lg = logits.numpy()
    rows = np.arange(len(lg))
    best_obj = lg[:, 1:FIRST_RECEPTACLE].argmax(1)
    best_rec = lg[:, FIRST_RECEPTACLE:].argmax(1)
    lead = (lg[:, 0], lg[rows, 1 + best_obj], lg[rows, FIRST_RECEPTACLE + best_rec])  # best logit per kind
    top = np.maximum(np.maximum(lead[0], lead[1]), lead[2])
    e = [np.exp(v - top) for v in lead]  # the leading kind's is 1
    ne = [n * v for n, v in zip(_KIND_SIZES, e)]
    sum_e, sum_ne = e[0] + e[1] + e[2], ne[0] + ne[1] + ne[2]
    # the leading kind; at a near-tie it may be either, and then no bound decides the pixel
    kind = np.where(e[1] == 1.0, 1, np.where(e[2] == 1.0, 2, 0))
    # the leading kind's probability is at least 1 / (1 + the others' n * e), each kind's at most
    # its n * e / (its n * e + the others' e)
    ok = sum_ne - _KIND_SIZES[kind] + 1.0 <= 1.0 / (max(min_confidence, 0.5) + _BOUND_MARGIN)
    floor = min_confidence - _BOUND_MARGIN
    maybe = (ne[0] >= floor * (ne[0] + sum_e - e[0])) | (ne[1] >= floor * (ne[1] + sum_e - e[1])) | \
        (ne[2] >= floor * (ne[2] + sum_e - e[2]))
    unclear = np.flatnonzero(maybe & ~ok)
    if len(unclear):
        _, _, k, kconf = _kinds(logits[torch.from_numpy(unclear)])
        kind[unclear] = k.numpy()
        ok[unclear] = kconf.numpy() >= min_confidence
    out = np.zeros(len(lg), dtype=np.int64)
    obj, rec = np.flatnonzero(ok & (kind == 1)), np.flatnonzero(ok & (kind == 2))
    out[obj] = 1 + best_obj[obj]
    out[rec] = FIRST_RECEPTACLE + best_rec[rec]
    return out


_LOADED: dict[str, SegNet] = {}


def load_segnet(path: str | Path | None = None) -> SegNet:
    """The segmenter with the weights at ``path`` (default: the shipped ones), in eval mode and
    channels-last memory, loaded once per process."""
    p = Path(path) if path is not None else SHIPPED_WEIGHTS
    key = str(p.resolve())
    if key in _LOADED:
        return _LOADED[key]
    net = read_segnet(p)
    net.eval()
    net = net.to(memory_format=torch.channels_last)  # a third faster on one CPU thread
    _LOADED[key] = net
    return net


def read_segnet(path: str | Path) -> SegNet:
    """A new segmenter with the weights at ``path`` (float32; not cached, in train mode: what
    a warm-started training takes); refuses weights whose class list is not ``CLASS_NAMES``."""
    p = Path(path)
    if not p.is_file():
        raise SegNetError(f"no segmenter weights at {p} (train them: mopor perception train)")
    ckpt = torch.load(p, map_location="cpu", weights_only=True)
    if tuple(ckpt.get("classes", ())) != CLASS_NAMES:
        raise SegNetError(f"{p}: its classes differ from perception.classes.CLASS_NAMES (retrain)")
    net = SegNet(int(ckpt["width"]), len(CLASS_NAMES))
    net.load_state_dict({k: v.float() for k, v in ckpt["state_dict"].items()})
    return net
