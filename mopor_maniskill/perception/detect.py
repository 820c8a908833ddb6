"""Per-frame detections in three modes, with optional detector noise.

- ``gt``: instance ids from the simulator segmentation and geometry from the simulator's poses
  (the boxes passed in ``gt_boxes``): an upper bound for perception.
- ``rgbd``: labels from the segmentation masks, geometry from the depth image only: the
  masked pixels are back-projected into world points; boxes are fitted after fusing views
  (:mod:`mopor_maniskill.perception.fusion`).
- ``learned``: labels from the learned segmenter (:mod:`.segnet`) on RGB-D, instances from its
  class masks split at depth edges (image neighbours of one class whose back-projected points
  lie close: :func:`split_instances`); the segment table is not read. Detections carry no instance id: the learned memory
  (:mod:`.tracks`) associates them across views.

Noise stands in for a learned detector: each instance in each frame is dropped with
``miss_rate`` and its label replaced by another known label with ``confusion_rate``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from mopor_maniskill.core.boxes import Box3D

from .frames import CameraFrame, backproject_pixels, pixel_rays

__all__ = ["MODES", "Detection", "PerceptionConfig", "PerceptionError", "SegmentLabel", "detect", "detect_learned",
           "detected_ids", "kind_classes", "split_instances"]

Mode = Literal["gt", "rgbd", "learned"]
MODES = ("gt", "rgbd", "learned")


class PerceptionError(ValueError):
    """Bad perception input or configuration; the message names the field."""


class SegmentLabel(Protocol):
    """What a segmentation id denotes (the env's ``SegmentInfo`` satisfies this)."""

    kind: str
    id: str
    category: str
    room: str


@dataclass(frozen=True)
class PerceptionConfig:
    """How frames become detections."""

    mode: Mode = "gt"
    """'gt' (simulator poses), 'rgbd' (geometry from depth back-projection) or 'learned'
    (labels and instances from the learned segmenter and depth, no simulator segmentation)."""
    min_pixels: int = 4
    """An instance needs at least this many pixels in a frame to be detected."""
    max_depth_m: float = 8.0
    """Depth returns farther than this are ignored in rgbd mode (noisy at 128 px)."""
    miss_rate: float = 0.0
    """Probability that an instance visible in a frame is not detected in it."""
    confusion_rate: float = 0.0
    """Probability that a detected object's label is replaced by another known label."""
    max_points_per_instance: int = 6000
    """Fused point clouds are randomly thinned to this many points per instance."""
    outlier_neighbours: int = 12
    """open3d statistical outlier removal: neighbours considered per point."""
    outlier_std_ratio: float = 2.0
    """open3d statistical outlier removal: points beyond this many std devs are dropped."""
    cluster_eps_m: float = 0.05
    """open3d DBSCAN radius; the largest cluster of an instance is kept."""
    seed: int = 0
    """Seed of the noise generator."""
    weights: str = ""
    """learned mode: the segmenter's weights file ('' = the shipped ones)."""
    min_confidence: float = 0.4
    """learned mode: pixels whose class has a lower softmax probability count as background."""
    instance_eps_m: float = 0.05
    """learned mode: image neighbours of one class whose points lie closer join one instance (or three pixel spacings)."""
    object_gap_m: float = 0.03
    """learned mode: a detection joins an object track of its label whose box is this close."""
    receptacle_gap_m: float = 0.15
    """learned mode: a detection joins a receptacle track of its label whose box is this close."""
    instance_by: Literal["kind-class", "class"] = "kind-class"
    """learned mode: which pixels form instances: those whose kind (object / receptacle: the
    summed probability of its classes) has ``min_confidence``, by the most probable class of
    that kind ('kind-class'), or those whose most probable class has it ('class')."""

    def __post_init__(self):
        if self.mode not in MODES:
            raise PerceptionError(f"PerceptionConfig.mode must be one of {MODES}, got {self.mode!r}")
        for name in ("miss_rate", "confusion_rate"):
            v = getattr(self, name)
            if not (0.0 <= v <= 1.0):
                raise PerceptionError(f"PerceptionConfig.{name} must be in [0, 1], got {v}")
        if self.instance_by not in ("kind-class", "class"):
            raise PerceptionError(f"PerceptionConfig.instance_by must be 'kind-class' or 'class', got {self.instance_by!r}")
        if self.min_pixels < 1:
            raise PerceptionError(f"PerceptionConfig.min_pixels must be >= 1, got {self.min_pixels}")


@dataclass(frozen=True, eq=False)
class Detection:
    """One instance seen in one frame.

    ``kind`` object / receptacle; ``instance_id`` the object or receptacle id; ``label`` the
    (possibly confused) category; ``points`` its world points (rgbd mode; None in gt mode);
    ``box`` its simulator box (gt mode; None in rgbd mode); ``viewpoint`` the camera's world
    position (rgbd mode), which says which sides of a partly seen instance were visible.
    """

    kind: str
    instance_id: str
    label: str
    room: str
    pixels: int
    points: np.ndarray | None = None
    box: Box3D | None = None
    viewpoint: tuple[float, float, float] | None = None


def detect(frame: CameraFrame, segment_table: Mapping[int, SegmentLabel], config: PerceptionConfig,
           gt_boxes: Mapping[str, Box3D] | None = None, labels: Sequence[str] = (),
           rng: np.random.Generator | None = None) -> list[Detection]:
    """Objects and receptacles in ``frame``.

    ``segment_table`` maps segmentation ids to what they denote (articulated receptacles have
    one id per link: they are merged per receptacle). ``gt_boxes`` (id -> box) is required in gt
    mode. ``labels`` are the object labels a confused detector may output instead. In learned
    mode ``segment_table``, ``gt_boxes`` and the noise are not used (see :func:`detect_learned`).
    """
    if config.mode == "learned":
        return detect_learned(frame, config)
    if config.mode == "gt" and gt_boxes is None:
        raise PerceptionError("gt mode needs gt_boxes (simulator boxes per object/receptacle id)")
    rng = rng if rng is not None else np.random.default_rng(config.seed)
    groups, info_of, pix = _segments(frame, segment_table)
    out: list[Detection] = []
    viewpoint = tuple(float(v) for v in frame.camera_position) if config.mode == "rgbd" else None
    for key in sorted(groups):
        kind, iid = key
        if pix[key] < config.min_pixels:
            continue
        if config.miss_rate > 0 and rng.random() < config.miss_rate:
            continue
        info = info_of[key]
        label = info.category
        if kind == "object" and config.confusion_rate > 0 and rng.random() < config.confusion_rate:
            others = [x for x in labels if x != label]
            if others:
                label = str(others[int(rng.integers(len(others)))])
        if config.mode == "gt":
            if iid not in gt_boxes:
                raise PerceptionError(f"gt_boxes has no box for {kind} {iid!r}")
            out.append(Detection(kind, iid, label, info.room, pix[key], box=gt_boxes[iid]))
            continue
        rows, cols = _instance_pixels(frame, segment_table, config.max_depth_m)[key]
        pts = backproject_pixels(frame, rows, cols)
        if len(pts) < config.min_pixels:
            continue
        out.append(Detection(kind, iid, label, info.room, pix[key], points=pts, viewpoint=viewpoint))
    return out


def detected_ids(frame: CameraFrame, segment_table: Mapping[int, SegmentLabel], min_pixels: int = 4) -> list[tuple[str, str]]:
    """``(kind, instance id)`` of what a noiseless gt-mode :func:`detect` reports in ``frame``
    (every object and receptacle with at least ``min_pixels`` pixels), sorted; without the boxes."""
    groups, _, pix = _segments(frame, segment_table)
    return [key for key in sorted(groups) if pix[key] >= min_pixels]


def _segments(frame: CameraFrame, segment_table: Mapping[int, SegmentLabel]):
    """Per ``(kind, instance id)`` in the frame: its segmentation ids, its label and its pixel
    count. Kept on the frame (per segment table): the pipelines of one view share it."""
    cache = frame.__dict__.get("_segments")
    if cache is not None and cache[0] is segment_table:
        return cache[1]
    ids, counts = np.unique(frame.segmentation, return_counts=True)
    groups: dict[tuple[str, str], list[int]] = {}
    info_of: dict[tuple[str, str], SegmentLabel] = {}
    pix: dict[tuple[str, str], int] = {}
    for sid, n in zip(ids.tolist(), counts.tolist()):
        info = segment_table.get(int(sid))
        if info is None or info.kind not in ("object", "receptacle"):
            continue
        key = (info.kind, info.id)
        groups.setdefault(key, []).append(int(sid))
        info_of[key] = info
        pix[key] = pix.get(key, 0) + int(n)
    out = (groups, info_of, pix)
    object.__setattr__(frame, "_segments", (segment_table, out))
    return out


def _instance_pixels(frame: CameraFrame, segment_table: Mapping[int, SegmentLabel], max_depth_m: float):
    """Per ``(kind, instance id)``: (rows, cols) of its pixels with a depth return no farther than
    ``max_depth_m``, in row-major order (what ``np.nonzero`` of the instance's mask gives), from
    one pass over the image. Kept on the frame (per segment table and depth limit)."""
    cache = frame.__dict__.get("_instance_pixels")
    if cache is not None and cache[0] is segment_table and cache[1] == max_depth_m:
        return cache[2]
    groups = _segments(frame, segment_table)[0]
    depth = frame.depth_m
    W = depth.shape[1]
    flat = np.flatnonzero((depth > 0) & (depth <= max_depth_m))  # ascending: row-major order
    sid = frame.segmentation.reshape(-1)[flat]
    keys = sorted(groups)
    all_ids = np.array([i for k in keys for i in groups[k]], dtype=np.int64)
    owner = np.array([n for n, k in enumerate(keys) for _ in groups[k]], dtype=np.int64)
    order = np.argsort(all_ids, kind="stable")
    all_ids, owner = all_ids[order], owner[order]
    pos = np.minimum(np.searchsorted(all_ids, sid), max(len(all_ids) - 1, 0))
    hit = all_ids[pos] == sid if len(all_ids) else np.zeros(len(sid), dtype=bool)
    inst = np.where(hit, owner[pos] if len(all_ids) else 0, -1)
    flat, inst = flat[hit], inst[hit]
    by = np.argsort(inst, kind="stable")  # stable: each instance's pixels stay ascending
    flat, inst = flat[by], inst[by]
    bounds = np.searchsorted(inst, np.arange(len(keys) + 1))
    out = {}
    for n, key in enumerate(keys):
        rows, cols = np.divmod(flat[bounds[n]:bounds[n + 1]], W)
        out[key] = (rows, cols)
    object.__setattr__(frame, "_instance_pixels", (segment_table, max_depth_m, out))
    return out


_NEIGHBOURS = tuple((dr, dc) for dr in range(3) for dc in range(-2, 3) if (dr, dc) > (0, 0))
"""Pixel offsets (half of a 5 x 5 window) whose pairs :func:`split_instances` may join: a gap of
one pixel (a low-confidence or thin occluding pixel) does not part an instance."""


def split_instances(frame: CameraFrame, classes: np.ndarray, config: PerceptionConfig,
                    confidence: np.ndarray | None = None) -> list[Detection]:
    """Detections from a per-pixel class map: the pixels of each class (with a depth return
    within ``max_depth_m`` and, given ``confidence``, at least ``min_confidence``) are joined to
    the pixels of the same class up to two rows or columns away whose back-projected points lie within
    ``instance_eps_m`` of theirs, or three pixel spacings at the nearer depth where that is more
    (a depth edge parts two objects of one class that touch in the image); every connected
    group of at least ``min_pixels`` pixels is one instance, its world points the detection's.
    ``instance_id`` and ``room`` stay empty. One graph per frame: no clustering per class."""
    from .classes import CLASS_NAMES, class_kind

    kinds = _class_kinds(len(CLASS_NAMES), class_kind)
    cls = np.asarray(classes, dtype=np.int64)
    valid = (cls > 0) & (cls < len(CLASS_NAMES))
    if confidence is not None:
        valid &= confidence >= config.min_confidence
    valid &= kinds[np.clip(cls, 0, len(CLASS_NAMES) - 1)] > 0
    parts = _components(frame, cls, valid, config)
    if parts is None:
        return []
    idx, comp, big, world, first = parts
    node_class = cls.reshape(-1)[idx]
    viewpoint = tuple(float(v) for v in frame.camera_position)
    out: list[Detection] = []
    for c in sorted(big.tolist(), key=lambda c: (int(node_class[first[c]]), int(first[c]))):  # by class, then image order
        k = int(node_class[first[c]])
        sel = world[comp == c]
        out.append(Detection(class_kind(k), "", CLASS_NAMES[k], "", len(sel), points=sel, viewpoint=viewpoint))
    return out


def _components(frame: CameraFrame, lab: np.ndarray, valid: np.ndarray, config: PerceptionConfig):
    """The depth-aware connected components of the ``valid`` pixels of equal ``lab`` (the rule of
    :func:`split_instances`): (pixel indices, component per pixel, components of at least
    ``min_pixels``, world points per pixel, first pixel per component), or None when too few
    pixels are valid."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    depth = np.asarray(frame.depth_m, dtype=np.float64)
    valid = valid & (depth > 0) & (depth <= config.max_depth_m)
    H, W = lab.shape
    idx = np.flatnonzero(valid)
    if len(idx) < config.min_pixels:
        return None
    rows, cols = np.divmod(idx, W)
    z = depth.reshape(-1)[idx]
    cam = pixel_rays(frame, rows.astype(float), cols.astype(float)) * z[:, None]
    node = np.full(H * W, -1, dtype=np.int64)
    node[idx] = np.arange(len(idx))
    node = node.reshape(H, W)
    lab = np.where(valid, lab, 0)
    fx = float(frame.intrinsic[0, 0])
    src, dst = [], []
    for dr, dc in _NEIGHBOURS:
        c0, c1 = max(0, -dc), W - max(0, dc)
        a = node[:H - dr, c0:c1]
        b = node[dr:, c0 + dc:c1 + dc]
        same = (a >= 0) & (b >= 0) & (lab[:H - dr, c0:c1] == lab[dr:, c0 + dc:c1 + dc])
        ia, ib = a[same], b[same]
        gap = np.linalg.norm(cam[ia] - cam[ib], axis=1)
        near = gap <= np.maximum(config.instance_eps_m, 3.0 * np.minimum(z[ia], z[ib]) / fx)
        src.append(ia[near])
        dst.append(ib[near])
    s, d = np.concatenate(src), np.concatenate(dst)
    graph = coo_matrix((np.ones(len(s), dtype=bool), (s, d)), shape=(len(idx), len(idx)))
    _, comp = connected_components(graph, directed=False)
    sizes = np.bincount(comp)
    big = np.flatnonzero(sizes >= config.min_pixels)
    if len(big) == 0:
        return None
    R, t = frame.extrinsic[:, :3], frame.extrinsic[:, 3]
    world = (cam - t) @ R
    first = np.full(len(sizes), len(idx), dtype=np.int64)
    np.minimum.at(first, comp, np.arange(len(idx)))
    return idx, comp, big, world, first


_KINDS: dict[int, np.ndarray] = {}


def _class_kinds(n: int, class_kind) -> np.ndarray:
    """Per class: 1 object, 2 receptacle, 0 background."""
    if n not in _KINDS:
        _KINDS[n] = np.array([{"object": 1, "receptacle": 2}.get(class_kind(k), 0) for k in range(n)], dtype=np.int64)
    return _KINDS[n]


def detect_learned(frame: CameraFrame, config: PerceptionConfig) -> list[Detection]:
    """learned mode: classes from the segmenter (:func:`.segnet.segment`), instances by
    :func:`split_instances` over the pixels whose kind is confident, each with the most probable
    class of its kind (``instance_by='kind-class'``; see :func:`kind_classes`), or over the
    pixels whose class is (``'class'``). Reads only the frame's RGB, depth and camera."""
    from .segnet import kind_class_labels, load_segnet, segment

    net = load_segnet(config.weights or None)
    if config.instance_by == "class":
        seg = segment(net, frame)
        return split_instances(frame, seg.classes, config, seg.confidence)
    return split_instances(frame, kind_class_labels(net, frame, config.min_confidence), config)


def kind_classes(kinds: np.ndarray, scores: np.ndarray, confidence: np.ndarray, min_confidence: float) -> np.ndarray:
    """Per pixel whose most probable kind (object / receptacle) has at least ``min_confidence``:
    the most probable class of that kind; 0 elsewhere. An object the network is unsure of
    between categories keeps its pixels: by class confidence they fall below the threshold and
    the rest scatter into fragments under ``min_pixels`` (on held-out primitive frames one
    detection covers 97.5% of the object instances of 20 px or more this way, 94.5% by class:
    ``benchmarks/instance_coverage.py``).
    ``scores``: per row-major pixel, a score per class that orders the classes as their
    probabilities do (the logits or the softmax)."""
    from .classes import CLASS_NAMES, class_kind

    kind_of = _class_kinds(len(CLASS_NAMES), class_kind)
    out = np.zeros(kinds.size, dtype=np.int64)
    flat_kind = kinds.reshape(-1)
    ok = confidence.reshape(-1) >= min_confidence
    for kind in (1, 2):
        rows = np.flatnonzero((flat_kind == kind) & ok)
        cols = np.flatnonzero(kind_of == kind)
        if len(rows):
            out[rows] = cols[np.asarray(scores)[rows][:, cols].argmax(1)]
    return out.reshape(kinds.shape)
