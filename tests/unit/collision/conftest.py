"""Reference geometry for the collision tests, written independently of the code under test:
polygon clipping instead of separating axes, corner checks instead of enclosing rectangles."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from mopor_maniskill.core.boxes import Box3D


def corners(box: Box3D) -> np.ndarray:
    hx, hy = box.size[0] / 2, box.size[1] / 2
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    loc = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
    return np.array(
        [(box.center[0] + c * x - s * y, box.center[1] + s * x + c * y) for x, y in loc]
    )


def _clip(poly, a, b):
    out = []

    def side(p):
        return (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])

    for k in range(len(poly)):
        p, q = poly[k], poly[(k + 1) % len(poly)]
        sp, sq = side(p), side(q)
        if sp >= 0:
            out.append(p)
        if (sp >= 0) != (sq >= 0):
            t = sp / (sp - sq)
            out.append(p + t * (q - p))
    return out


def footprint_overlap_area(a: Box3D, b: Box3D) -> float:
    poly = list(corners(a))
    cb = corners(b)
    for k in range(4):
        if not poly:
            return 0.0
        poly = _clip(poly, cb[k], cb[(k + 1) % 4])
    if len(poly) < 3:
        return 0.0
    p = np.array(poly)
    return 0.5 * abs(
        float(np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(p[:, 1], np.roll(p[:, 0], -1)))
    )


def z_overlap(a: Box3D, b: Box3D) -> float:
    return min(a.z_max, b.z_max) - max(a.z_min, b.z_min)


def inside_surface(box: Box3D, surf) -> bool:
    """All four footprint corners inside the surface rectangle, and the box resting on it."""
    loc = surf.to_local(corners(box))
    hx, hy = surf.half_extents
    return bool(
        (np.abs(loc[:, 0]) <= hx + 1e-6).all()
        and (np.abs(loc[:, 1]) <= hy + 1e-6).all()
        and abs(box.z_min - surf.z) < 1e-6
    )


def buffer_violations(res, objects, grid, reachable=None, tol=1e-3):
    """Every rule a buffer must satisfy, checked from scratch. Returns a list of violations."""
    bad = []
    by_id = {o.object_id: o for o in objects}
    buffers = {}
    for r in res.objects:
        if not r.is_buffer:
            continue
        o = by_id[r.object_id]
        g = r.resolved_goal
        box = o.current.moved_to(g.position, g.yaw)
        buffers[r.object_id] = box
        surf = next(
            (
                s
                for s in grid.surfaces
                if s.receptacle_id == g.receptacle_id and s.surface_id == g.surface_id
            ),
            None,
        )
        if surf is None:
            bad.append(f"{r.object_id}: buffer on unknown surface {g.receptacle_id}/{g.surface_id}")
        elif not inside_surface(box, surf):
            bad.append(
                f"{r.object_id}: buffer footprint leaves surface {g.receptacle_id}/{g.surface_id}"
            )
        for other in objects:
            for what, ob in (("current", other.current), ("goal", other.goal)):
                if other.object_id == r.object_id and what == "current":
                    continue
                if footprint_overlap_area(box, ob) > tol * tol and z_overlap(box, ob) > tol:
                    # tolerate grazing overlaps thinner than the overlap tolerance
                    shrunk = Box3D(
                        ob.center,
                        tuple(max(s - 2 * tol, 1e-4) for s in ob.size[:2]) + (ob.size[2],),
                        ob.yaw,
                    )
                    if footprint_overlap_area(box, shrunk) > 0:
                        bad.append(
                            f"{r.object_id}: buffer overlaps {what} box of {other.object_id}"
                        )
        if reachable is not None and not bool(reachable(np.array([g.position]))[0]):
            bad.append(f"{r.object_id}: buffer not reachable")
    ids = sorted(buffers)
    for i, a in enumerate(ids):
        for b in ids[i + 1 :]:
            shrunk = Box3D(
                buffers[b].center,
                tuple(s - 2 * tol for s in buffers[b].size[:2]) + (buffers[b].size[2],),
                buffers[b].yaw,
            )
            if (
                footprint_overlap_area(buffers[a], shrunk) > 0
                and z_overlap(buffers[a], buffers[b]) > tol
            ):
                bad.append(f"buffers of {a} and {b} overlap")
    return bad


@pytest.fixture(scope="session")
def ref():
    return SimpleNamespace(
        corners=corners,
        footprint_overlap_area=footprint_overlap_area,
        z_overlap=z_overlap,
        inside_surface=inside_surface,
        buffer_violations=buffer_violations,
    )
