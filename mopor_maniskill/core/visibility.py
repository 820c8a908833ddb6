"""Geometric visibility from the agent's head camera (pure numpy ray casting).

The benchmark generator labels every object of an episode as visible / hidden from the agent's
start pose with this test, and a sim test checks it against the rendered segmentation. To make
the labels safe, the test is two-sided:

- **visible** needs at least ``min_fraction`` of sample points on the object's rendered shape
  to project into the image and reach the camera with *over-approximated* occluders (every
  receptacle part, wall, and the full box of every other object), and an estimated visible
  area of at least ``min_pixels`` pixels;
- **hidden** needs *no* sample point on a slightly enlarged box of the object to reach the
  camera with *under-approximated* occluders (spheres and cylinders replaced by inscribed boxes);
- everything else is **ambiguous**; the generator re-places such objects instead of guessing.

All boxes are world-axis-aligned (receptacle and object yaws are multiples of 90 degrees).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .agent_model import CAMERA_FOV_RAD, CAMERA_NEAR_M, camera_pose
from .episode import EpisodeSpec, ObjectSpec, Placement, Pose2D, ReceptacleSpec
from .furniture import build_furniture
from .object_catalog import object_category
from .receptacle_catalog import receptacle_category
from .walls import wall_segments

__all__ = ["OPEN_LOOK_DISTANCES_M", "ObjectVisibility", "VisibilityConfig", "estimated_pixels", "object_box", "object_sample_points",
           "object_visibility", "open_view_pixels", "points_in_view", "scene_boxes"]

Label = Literal["visible", "hidden", "ambiguous"]


@dataclass(frozen=True)
class VisibilityConfig:
    """Thresholds of the two-sided test (at the reference resolution)."""

    width: int = 128
    """Reference image width in pixels."""
    height: int = 128
    """Reference image height in pixels."""
    min_fraction: float = 0.25
    """Fraction of sample points that must be seen for 'visible'."""
    min_pixels: float = 4.0
    """Estimated visible area (pixels) needed for 'visible'."""
    border_px: float = 1.5
    """Points closer than this to the image border do not count as seen ('visible' side)."""
    hidden_margin_m: float = 0.02
    """The box used for the 'hidden' side is enlarged by this on every side."""


@dataclass(frozen=True)
class ObjectVisibility:
    """Result for one object: label, fraction of visible sample points, estimated pixels."""

    object_id: str
    label: Label
    visible_fraction: float
    est_pixels: float


def _aabb(center, half, yaw) -> np.ndarray:
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    hx = c * half[0] + s * half[1]
    hy = s * half[0] + c * half[1]
    cx, cy, cz = center
    return np.array([cx - hx, cy - hy, cz - half[2], cx + hx, cy + hy, cz + half[2]])


def _object_boxes(o: ObjectSpec, pl: Placement, inner: bool) -> np.ndarray:
    """Box of an object's rendered shape (``inner``: inscribed box of a sphere / cylinder)."""
    sx, sy, sz = o.size
    shape = object_category(o.category).shape
    center = (pl.position[0], pl.position[1], pl.position[2])
    if shape == "sphere":
        r = min(sx, sy, sz) / 2
        h = r / math.sqrt(3) if inner else r
        return _aabb(center, (h, h, h), 0.0)
    if shape == "cylinder":
        r = min(sx, sy) / 2
        h = r / math.sqrt(2) if inner else r
        return _aabb(center, (h, h, sz / 2), 0.0)
    return _aabb(center, (sx / 2, sy / 2, sz / 2), pl.yaw)


def scene_boxes(spec: EpisodeSpec, opened: str | None = None) -> np.ndarray:
    """(M, 6) AABBs of walls and every receptacle part with all joints closed; with ``opened``
    (a receptacle id) that receptacle's moving parts (doors, drawers) are left out, as when they
    are swung or slid out of the way."""
    boxes = []
    t, h = spec.layout.wall_thickness, spec.layout.wall_height
    for seg in wall_segments(spec.layout):
        if seg.axis == "x":
            boxes.append([seg.lo, seg.coord - t / 2, 0.0, seg.hi, seg.coord + t / 2, h])
        else:
            boxes.append([seg.coord - t / 2, seg.lo, 0.0, seg.coord + t / 2, seg.hi, h])
    for rec in spec.receptacles:
        cat = receptacle_category(rec.category)
        model = build_furniture(cat.kind, rec.size, **cat.params)
        for link, parts in model.links.items():
            if rec.id == opened and link != "body":
                continue
            for p in parts:
                wx, wy = rec.pose.transform(p.center[0], p.center[1])
                boxes.append(_aabb((wx, wy, p.center[2]), p.half, rec.pose.yaw))
    return np.asarray(boxes, dtype=np.float64)


