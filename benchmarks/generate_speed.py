"""Seconds per generated episode for multi-10, multi-40 and large-100 (one core).

Issue targets: multi-40 <= 10 s, large-100 <= 60 s per episode.

    .venv/bin/python benchmarks/generate_speed.py [--episodes 5] [--splits multi-10-po multi-40-po large-100]
"""

from __future__ import annotations

import argparse
import statistics
import time

from mopor_maniskill.benchmark.generator import GenerationError, generate_episode


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=5)
    ap.add_argument("--seed", type=int, default=100)
    ap.add_argument("--splits", nargs="+", default=["multi-10-po", "multi-10-fo", "multi-40-po", "multi-40-fo", "large-100"])
    a = ap.parse_args()
    for split in a.splits:
        times, attempts, failed = [], [], 0
        for i in range(a.episodes):
            t = time.perf_counter()
            try:
                spec = generate_episode(split, a.seed, i)
            except GenerationError as exc:
                failed += 1
                print(f"  {split} #{i}: FAILED ({exc})")
                continue
            times.append(time.perf_counter() - t)
            attempts.append(int(spec.generator["attempt"]) + 1)
        if times:
            print(f"{split}: {statistics.mean(times):.2f} s/episode mean, {max(times):.2f} s max, "
                  f"{statistics.mean(attempts):.1f} attempts mean, {failed} failed of {a.episodes}")
        else:
            print(f"{split}: all {a.episodes} failed")


if __name__ == "__main__":
    main()
