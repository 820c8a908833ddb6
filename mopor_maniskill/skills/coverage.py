"""How much of each receptacle's resting surfaces the views showed, and at how many pixels.

:class:`SurfaceCoverage` lays sample points on every resting surface of every receptacle (a
grid ``sample_spacing_m`` apart, in the frame of the link that carries the surface, a centimetre
above the plane). For each processed view it projects them into the camera: a point is *in view*
when it lies in the image, in front of the camera, and the rendered depth at its pixel is no more
than ``depth_tolerance_m`` in front of it (nothing between the camera and the spot: no wall,
door, shelf or object). An in-view point's pixel scale is ``g = fx · fy / ρ²`` pixels per square metre of area facing the camera at distance
``ρ`` (``z`` its depth along the optical axis; the pixels near the image centre), and ``u_z``
the vertical component of the unit ray to it. Each point keeps the best ``g`` any view of the
phase gave it, with that view's ``u_z``. An enclosed surface counts only while its enclosure
is open.

An object of size ``(x, y, h)`` resting on a point seen at ``(g, u_z)`` spans about ``g · (x·y ·
|u_z| + h·min(x, y) · sqrt(1 - u_z²))`` pixels (its top and its narrower side, projected: a lower
bound on a box's projected area); the point is covered for it when that is at least
``min_object_pixels``. :meth:`SurfaceCoverage.covered_fraction` is the area-weighted share of
covered points over the receptacle's surfaces the object fits on (free height). It feeds the
belief's miss probability and the seen-empty test (:mod:`mopor_maniskill.core.belief`).
"""

from __future__ import annotations

import math

import numpy as np

from mopor_maniskill.core.belief import BeliefConfig
from mopor_maniskill.core.boxes import BoxArray
from mopor_maniskill.perception import CameraFrame

from .scene import _surface_T, is_enclosure_open

__all__ = ["SurfaceCoverage", "object_pixels", "surface_samples"]

_LIFT_M = 0.01


def surface_samples(surface, spacing_m: float, max_points: int) -> np.ndarray:
    """Sample points (N, 3) on a surface, in its link's frame: a grid with at least one point per
    ``spacing_m`` (coarser when that would exceed ``max_points``), a centimetre above the plane."""
    w, d = 2 * surface.hx, 2 * surface.hy
    s = max(spacing_m, math.sqrt(max(w * d, 1e-6) / max_points))
    nx, ny = max(1, round(w / s)), max(1, round(d / s))
    xs = surface.cx - surface.hx + (np.arange(nx) + 0.5) * w / nx
    ys = surface.cy - surface.hy + (np.arange(ny) + 0.5) * d / ny
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, surface.z + _LIFT_M)], axis=1)


def object_pixels(g, uz, size) -> np.ndarray:
    """Pixels an object of ``size`` (x, y, h) resting on spots seen at pixel scale ``g`` with ray
    component ``u_z`` spans (its top and narrower side projected; see the module docstring)."""
    x, y, h = (float(v) for v in size)
    uz = np.abs(np.asarray(uz, dtype=float))
    return np.asarray(g, dtype=float) * (x * y * uz + h * min(x, y) * np.sqrt(np.clip(1 - uz ** 2, 0.0, 1.0)))


def _body_T(rec) -> np.ndarray:
    """The receptacle's body frame (its footprint centre on the floor) in the world."""
    c, s = math.cos(rec.pose.yaw), math.sin(rec.pose.yaw)
    return np.array([[c, -s, 0, rec.pose.x], [s, c, 0, rec.pose.y], [0, 0, 1, 0], [0, 0, 0, 1.0]])