def estimated_pixels(size, fraction: float, distance_m: float, cfg: VisibilityConfig) -> float:
    """Estimated visible area (pixels at ``cfg``'s resolution) of an object of extents ``size``
    of which ``fraction`` of the surface samples are seen from ``distance_m``."""
    f = (cfg.height / 2) / math.tan(CAMERA_FOV_RAD / 2)
    extent = float(np.sqrt(size[0] * size[2] + size[1] * size[2]) / 1.4)
    return fraction * (f * extent / max(distance_m, 1e-3)) ** 2


def _sample_shape(o: ObjectSpec, pl: Placement, n: int = 5, shrink: float = 0.9) -> np.ndarray:
    """Points on the rendered shape's surface (no bottom), pulled slightly inward."""
    sx, sy, sz = o.size
    shape = object_category(o.category).shape
    c = np.array(pl.position, dtype=np.float64)
    if shape == "sphere":
        r = min(sx, sy, sz) / 2 * shrink
        th, ph = np.meshgrid(np.linspace(0, 2 * np.pi, 2 * n, endpoint=False), np.linspace(-0.3, 1.4, n))
        pts = np.stack([np.cos(th) * np.cos(ph), np.sin(th) * np.cos(ph), np.sin(ph)], -1).reshape(-1, 3)
        return c + r * pts
    if shape == "cylinder":
        r = min(sx, sy) / 2 * shrink
        th, z = np.meshgrid(np.linspace(0, 2 * np.pi, 2 * n, endpoint=False), np.linspace(-0.45, 0.45, n) * sz * shrink / 0.9)
        side = np.stack([r * np.cos(th), r * np.sin(th), z], -1).reshape(-1, 3)
        rr, tt = np.meshgrid(np.linspace(0.0, r, 3), np.linspace(0, 2 * np.pi, n, endpoint=False))
        top = np.stack([rr * np.cos(tt), rr * np.sin(tt), np.full_like(rr, sz / 2 * shrink)], -1).reshape(-1, 3)
        return c + np.concatenate([side, top])
    box = _aabb(pl.position, (sx / 2 * shrink, sy / 2 * shrink, sz / 2 * shrink), pl.yaw)
    return _box_face_points(box, n, include_bottom=False)


def _box_face_points(box: np.ndarray, n: int, include_bottom: bool) -> np.ndarray:
    lo, hi = box[:3], box[3:]
    u = np.linspace(0.0, 1.0, n)
    a, b = np.meshgrid(u, u)
    a, b = a.ravel(), b.ravel()
    pts = []
    for axis in range(3):
        o1, o2 = [k for k in range(3) if k != axis]
        for side, val in ((0, lo[axis]), (1, hi[axis])):
            if axis == 2 and side == 0 and not include_bottom:
                continue
            p = np.empty((a.size, 3))
            p[:, axis] = val
            p[:, o1] = lo[o1] + a * (hi[o1] - lo[o1])
            p[:, o2] = lo[o2] + b * (hi[o2] - lo[o2])
            pts.append(p)
    return np.concatenate(pts)


