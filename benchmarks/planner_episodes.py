"""Planners against the oracle on generated benchmark episodes, without the simulator.

`mopor planner bench` draws random instances: in its fully observed mode they have no swaps and
no blocked goals, and their travel is Euclidean. The benchmark's episodes always have both, and
the base drives between stand points on an apartment's floor. This script builds each episode's
planning MDP the way the oracle sees it (`mdp_from_episode` with the collision resolver's CEM
buffers and a `StandPointMetric` on the episode's map: the metres the skills drive), optionally
with every object known (`--full`, the planner's own share of the gap), and prints per episode
and per planner the TTL and its ratio to the oracle's (Held-Karp, exact at these sizes), then the
mean ratio and milliseconds per decision. On seed 53, multi-10-po episodes 0-9 the MDP agrees
with the simulator: full-knowledge DSG-CQL 1.069 x the oracle here, 1.059 in `mopor eval`.

    python benchmarks/planner_episodes.py --split multi-10-po --seed 4600 --episodes 20 --full
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from mopor_maniskill.policies.planner.episode_mdp import mdp_from_episode
from mopor_maniskill.policies.planner.mdp import run_episode
from mopor_maniskill.policies.planner.oracle import oracle_solution
from mopor_maniskill.policies.planner.registry import make_planner

from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.core.navgrid import M2D, GeodesicDistance
from mopor_maniskill.core.stand_points import StandPointMetric


def episode_mdp(spec, full: bool):
    grid = M2D.from_episode(spec)
    metric = StandPointMetric.from_spec(spec, grid.geodesics, GeodesicDistance(grid))
    mdp = mdp_from_episode(spec, metric, seed=0)
    if full:  # every object's place known from the start (read by reset)
        mdp.observability = ["visible"] * len(mdp.observability)
        mdp.reset()
    return mdp


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--split", default="multi-10-po")
    ap.add_argument("--seed", type=int, default=4600)
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--methods", nargs="+", default=["dsg-cql", "dsg-cql-beam", "hp"])
    ap.add_argument("--checkpoint", default=None, help="DSG-CQL weights (default: the shipped ones)")
    ap.add_argument("--compare-checkpoint", default=None, help="also run every dsg-cql* method with these weights")
    ap.add_argument("--full", action="store_true", help="every object known from the start")
    ap.add_argument("--oracle-time-limit-s", type=float, default=2.0)
    args = ap.parse_args()
    planners = {m: make_planner(m, checkpoint=args.checkpoint) for m in args.methods}
    if args.compare_checkpoint:  # the same instances with other weights, side by side
        planners.update({f"{m}[compare]": make_planner(m, checkpoint=args.compare_checkpoint)
                         for m in args.methods if m.startswith("dsg-cql")})
    ratios = {m: [] for m in planners}
    think = {m: [0.0, 0] for m in planners}
    print(f"split={args.split} seed={args.seed} episodes={args.episodes} "
          f"observability={'full' if args.full else 'as generated'}")
    for i in range(args.episodes):
        spec = generate_episode(args.split, args.seed, i)
        sol = oracle_solution(episode_mdp(spec, args.full), args.oracle_time_limit_s)
        line = [f"#{i:<3d} oracle {sol.ttl_m:7.1f}"]
        for m, p in planners.items():
            t0 = time.perf_counter()
            r = run_episode(episode_mdp(spec, args.full), p, seed=i)
            think[m][0] += r["planning_s"]
            think[m][1] += r["decisions"]
            ratios[m].append(r["ttl_m"] / sol.ttl_m if r["success"] else np.nan)
            line.append(f"{m} {r['ttl_m']:7.1f}{'' if r['success'] else ' (failed)'} ({time.perf_counter() - t0:.1f} s)")
        print("  ".join(line), flush=True)
    for m in planners:
        v = np.array(ratios[m])
        print(f"{m:<14} TTL/oracle mean {np.nanmean(v):.3f} (median {np.nanmedian(v):.3f}, max {np.nanmax(v):.3f}); "
              f"failed {int(np.isnan(v).sum())}; {1000 * think[m][0] / max(think[m][1], 1):.1f} ms/decision")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
