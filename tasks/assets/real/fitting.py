"""Mesh fitting: scale a mesh per axis so its bounding box is a requested size, measure the
stretch that takes, and build a small convex collision hull (pure numpy + trimesh)."""

from __future__ import annotations

import math

import numpy as np
import trimesh

__all__ = ["affine", "check_size", "decimate", "fit_box", "match_rest_heights", "rest_heights", "stretch_of", "support_hull",
           "top_below"]


def stretch_of(scale: np.ndarray) -> float:
    return float(np.max(scale) / np.min(scale))


def affine(linear: np.ndarray, offset: np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = linear
    m[:3, 3] = offset
    return m



def fit_box(meshes: list[trimesh.Trimesh], linear: np.ndarray, target: np.ndarray,
             center: np.ndarray) -> None:
    """Apply ``linear``, then scale/translate so the joint bounding box is ``target`` at ``center``."""
    rotated = np.vstack([m.vertices for m in meshes]) @ linear.T
    rlo, rhi = rotated.min(axis=0), rotated.max(axis=0)
    scale = target / np.maximum(rhi - rlo, 1e-9)
    offset = center - scale * (rlo + rhi) / 2
    full = affine(np.diag(scale) @ linear, offset)
    for m in meshes:
        m.apply_transform(full)



def top_below(triangles: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Per point ``(x, y, z0)``: the highest z of the triangles ``(n, 3, 3)`` straight below
    it (under ``z0``); nan where none is. A downward ray cast without a spatial index."""
    out = np.full(len(points), np.nan)
    lo, hi = triangles[:, :, :2].min(axis=1), triangles[:, :, :2].max(axis=1)
    for k, (x, y, z0) in enumerate(points):
        near = np.all((lo <= (x, y)) & (hi >= (x, y)), axis=1) & (triangles[:, :, 2].min(axis=1) < z0)
        a, b, c = (triangles[near, j] for j in range(3))
        v0, v1, v2 = b[:, :2] - a[:, :2], c[:, :2] - a[:, :2], np.array([x, y]) - a[:, :2]
        den = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
        ok = np.abs(den) > 1e-12
        den = np.where(ok, den, 1.0)
        v = (v2[:, 0] * v1[:, 1] - v1[:, 0] * v2[:, 1]) / den
        w = (v0[:, 0] * v2[:, 1] - v2[:, 0] * v0[:, 1]) / den
        u = 1.0 - v - w
        z = u * a[:, 2] + v * b[:, 2] + w * c[:, 2]
        z = z[ok & (u >= 0) & (v >= 0) & (w >= 0) & (z < z0)]
        if z.size:
            out[k] = z.max()
    return out


def rest_heights(meshes: list[trimesh.Trimesh], surfaces, probe_m: float = 0.25) -> np.ndarray:
    """Per surface (``cx, cy, hx, hy, z, max_height`` in the mesh's frame): the median height of
    the meshes' top over the inner 80% of its rectangle (7 x 5 downward rays from
    ``z + min(probe_m, max_height / 2)``: below the next board up), nan where no ray hits."""
    tris = np.concatenate([m.triangles for m in meshes])
    out = []
    for s in surfaces:
        gx, gy = np.meshgrid(np.linspace(s.cx - 0.8 * s.hx, s.cx + 0.8 * s.hx, 7),
                             np.linspace(s.cy - 0.8 * s.hy, s.cy + 0.8 * s.hy, 5))
        start = s.z + min(probe_m, 0.5 * s.max_height)
        z = top_below(tris, np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, start)], axis=1))
        out.append(float(np.nanmedian(z)) if np.isfinite(z).any() else math.nan)
    return np.array(out)


def match_rest_heights(meshes: list[trimesh.Trimesh], measured: np.ndarray, wanted: np.ndarray, height: float,
                       tolerance_m: float = 0.005) -> tuple[np.ndarray, np.ndarray] | None:
    """Move the meshes' resting surfaces down onto the collision surfaces: where a surface's
    measured visual height is more than ``tolerance_m`` above the height objects rest at
    (``wanted``), z is remapped piecewise-linearly so that it lands there, with 0, ``height``
    and every other surface's measured height fixed. An object resting on the collision box is
    then not sunk into a cushion or a board. A visual below its surface is left (the object
    stands a little proud, in view). Returns the control points ``(measured, moved to)``, or
    None when nothing moved."""
    ok = np.isfinite(measured) & (measured > 0) & (measured < height)
    if not np.any(ok & (measured - wanted > tolerance_m)):
        return None
    xs, ws = measured[ok], wanted[ok]
    target = np.where(xs - ws > tolerance_m, ws, xs)
    order = np.argsort(xs)
    xp = np.concatenate([[0.0], xs[order], [height]])
    fp = np.concatenate([[0.0], target[order], [height]])
    if np.any(np.diff(xp) <= 0) or np.any(np.diff(fp) <= 0):  # not monotone: leave the mesh as fitted
        return None
    for m in meshes:
        v = m.vertices.copy()
        v[:, 2] = np.interp(v[:, 2], xp, fp)
        m.vertices = v
    return xp[1:-1], fp[1:-1]


KEEP_PART_FACES = 500
"""Parts with at most this many triangles are never decimated."""


def decimate(meshes: list[trimesh.Trimesh], max_faces: int) -> list[trimesh.Trimesh]:
    """The meshes with at most about ``max_faces`` triangles together (quadric decimation,
    open3d), each part keeping its material; a part with UV texture coordinates is kept as it is
    (decimation would tear its texture), and so is every part when they are under the budget.
    The software rasteriser's time per view grows with the triangles in view: a scanned object
    has 16k of them and a Sweet Home 3D bathtub 60k, where the primitive tier draws 12 per box."""
    total = sum(len(m.faces) for m in meshes)
    if total <= max_faces:
        return meshes
    import open3d as o3d

    # parts of a few hundred triangles (a shelf's boards, a table top) are kept whole: cut to
    # a share of the budget they lose their shape; the large parts share what is left
    kept = sum(len(m.faces) for m in meshes if len(m.faces) <= KEEP_PART_FACES)
    large = total - kept
    out = []
    for m in meshes:
        uv = getattr(m.visual, "uv", None)
        want = max(KEEP_PART_FACES, int(max(max_faces - kept, 0) * len(m.faces) / max(large, 1)))
        if uv is not None or len(m.faces) <= want:
            out.append(m)
            continue
        o = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(np.asarray(m.vertices, float)),
                                      o3d.utility.Vector3iVector(np.asarray(m.faces, np.int32)))
        q = o.simplify_quadric_decimation(target_number_of_triangles=want)
        for voxel_m in (0.005, 0.01, 0.02):  # many small pieces (wire shelving) stop the quadric
            if len(q.triangles) <= 1.5 * want:
                break
            q = o.simplify_vertex_clustering(voxel_size=voxel_m)
        d = trimesh.Trimesh(np.asarray(q.vertices), np.asarray(q.triangles), process=True)
        if len(d.faces) == 0:  # nothing left of a tiny part: keep it
            out.append(m)
            continue
        d.visual = trimesh.visual.TextureVisuals(material=m.visual.material) \
            if isinstance(m.visual, trimesh.visual.TextureVisuals) else m.visual.copy()
        out.append(d)
    # decimation moves extreme vertices inwards: restore the joint bounding box exactly
    lo0, hi0 = _bounds(meshes)
    lo1, hi1 = _bounds(out)
    scale = (hi0 - lo0) / np.maximum(hi1 - lo1, 1e-9)
    for m in out:
        if m not in meshes:
            m.vertices = lo0 + (np.asarray(m.vertices) - lo1) * scale
    return out


def _bounds(meshes: list[trimesh.Trimesh]) -> tuple[np.ndarray, np.ndarray]:
    v = np.concatenate([np.asarray(m.vertices) for m in meshes])
    return v.min(axis=0), v.max(axis=0)


def _fibonacci_directions(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * k / n)
    theta = math.pi * (1 + 5 ** 0.5) * k
    return np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], axis=1)



def support_hull(mesh: trimesh.Trimesh, n_directions: int = 96) -> trimesh.Trimesh:
    """Convex hull of the mesh's extreme points in fixed directions (deterministic).

    At most ``n_directions + 6`` vertices and so under 255 faces, PhysX's limit for a convex mesh.
    """
    hull = mesh.convex_hull
    dirs = _fibonacci_directions(n_directions)
    dirs = np.vstack([dirs, np.eye(3), -np.eye(3)])  # keep the exact bounding box
    idx = np.unique(np.argmax(hull.vertices @ dirs.T, axis=0))
    return trimesh.convex.convex_hull(hull.vertices[idx])



def check_size(size, what: str) -> np.ndarray:
    try:
        arr = np.asarray(size, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: expected (x, y, z) in metres, got {size!r}") from None
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{what}: expected three positive finite sizes in metres, got {size!r}")
    return np.round(arr, 3)