def _project(points: np.ndarray, cam_pos, cam_R, cfg: VisibilityConfig, border: float):
    """Pixel coordinates and an in-image mask (OpenCV pinhole, SAPIEN camera axes)."""
    rel = (points - cam_pos) @ cam_R  # columns: forward, left, up
    fwd, left, up = rel[:, 0], rel[:, 1], rel[:, 2]
    f = (cfg.height / 2) / math.tan(CAMERA_FOV_RAD / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = cfg.width / 2 - f * left / fwd
        v = cfg.height / 2 - f * up / fwd
    ok = (fwd > CAMERA_NEAR_M) & (u >= border) & (u <= cfg.width - border) & (v >= border) & (v <= cfg.height - border)
    return u, v, fwd, ok


def _rays_blocked(origin: np.ndarray, targets: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """For each target point, whether the segment camera -> point crosses any box (slab test).
    One axis at a time (entry the latest slab entry, exit the earliest exit), in place: the same
    numbers as the three axes at once, with a fifth of the temporary arrays."""
    if len(boxes) == 0 or len(targets) == 0:
        return np.zeros(len(targets), dtype=bool)
    d = targets - origin  # (K, 3), parameter t in [0, 1]
    lo = boxes[:, :3] - origin
    hi = boxes[:, 3:] - origin
    inside = (origin >= boxes[:, :3]) & (origin <= boxes[:, 3:])
    enter = leave = None
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        for a in range(3):
            t1 = inv[:, a, None] * lo[None, :, a]
            t2 = inv[:, a, None] * hi[None, :, a]
            tmin = np.minimum(t1, t2)
            tmax = np.maximum(t1, t2, out=t1)
            # a zero direction component: inside the slab -> (-inf, inf), outside -> empty
            par = np.flatnonzero(d[:, a] == 0)
            if len(par):
                tmin[par] = np.where(inside[:, a], -np.inf, np.inf)
                tmax[par] = np.where(inside[:, a], np.inf, -np.inf)
            if enter is None:
                enter, leave = tmin, tmax
            else:
                np.maximum(enter, tmin, out=enter)
                np.minimum(leave, tmax, out=leave)
    hit = (enter <= leave) & (leave > 1e-6) & (enter < 1.0 - 1e-4)
    return hit.any(axis=1)


def object_visibility(spec: EpisodeSpec, phase: Literal["current", "goal"] = "current",
                      agent_pose: Pose2D | None = None, cfg: VisibilityConfig = VisibilityConfig(),
                      static_boxes: np.ndarray | None = None) -> dict[str, ObjectVisibility]:
    """Label every object of ``spec`` as visible / hidden / ambiguous from the agent's camera."""
    pose = agent_pose or spec.agent_start
    cam_pos, cam_R = camera_pose(pose)
    static = scene_boxes(spec) if static_boxes is None else static_boxes
    placements = {o.id: (o.current if phase == "current" else o.goal) for o in spec.objects}
    outer = {o.id: _object_boxes(o, placements[o.id], inner=False) for o in spec.objects}
    inner = {o.id: _object_boxes(o, placements[o.id], inner=True) for o in spec.objects}
    out = {}
    for o in spec.objects:
        pl = placements[o.id]
        others_outer = np.array([outer[k] for k in outer if k != o.id]).reshape(-1, 6)
        others_inner = np.array([inner[k] for k in inner if k != o.id]).reshape(-1, 6)
        # ---- visible side
        pts = _sample_shape(o, pl)
        _u, _v, _depth, ok = _project(pts, cam_pos, cam_R, cfg, cfg.border_px)
        seen = np.zeros(len(pts), dtype=bool)
        if ok.any():
            blocked = _rays_blocked(cam_pos, pts[ok], np.concatenate([static, others_outer]))
            seen[np.flatnonzero(ok)[~blocked]] = True
        frac = float(seen.mean())
        dist = float(np.linalg.norm(np.array(pl.position) - cam_pos))
        est_px = estimated_pixels(o.size, frac, dist, cfg)
        if frac >= cfg.min_fraction and est_px >= cfg.min_pixels:
            out[o.id] = ObjectVisibility(o.id, "visible", frac, est_px)
            continue
        # ---- hidden side
        m = cfg.hidden_margin_m
        box = outer[o.id] + np.array([-m, -m, -m, m, m, m])
        hp = _box_face_points(box, 6, include_bottom=True)
        _u, _v, _depth, ok = _project(hp, cam_pos, cam_R, cfg, -1.0)
        any_seen = False
        if ok.any():
            # the object's own support is part of the static boxes; points on the enlarged box's
            # bottom face sit inside it and are blocked there, which is what rendering does too
            blocked = _rays_blocked(cam_pos, hp[ok], np.concatenate([static, others_inner]))
            any_seen = bool((~blocked).any())
        label: Label = "ambiguous" if any_seen else "hidden"
        out[o.id] = ObjectVisibility(o.id, label, frac, est_px)
    return out


OPEN_LOOK_DISTANCES_M = (0.75, 1.3)
"""Stand distances in front of an open receptacle from which the explorer and the search skill
look into it (:func:`mopor_maniskill.skills.explore.look_into`)."""


def open_view_pixels(rec: ReceptacleSpec, xyz, size, static_opened: np.ndarray,
                     distances=OPEN_LOOK_DISTANCES_M, cfg: VisibilityConfig = VisibilityConfig()) -> float:
    """Estimated visible area (pixels, best over the stand points) of a box of ``size`` centred
    at ``xyz`` inside ``rec`` with its doors open, seen from ``distances`` in front of the
    receptacle facing its centre. ``static_opened``: :func:`scene_boxes` with ``opened=rec.id``
    (other objects are not occluders here). 0 when under ``cfg.min_fraction`` of the box's
    sample points are seen from every stand point: such a place cannot be checked by looking."""
    box = _aabb(tuple(xyz), (size[0] / 2 * 0.9, size[1] / 2 * 0.9, size[2] / 2 * 0.9), rec.pose.yaw)
    pts = _box_face_points(box, 5, include_bottom=False)
    best = 0.0
    for d in distances:
        bx, by = rec.pose.transform(0.0, -(rec.size[1] / 2 + d))
        pose = Pose2D(bx, by, math.atan2(xyz[1] - by, xyz[0] - bx))
        cam_pos, cam_R = camera_pose(pose)
        _u, _v, _depth, ok = _project(pts, cam_pos, cam_R, cfg, cfg.border_px)
        if not ok.any():
            continue
        seen = np.zeros(len(pts), dtype=bool)
        seen[np.flatnonzero(ok)[~_rays_blocked(cam_pos, pts[ok], static_opened)]] = True
        frac = float(seen.mean())
        if frac < cfg.min_fraction:
            continue
        dist = float(np.linalg.norm(np.asarray(xyz, dtype=float) - cam_pos))
        best = max(best, estimated_pixels(size, frac, dist, cfg))
    return best


def points_in_view(points, pose: Pose2D, occluders: np.ndarray, cfg: VisibilityConfig = VisibilityConfig()
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Which of ``points`` (N, 3) the head camera at base ``pose`` sees, and their camera rays.

    A point is seen when it projects inside the image (``cfg.border_px`` in) in front of the
    camera and the segment to it crosses none of ``occluders`` ((M, 6) AABBs, e.g.
    :func:`scene_boxes`). Returns (seen (N,) bool, rays (N, 3): point minus camera position)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    cam_pos, cam_R = camera_pose(pose)
    _u, _v, _depth, ok = _project(pts, cam_pos, cam_R, cfg, cfg.border_px)
    seen = np.zeros(len(pts), dtype=bool)
    if ok.any():
        idx = np.flatnonzero(ok)
        boxes = np.asarray(occluders, dtype=np.float64).reshape(-1, 6)
        # only boxes that overlap the hull of the camera and the points can block a ray
        lo = np.minimum(pts[idx].min(axis=0), cam_pos)
        hi = np.maximum(pts[idx].max(axis=0), cam_pos)
        near = np.all(boxes[:, :3] <= hi, axis=1) & np.all(boxes[:, 3:] >= lo, axis=1)
        seen[idx[~_rays_blocked(cam_pos, pts[idx], boxes[near])]] = True
    return seen, pts - cam_pos


def object_sample_points(o: ObjectSpec, placement: Placement) -> np.ndarray:
    """Points on the rendered shape of ``o`` at ``placement`` (no bottom), as the 'visible' side
    of :func:`object_visibility` samples it."""
    return _sample_shape(o, placement)


def object_box(o: ObjectSpec, placement: Placement) -> np.ndarray:
    """(6,) AABB of the rendered shape of ``o`` at ``placement``."""
    return _object_boxes(o, placement, inner=False)
