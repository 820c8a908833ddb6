"""Real asset tier: conversion time of every furniture and object mesh the catalogs use.

Each receptacle category is converted at the middle of its catalog size range (``fit="surface"``
for the categories in ``SURFACE_FIT_CATEGORIES``), each object category with a YCB scan likewise
(visual GLB + convex collision OBJ). Prints, per item, the first-run time (conversion into an
empty cache) and the cached time (a second call: a file lookup), file size, stretch and, for
furniture, the model's resting height next to the primitive geometry's. Categories without an
acceptable model are listed with the reason.

Run: ``.venv/bin/python benchmarks/asset_convert.py`` (a fresh temporary cache unless
``--cache-dir`` is given).
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import tyro
from mopor_maniskill.tasks.assets.real import SURFACE_FIT_CATEGORIES, RealAssetLibrary

from mopor_maniskill.core.furniture import build_furniture
from mopor_maniskill.core.object_catalog import OBJECT_CATEGORIES
from mopor_maniskill.core.receptacle_catalog import RECEPTACLE_CATEGORIES

_MAIN_SURFACES = ("top", "seat", "counter_left", "tank", "basin")


@dataclass(frozen=True)
class Args:
    """Options of the asset conversion benchmark."""

    cache_dir: Path | None = None
    """Cache folder to convert into; default: a new temporary folder (so the first run converts)."""


def _mid(lo, hi) -> tuple[float, float, float]:
    return tuple(round((a + b) / 2, 3) for a, b in zip(lo, hi))


def _primitive_surface_z(category) -> float:
    model = build_furniture(category.kind, _mid(category.size_min, category.size_max), **category.params)
    for name in _MAIN_SURFACES:
        for s in model.surfaces:
            if s.id == name:
                return s.z
    return float("nan")


def run(args: Args) -> None:
    with tempfile.TemporaryDirectory(prefix="mopor_assets_") as tmp:
        cache = args.cache_dir or Path(tmp)
        t0 = time.perf_counter()
        lib = RealAssetLibrary(cache_dir=cache)
        n_models = len(lib.sh3d_models)
        print(f"cache: {cache}\nlibrary index: {n_models} Sweet Home 3D models read in "
              f"{time.perf_counter() - t0:.2f} s")
        first_total = cached_total = 0.0
        missing = []
        print(f"\n{'receptacle':17} {'fit':7} {'first s':>8} {'cached ms':>9} {'KB':>6} {'stretch':>7} "
              f"{'rest z':>6} {'prim z':>6}  models")
        for cat in RECEPTACLE_CATEGORIES.values():
            size = _mid(cat.size_min, cat.size_max)
            fit = "surface" if cat.name in SURFACE_FIT_CATEGORIES else "box"
            t = time.perf_counter()
            vis, reason = lib.furniture_visual_or_reason(cat.name, size, fit)
            first = time.perf_counter() - t
            if vis is None:
                missing.append((cat.name, reason))
                continue
            t = time.perf_counter()
            lib.furniture_visual(cat.name, size, fit)
            cached = time.perf_counter() - t
            first_total += first
            cached_total += cached
            kb = Path(vis.path).stat().st_size / 1024
            rest = f"{vis.support_z_m:.2f}" if vis.support_z_m is not None else "-"
            models = "+".join(m.split("#", 1)[1] for m in vis.sources)
            art = " (articulated: primitive in the env)" if cat.articulated else ""
            print(f"{cat.name:17} {fit:7} {first:8.2f} {cached * 1e3:9.2f} {kb:6.0f} {vis.stretch:7.2f} "
                  f"{rest:>6} {_primitive_surface_z(cat):6.2f}  {models}{art}")
        print(f"\n{'object':17} {'first s':>8} {'cached ms':>9} {'GLB KB':>6} {'stretch':>7}  scan")
        for cat in OBJECT_CATEGORIES.values():
            if not cat.ycb:
                continue
            size = _mid(cat.size_min, cat.size_max)
            t = time.perf_counter()
            vis, reason = lib.object_visual_or_reason(cat.name, size)
            if vis is not None:
                lib.object_collision(cat.name, size)
            first = time.perf_counter() - t
            if vis is None:
                missing.append((cat.name, reason))
                continue
            t = time.perf_counter()
            lib.object_visual(cat.name, size)
            lib.object_collision(cat.name, size)
            cached = time.perf_counter() - t
            first_total += first
            cached_total += cached
            kb = Path(vis.path).stat().st_size / 1024
            print(f"{cat.name:17} {first:8.2f} {cached * 1e3:9.2f} {kb:6.0f} {vis.stretch:7.2f}  {cat.ycb}")
        total_mb = sum(p.stat().st_size for p in Path(cache).rglob("*") if p.is_file()) / 2**20
        print(f"\ntotal first run: {first_total:.1f} s; total cached: {cached_total * 1e3:.1f} ms; "
              f"cache size {total_mb:.1f} MiB")
        print("\nno real model (primitive geometry is used):")
        for name, reason in missing:
            print(f"  {name}: {reason}")


if __name__ == "__main__":
    run(tyro.cli(Args))
