"""Wall seconds of one ``ours`` episode, split into perception, planning and skills.

Runs method ``ours`` (rgbd perception, UODM, CEM buffers, DSG-CQL) on benchmark episodes in
this process with one torch thread, and prints per episode: wall seconds, the goal-state
exploration share, and the perception / planning / skills split the runner measures
(perception: back-projection, fusion, boxes; planning: UODM scoring, collision resolution
with CEM buffers, the DSG and the Q-network; skills: everything else: motion, joint drives,
physics and rendering). Issue targets: multi-10 <= 60 s, multi-40 <= 5 min on one core.

    .venv/bin/python benchmarks/episode_speed.py [--splits multi-10-po multi-40-po] [--episodes 1] [--seed 7]

Measure on an otherwise idle machine: the figures are wall time, so other processes on the
same cores inflate them.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import torch

from mopor_maniskill.eval.task import EvalConfig, EvalTask, run_task

TARGET_S = {"multi-10": 60.0, "multi-40": 300.0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--splits", nargs="+", default=["multi-10-po", "multi-40-po"])
    ap.add_argument("--episodes", type=int, default=1, help="episodes per split")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--method", default="ours")
    ap.add_argument("--camera", type=int, default=128)
    a = ap.parse_args()
    torch.set_num_threads(1)
    print(f"method={a.method} seed={a.seed} camera={a.camera} torch_threads=1 (one core)")
    print(f"{'episode':24s} {'ok':>3s} {'wall_s':>7s} {'explore_m':>9s} {'percep_s':>8s} {'plan_s':>7s} "
          f"{'skills_s':>8s} {'steps':>5s}  target")
    for split in a.splits:
        walls = []
        for i in range(a.episodes):
            t = time.perf_counter()
            row = run_task(EvalTask(split, a.seed, i, a.method, EvalConfig(camera=a.camera)))
            wall = time.perf_counter() - t  # includes env build and episode generation
            walls.append(wall)
            tgt = next((v for k, v in TARGET_S.items() if split.startswith(k + "-")), None)
            verdict = "" if tgt is None else f"<= {tgt:.0f} s: {'met' if wall <= tgt else 'MISSED'}"
            print(f"{row.episode_id:24s} {'y' if row.success else 'n':>3s} {wall:7.1f} {row.exploration_m:9.1f} "
                  f"{row.perception_s:8.1f} {row.planning_s:7.1f} {row.skills_s:8.1f} {row.n_steps:5d}  {verdict}")
            if row.error:
                print(f"    error: {row.error[:200]}")
        print(f"{split}: mean wall {sum(walls) / len(walls):.1f} s over {len(walls)} episode(s)")


if __name__ == "__main__":
    main()
