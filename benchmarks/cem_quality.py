"""CEM against exhaustive search: in what fraction of random swap-buffer queries is CEM's
objective within 5 % of the exact optimum (target: >= 95 %)?

Queries come from seeded synthetic 40-object scenes (``policies.collision.scenes``), one per
swap object, with the obstacles ``resolve_collisions`` uses (every other object's current box
and every goal box). The exhaustive optimum is exact: F = exp(-distance) falls with distance,
so the best valid cell is the nearest one, found by scoring every free cell nearest-first.
CEM's defaults were tuned on seeds 0-29; the default seeds here (2000-2099) are held out.

Run: ``.venv/bin/python benchmarks/cem_quality.py`` (``--help`` for options).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import tyro
from mopor_maniskill.policies.collision import CEMConfig
from mopor_maniskill.policies.collision.buffer import BufferQuery, BufferSpace
from mopor_maniskill.policies.collision.scenes import random_scene

from mopor_maniskill.core.boxes import BoxArray


@dataclass
class Args:
    """Options of the CEM quality benchmark."""

    n_scenes: int = 100
    """Seeded scenes (seeds first_seed .. first_seed + n_scenes - 1)."""
    first_seed: int = 2000
    """First scene seed."""
    n_objects: int = 40
    """Objects per scene."""
    n_swaps: int = 8
    """Swap pairs per scene (two queries each)."""
    tolerance: float = 0.05
    """Relative gap counted as a match: F_cem >= (1 - tolerance) * F_opt."""


def main(argv: list[str] | None = None) -> int:
    args = tyro.cli(Args, args=argv)
    cfg = CEMConfig()
    ratios, both_none, cem_missed = [], 0, 0
    for seed in range(args.first_seed, args.first_seed + args.n_scenes):
        scene = random_scene(seed, n_objects=args.n_objects, n_swaps=args.n_swaps)
        objs = scene.objects
        ids = [o.object_id for o in objs]
        cur = BoxArray.from_boxes([o.current for o in objs])
        goals = BoxArray.from_boxes([o.goal for o in objs])
        space = BufferSpace(scene.grid, cfg)
        for a, b in scene.swap_pairs:
            for i, j in ((ids.index(a), ids.index(b)), (ids.index(b), ids.index(a))):
                obstacles = BoxArray.concat([cur[np.arange(len(objs)) != i], goals])
                g = objs[j].goal
                q = BufferQuery(objs[i].current, (g.center[0], g.center[1], g.z_min), obstacles)
                ex = space.exhaustive(q)
                cem = space.cem(q, np.random.default_rng([seed, i, j]))
                if not ex.found:
                    both_none += int(not cem.found)
                    continue
                cem_missed += int(not cem.found)
                ratios.append(cem.objective / ex.objective)
    r = np.asarray(ratios)
    hit = r >= 1 - args.tolerance
    print(
        f"queries with a valid buffer: {len(r)} ({args.n_scenes} scenes, seeds {args.first_seed}.."
        f"{args.first_seed + args.n_scenes - 1}); no valid buffer anywhere: {both_none}; "
        f"CEM found none "
        f"where one exists: {cem_missed}"
    )
    print(
        f"CEM within {100 * args.tolerance:.0f}% of the exhaustive optimum: "
        f"{hit.mean():.3f} of queries "
        f"({int(hit.sum())}/{len(r)}); median F_cem/F_opt {np.median(r):.4f}, worst {r.min():.4f}"
    )
    print(f"target >= 95%: {'met' if hit.mean() >= 0.95 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
