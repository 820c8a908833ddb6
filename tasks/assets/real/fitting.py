"""Mesh fitting: scale a mesh per axis so its bounding box is a requested size, measure the
stretch that takes, and build a small convex collision hull (pure numpy + trimesh)."""

from __future__ import annotations

import math

import numpy as np
import trimesh

__all__ = ["affine", "check_size", "fit_box", "stretch_of", "support_hull"]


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

