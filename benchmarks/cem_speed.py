"""How long one CEM swap buffer takes on a 40-object receptacle map (target: <= 20 ms).

For each seeded synthetic scene (``policies.collision.scenes.random_scene``: 40 objects, 8 swap
pairs, 6 blocked goals, 16 receptacles with 1-3 stacked surfaces, 3 cm cells) it times

- ``cem``: one CEM buffer search for one swap object (what the target is about),
- ``exhaustive``: the exact nearest-valid-cell search for the same query, for comparison,
- ``resolve``: a full ``resolve_collisions`` call (detection + every buffer), per scene and
  divided by the number of buffers it handed out.

Run: ``.venv/bin/python benchmarks/cem_speed.py`` (``--help`` for options).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import tyro
from mopor_maniskill.policies.collision import CEMConfig, resolve_collisions
from mopor_maniskill.policies.collision.buffer import BufferQuery, BufferSpace
from mopor_maniskill.policies.collision.scenes import random_scene

from mopor_maniskill.core.boxes import BoxArray


@dataclass
class Args:
    """Options of the CEM speed benchmark."""

    n_scenes: int = 20
    """Seeded scenes to time (seeds first_seed .. first_seed + n_scenes - 1)."""
    first_seed: int = 1000
    """First scene seed."""
    n_objects: int = 40
    """Objects per scene."""
    n_swaps: int = 8
    """Swap pairs per scene (each gives two buffer searches)."""
    repeats: int = 3
    """Timed repetitions of every query (the median is reported)."""


def _swap_queries(scene):
    objs = scene.objects
    ids = [o.object_id for o in objs]
    cur = BoxArray.from_boxes([o.current for o in objs])
    goals = BoxArray.from_boxes([o.goal for o in objs])
    out = []
    for a, b in scene.swap_pairs:
        for i, j in ((ids.index(a), ids.index(b)), (ids.index(b), ids.index(a))):
            obstacles = BoxArray.concat([cur[np.arange(len(objs)) != i], goals])
            g = objs[j].goal
            out.append(
                (i, BufferQuery(objs[i].current, (g.center[0], g.center[1], g.z_min), obstacles))
            )
    return out


def main(argv: list[str] | None = None) -> int:
    args = tyro.cli(Args, args=argv)
    cfg = CEMConfig()
    cem_ms, ex_ms, resolve_ms, per_buffer_ms, n_cells = [], [], [], [], []
    for seed in range(args.first_seed, args.first_seed + args.n_scenes):
        scene = random_scene(seed, n_objects=args.n_objects, n_swaps=args.n_swaps)
        n_cells.append(len(scene.grid))
        space = BufferSpace(scene.grid, cfg)
        for i, q in _swap_queries(scene):
            t = []
            for r in range(args.repeats):
                t0 = time.perf_counter()
                space.cem(q, np.random.default_rng([seed, i, r]))
                t.append(time.perf_counter() - t0)
            cem_ms.append(1e3 * float(np.median(t)))
            t = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                space.exhaustive(q)
                t.append(time.perf_counter() - t0)
            ex_ms.append(1e3 * float(np.median(t)))
        t = []
        for r in range(args.repeats):
            t0 = time.perf_counter()
            res = resolve_collisions(scene.objects, scene.grid, config=cfg, seed=r)
            t.append(time.perf_counter() - t0)
        resolve_ms.append(1e3 * float(np.median(t)))
        per_buffer_ms.append(resolve_ms[-1] / max(1, sum(o.is_buffer for o in res)))

    def line(name, xs):
        xs = np.asarray(xs)
        return (
            f"{name:<28} median {np.median(xs):7.2f} ms   p95 {np.percentile(xs, 95):7.2f} ms   "
            f"max {xs.max():7.2f} ms   (n={len(xs)})"
        )

    print(
        f"scenes: {args.n_scenes} x {args.n_objects} objects, {args.n_swaps} swap pairs; "
        f"M^R cells per scene "
        f"median {int(np.median(n_cells))}; CEM N_f={cfg.n_samples} M_f={cfg.n_elite} "
        f"iterations={cfg.max_iterations}"
    )
    print(line("CEM, per swap buffer", cem_ms))
    print(line("exhaustive, per swap buffer", ex_ms))
    print(line("resolve_collisions, per scene", resolve_ms))
    print(line("resolve_collisions / buffer", per_buffer_ms))
    print(
        f"target <= 20 ms per swap buffer: "
        f"{'met' if np.median(cem_ms) <= 20 else 'NOT met'} (median CEM)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
