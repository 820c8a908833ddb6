"""Planner decision time at N = 40 objects on one CPU core (target: <= 20 ms per decision).

Prints, per planner, the mean and 95th percentile of milliseconds per decision over whole
episodes on seeded fully observed and partially observed random instances (graph building and
the network's forward pass included; the beam planner's time is amortised over its plan).

    .venv/bin/python benchmarks/planner_speed.py [--episodes 5] [--objects 40]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from mopor_maniskill.policies.planner.generator import FULL, PARTIAL, random_mdp
from mopor_maniskill.policies.planner.registry import make_planner


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=5)
    ap.add_argument("--objects", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    torch.set_num_threads(1)
    for setting, cfg in (("full", FULL), ("partial", PARTIAL)):
        for name in ("dsg-cql", "dsg-cql-beam", "hp", "nearest"):
            planner = make_planner(name)
            times = []
            for e in range(args.episodes):
                mdp = random_mdp(cfg, np.random.default_rng([args.seed, args.objects, e]), args.objects)
                state = mdp.reset()
                planner.reset(e)
                done = False
                while not done:
                    t0 = time.perf_counter()
                    action = planner.act(state)
                    times.append(time.perf_counter() - t0)
                    state, _, done, _ = mdp.step(action)
            ms = 1000 * np.array(times)
            print(f"{setting:<8} {name:<14} N={args.objects} decisions={len(ms):4d} "
                  f"ms/decision mean={ms.mean():6.2f} p95={np.percentile(ms, 95):6.2f} max={ms.max():6.2f}")


if __name__ == "__main__":
    main()
