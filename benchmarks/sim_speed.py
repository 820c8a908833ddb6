"""Reset and per-step time of MoPOR-Rearrange-v1 on the CPU (rgb+depth+segmentation).

A 4-room apartment with 40 objects; prints gym.make time, reset time with and without
reconfiguration, and the mean time of an env.step (with its observation) at 128x128 and
256x256. Issue target: <= 10 ms per step at 128x128 on one CPU core.

    .venv/bin/python benchmarks/sim_speed.py [--steps 200]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mopor_maniskill.tasks  # noqa: F401  (registers the env)
import numpy as np
import torch

from mopor_maniskill.core.default_episode import default_episode


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    spec = default_episode(0, n_rooms=4, n_objects=40)
    print(f"episode: {len(spec.layout.rooms)} rooms, {len(spec.receptacles)} receptacles, {len(spec.objects)} objects")
    for size in (128, 256):
        t = time.perf_counter()
        env = gym.make("MoPOR-Rearrange-v1", episode=spec.to_dict(), obs_mode="rgb+depth+segmentation",
                       camera_width=size, camera_height=size)
        t_make = time.perf_counter() - t
        t = time.perf_counter()
        env.reset(seed=0, options={"reconfigure": True})
        t_reconf = time.perf_counter() - t
        t = time.perf_counter()
        for _ in range(5):
            env.reset(seed=0)
        t_reset = (time.perf_counter() - t) / 5
        zero = np.zeros(3, dtype=np.float32)
        for _ in range(10):
            env.step(zero)
        t = time.perf_counter()
        for _ in range(a.steps):
            env.step(zero)
        t_step = (time.perf_counter() - t) / a.steps
        print(f"{size}x{size}: make {t_make:.2f} s, reset+reconfigure {t_reconf:.3f} s, reset {t_reset:.3f} s, "
              f"step {t_step * 1000:.2f} ms (threads={a.threads})")
        env.close()


if __name__ == "__main__":
    main()