class SurfaceCoverage:
    """The best pixel density each spot of each receptacle's surfaces was seen at, this phase."""

    def __init__(self, env, config: BeliefConfig | None = None):
        self.env = env
        self.config = config = config or BeliefConfig()
        self.spec = env.unwrapped.episode_spec
        self._local: dict[tuple[str, str], np.ndarray] = {}
        self._world: dict[tuple[str, str], np.ndarray] = {}  # static surfaces, world frame
        self.best: dict[tuple[str, str], np.ndarray] = {}  # best pixel scale g per point
        self.uz: dict[tuple[str, str], np.ndarray] = {}  # |u_z| of the view that gave it
        self._area: dict[tuple[str, str], float] = {}
        self._offset: dict[tuple[str, str], int] = {}  # first index of a surface's points in the flat arrays
        self._frames: dict[tuple[str, str], tuple[tuple[bytes, bytes], np.ndarray]] = {}  # link poses, kept
        n = 0
        for rec in self.spec.receptacles:
            for s in rec.surfaces:
                key = (rec.id, s.id)
                pts = surface_samples(s, config.sample_spacing_m, config.max_samples_per_surface)
                self._local[key] = pts
                self._offset[key] = n
                n += len(pts)
                self._area[key] = 4 * s.hx * s.hy
                if s.link == "body" or not rec.articulated:
                    T = _body_T(rec)
                    self._world[key] = pts @ T[:3, :3].T + T[:3, 3]
        # one flat array per quantity; ``best`` and ``uz`` hold views of it per surface, so a
        # view updates every surface's points at once (add_view)
        self._best_flat, self._uz_flat = np.zeros(n), np.ones(n)
        for key, off in self._offset.items():
            m = len(self._local[key])
            self.best[key] = self._best_flat[off:off + m]
            self.uz[key] = self._uz_flat[off:off + m]
        self._static_pts = np.concatenate([self._world[k] for k in self._world]) if self._world else np.zeros((0, 3))
        self._static_index = np.concatenate([self._offset[k] + np.arange(len(self._world[k])) for k in self._world]) \
            if self._world else np.zeros(0, dtype=np.int64)
        self._static_rows: dict[tuple[str, str], slice] = {}
        r = 0
        for k, w in self._world.items():
            self._static_rows[k] = slice(r, r + len(w))
            r += len(w)
        self.n_views = 0
        self.intrinsic: np.ndarray | None = None
        """The camera intrinsics (3, 3) of the last view taken in."""
        self.image_size: tuple[int, int] | None = None
        """(height, width) of the last view taken in."""

    def _points(self, rec, s, closed_too: bool = False, qpos=None) -> np.ndarray | None:
        """World sample points of surface ``s`` of ``rec`` where they stand now; None for a
        closed enclosure unless ``closed_too`` (``qpos``: the receptacle's joints, if read)."""
        key = (rec.id, s.id)
        if not closed_too and s.enclosed and not is_enclosure_open(self.env, rec.id, s.id, qpos):
            return None
        if key in self._world:
            return self._world[key]
        T = self._link_T(rec, s.link)
        return self._local[key] @ T[:3, :3].T + T[:3, 3]

    def _link_T(self, rec, link: str) -> np.ndarray:
        """The surface link's frame in the world now; on the CPU sim kept while the link's pose
        (the float32 pose the frame is computed from) stays the same, as a closed door's does."""
        u = self.env.unwrapped
        if u.gpu_sim_enabled:
            return _surface_T(self.env, rec, link)
        pose = u.scene_builder.receptacles[rec.id].links_map[link]._objs[0].entity_pose
        now = (pose.p.tobytes(), pose.q.tobytes())
        kept = self._frames.get((rec.id, link))
        if kept is None or kept[0] != now:
            kept = (now, _surface_T(self.env, rec, link))
            self._frames[(rec.id, link)] = kept
        return kept[1]

    def add_view(self, frame: CameraFrame) -> None:
        """Take in one view: raise each in-view point's best density.

        All surfaces in reach at once (one projection of their points): the same numbers as one
        surface at a time, since a row of a matrix product does not depend on the other rows
        except in numpy's one-row case, which is computed alone here as it was there."""
        self.n_views += 1
        K, E, depth = frame.intrinsic, frame.extrinsic, frame.depth_m
        self.intrinsic, self.image_size = np.asarray(K, dtype=float), tuple(depth.shape[:2])
        R, t = E[:, :3], E[:, 3]
        cam = frame.camera_position
        h, w = depth.shape
        n_c = R @ np.array([0.0, 0.0, 1.0])
        tol = self.config.depth_tolerance_m
        static_take: list[slice] = []
        moving: list[tuple[tuple[str, str], np.ndarray]] = []
        for rec in self.spec.receptacles:
            reach = math.hypot(*rec.size[:2]) / 2 + 8.0
            if math.hypot(rec.pose.x - cam[0], rec.pose.y - cam[1]) > reach:
                continue
            # the joints once per receptacle and view (nothing moves within a view)
            qpos = self.env.unwrapped.receptacle_qpos(rec.id) \
                if rec.articulated and any(s.enclosed for s in rec.surfaces) else None
            for s in rec.surfaces:
                pts = self._points(rec, s, qpos=qpos)
                if pts is None:
                    continue
                key = (rec.id, s.id)
                if key in self._static_rows:
                    static_take.append(self._static_rows[key])
                else:
                    moving.append((key, pts))
        if not static_take and not moving:
            return
        # the points of every surface in reach (static ones from the kept world array), their
        # flat index, and which surface each belongs to (for the one-row products)
        rows = np.concatenate([np.arange(sl.start, sl.stop) for sl in static_take]) if static_take \
            else np.zeros(0, dtype=np.int64)
        parts = [self._static_pts[rows]] + [p for _, p in moving]
        index = [self._static_index[rows]] + [self._offset[k] + np.arange(len(p)) for k, p in moving]
        sizes = [sl.stop - sl.start for sl in static_take] + [len(p) for _, p in moving]
        pts = np.concatenate(parts)
        flat = np.concatenate(index)
        surf = np.repeat(np.arange(len(sizes)), sizes)
        pc = pts @ R.T + t
        starts = np.cumsum([0] + sizes[:-1])
        for i in np.flatnonzero(np.asarray(sizes) == 1):  # a one-point surface: numpy's one-row product
            r0 = int(starts[i])
            pc[r0:r0 + 1] = pts[r0:r0 + 1] @ R.T + t
        z = pc[:, 2]
        front = z > 0.05
        if not front.any():
            return
        u = np.full(len(z), -1)
        v = np.full(len(z), -1)
        u[front] = np.floor(K[0, 0] * pc[front, 0] / z[front] + K[0, 2]).astype(int)
        v[front] = np.floor(K[1, 1] * pc[front, 1] / z[front] + K[1, 2]).astype(int)
        ok = front & (u >= 0) & (u < w) & (v >= 0) & (v < h)
        if not ok.any():
            return
        idx = np.flatnonzero(ok)
        dm = depth[v[idx], u[idx]]
        clear = (dm <= 0) | (dm >= z[idx] - tol)
        idx = idx[clear]
        if not len(idx):
            return
        sel = pc[idx]
        rho = np.linalg.norm(sel, axis=1)
        g = K[0, 0] * K[1, 1] / rho ** 2
        uz = sel @ n_c
        per_surface = np.bincount(surf[idx], minlength=len(sizes))
        for i in np.flatnonzero(per_surface == 1):  # one point in view: numpy's one-row product
            j = np.flatnonzero(surf[idx] == i)
            uz[j] = sel[j] @ n_c
        uz = np.abs(uz) / rho
        at = flat[idx]
        better = g > self._best_flat[at]
        self._best_flat[at[better]] = g[better]
        self._uz_flat[at[better]] = uz[better]

    def covered_fraction(self, receptacle_id: str, size) -> float:
        """Area-weighted share of the receptacle's surfaces (those with the free height for an
        object of ``size`` (x, y, h); all when none has) seen at enough pixels for it."""
        h = float(size[2])
        rec = self.spec.receptacle(receptacle_id)
        surfs = [s for s in rec.surfaces if s.max_height >= h] or list(rec.surfaces)
        num = den = 0.0
        for s in surfs:
            key = (rec.id, s.id)
            b, uz = self.best[key], self.uz[key]
            if not len(b):
                continue
            px = object_pixels(b, uz, size)
            num += self._area[key] * float(np.mean(px >= self.config.min_object_pixels))
            den += self._area[key]
        return num / den if den > 0 else 0.0

    def uncovered_points(self, receptacle_id: str, surface_ids, size, min_pixels: float,
                         exclude=()) -> np.ndarray:
        """World points (K, 3) of the named surfaces of ``receptacle_id`` not yet seen at enough
        pixels for an object of ``size`` (at least ``min_pixels``), leaving out the points under
        the boxes of ``exclude`` (objects resting there hide the spot, and are seen themselves).
        An enclosure's points count by what the views showed while it was open: a fridge whose
        door swung back short of open is not covered (before, its closed shelves were left out and
        a look into it stopped at once)."""
        rec = self.spec.receptacle(receptacle_id)
        out = []
        for s in rec.surfaces:
            if s.id not in surface_ids:
                continue
            pts = self._points(rec, s, closed_too=True)
            key = (rec.id, s.id)
            mask = object_pixels(self.best[key], self.uz[key], size) < min_pixels
            if len(exclude):
                aabb = BoxArray.from_boxes(list(exclude)).aabb()
                lo, hi = aabb.center - aabb.half - 0.01, aabb.center + aabb.half + 0.01
                under = np.all((pts[:, None, :2] >= lo[None, :, :2]) & (pts[:, None, :2] <= hi[None, :, :2]), axis=2) \
                    & (pts[:, None, 2] >= lo[None, :, 2] - 0.05) & (pts[:, None, 2] <= hi[None, :, 2])
                mask &= ~under.any(axis=1)
            out.append(pts[mask])
        return np.concatenate(out) if out else np.zeros((0, 3))
