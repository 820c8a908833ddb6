"""``mopor skills check``: a scripted tidy of benchmark episodes with ground-truth positions.

Each episode is generated for ``--split`` (:func:`mopor_maniskill.benchmark.generator.generate_episode`),
its current state reset in ``MoPOR-Rearrange-v1``, and tidied by
:func:`mopor_maniskill.skills.tidy.scripted_tidy` (fixed order, containers opened as needed,
objects on a goal moved to a buffer first). Episodes the generator cannot build are reported
and replaced by ``default_episode(seed + index)`` only with ``--fallback-default``.

Prints per-skill success rates, the episode success rate and seconds per episode; the last line
is ``skills success=<rate> episode_success=<rate> s_per_episode=<s>``.
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
import tyro

import mopor_maniskill.tasks  # noqa: F401  (registers the env)
from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.core.default_episode import default_episode
from mopor_maniskill.perception import PerceptionConfig, compare_entries
from mopor_maniskill.skills.explore import explore
from mopor_maniskill.skills.primitives import Perceiver, SkillContext
from mopor_maniskill.skills.tidy import scripted_tidy

USAGE = ("usage: mopor skills check [--split S] [--episodes N] [--seed S] ...\n"
         "       mopor skills perception [--split S] [--episodes N] [--seed S] [--miss-rate P] ...\n"
         "subcommands: check (scripted tidy), perception (goal-state exploration: rgbd against gt)")


@dataclass(frozen=True)
class CheckArgs:
    """Scripted tidy of benchmark episodes; reports skill and episode success rates."""

    split: str = "multi-10-po"
    """Benchmark split to generate episodes from."""
    episodes: int = 20
    """Number of episodes (indices 0 .. episodes-1)."""
    seed: int = 0
    """Base seed of the generator."""
    fallback_default: bool = False
    """When the generator fails for an index, use default_episode(seed + index) instead (reported)."""
    camera: int = 128
    """Egocentric camera width and height (pixels)."""
    verbose: bool = False
    """Print every failed skill call."""


def check(args: CheckArgs) -> int:
    torch.set_num_threads(1)
    env = None
    calls, ok = Counter(), Counter()
    n_success, seconds, n_run, n_fallback, n_skipped = 0, [], 0, 0, 0
    by_source: dict[str, list[int]] = {"generator": [0, 0], "fallback": [0, 0]}
    for i in range(args.episodes):
        t0 = time.perf_counter()
        source = args.split
        try:
            spec = generate_episode(args.split, args.seed, i)
        except Exception as exc:  # noqa: BLE001  (the generator's GenerationError and contract errors)
            if not args.fallback_default:
                print(f"episode {i}: generator failed ({exc}); skipped")
                n_skipped += 1
                continue
            spec = default_episode(args.seed + i)
            source = f"default_episode({args.seed + i})"
            n_fallback += 1
            print(f"episode {i}: generator failed ({str(exc)[:120]}); using {source}")
        if env is None:
            env = gym.make("MoPOR-Rearrange-v1", episode=spec.to_dict(), obs_mode="rgb+depth+segmentation",
                           control_mode="pd_base_pos", camera_width=args.camera, camera_height=args.camera)
            env.reset()
        else:
            env.reset(options={"episode": spec.to_dict()})
        ctx = SkillContext(env)
        rep = scripted_tidy(ctx)
        dt = time.perf_counter() - t0
        n_run += 1
        seconds.append(dt)
        n_success += int(rep.success)
        tally = by_source["generator" if source == args.split else "fallback"]
        tally[0] += int(rep.success)
        tally[1] += 1
        for r in rep.results:
            calls[r.skill] += 1
            ok[r.skill] += int(r.success)
            if args.verbose and not r.success:
                print(f"  {r.skill}: {r.reason}")
        n_fail = sum(not r.success for r in rep.results)
        print(f"episode {i} [{source}]: success={rep.success} misplaced_left={rep.num_misplaced} "
              f"skills={len(rep.results)} failed={n_fail} traversal_m={rep.traversal_m:.1f} s={dt:.1f}", flush=True)
    if env is not None:
        env.close()
    if n_run == 0:
        print("no episode could be run", file=sys.stderr)
        return 1
    for name in sorted(calls):
        print(f"  {name:9s} {ok[name]}/{calls[name]} = {ok[name] / calls[name]:.3f}")
    total, good = sum(calls.values()), sum(ok.values())
    print(f"episodes run {n_run} (generator fallbacks {n_fallback}, skipped {n_skipped}); episode success "
          f"on {args.split} episodes {by_source['generator'][0]}/{by_source['generator'][1]}, "
          f"on default_episode fallbacks {by_source['fallback'][0]}/{by_source['fallback'][1]}")
    print(f"skills success={good / max(total, 1):.3f} episode_success={n_success / n_run:.3f} "
          f"s_per_episode={sum(seconds) / n_run:.1f}")
    return 0


@dataclass(frozen=True)
class PerceptionArgs:
    """Goal-state exploration of benchmark episodes with gt, rgbd and noisy-rgbd perception at once;
    prints rgbd-against-gt errors (mean centroid error, box IoU, missed objects)."""

    split: str = "multi-10-po"
    """Benchmark split to generate episodes from."""
    episodes: int = 3
    """Number of episodes (indices 0 .. episodes-1)."""
    seed: int = 0
    """Base seed of the generator."""
    fallback_default: bool = False
    """When the generator fails for an index, use default_episode(seed + index) instead (reported)."""
    miss_rate: float = 0.2
    """Detector miss rate of the noisy rgbd pipeline (per instance and view)."""
    confusion_rate: float = 0.1
    """Label confusion rate of the noisy rgbd pipeline (per instance and view)."""
    camera: int = 128
    """Egocentric camera width and height (pixels)."""


def perception(args: PerceptionArgs) -> int:
    torch.set_num_threads(1)
    env = None
    rows = {"rgbd": [], "rgbd_noisy": []}
    gt_recall = []
    for i in range(args.episodes):
        try:
            spec = generate_episode(args.split, args.seed, i)
            source = args.split
        except Exception as exc:  # noqa: BLE001  (as in skills check: a failed episode is reported, the rest run)
            if not args.fallback_default:
                print(f"episode {i}: generator failed ({exc}); skipped")
                continue
            spec = default_episode(args.seed + i)
            source = f"default_episode({args.seed + i})"
        if env is None:
            env = gym.make("MoPOR-Rearrange-v1", episode=spec.to_dict(), obs_mode="rgb+depth+segmentation",
                           control_mode="pd_base_pos", camera_width=args.camera, camera_height=args.camera)
        env.reset(options={"episode": spec.to_dict(), "phase": "goal"})
        gt = Perceiver(PerceptionConfig(mode="gt"), spec)
        pipes = {"rgbd": Perceiver(PerceptionConfig(mode="rgbd", seed=i), spec),
                 "rgbd_noisy": Perceiver(PerceptionConfig(mode="rgbd", miss_rate=args.miss_rate,
                                                          confusion_rate=args.confusion_rate, seed=i), spec)}
        rep = explore(SkillContext(env, perceivers=[gt, *pipes.values()]))
        ref = gt.memory.objects()
        gt_recall.append(len(ref) / len(spec.objects))
        print(f"episode {i} [{source}]: explored {rep.traversal_m:.1f} m, {rep.n_views} views, "
              f"{rep.seconds:.1f} s, failed skills {rep.n_failed}; gt found {len(ref)}/{len(spec.objects)}")
        for name, p in pipes.items():
            err = compare_entries(p.memory.objects(), ref)
            rows[name].append(err)
            print(f"  {name:10s} {err.summary()}")
    if env is not None:
        env.close()
    if not gt_recall:
        print("no episode could be run", file=sys.stderr)
        return 1
    for name, errs in rows.items():
        n_ref = sum(e.n_reference for e in errs)
        found = sum(e.n_found for e in errs)
        cen = float(np.nansum([e.mean_centroid_error_m * e.n_found for e in errs]) / max(found, 1))
        iou = float(np.nansum([e.mean_box_iou * e.n_found for e in errs]) / max(found, 1))
        wrong = sum(len(e.wrong_labels) for e in errs)
        print(f"perception {name} recall={found / max(n_ref, 1):.3f} missed={n_ref - found} "
              f"mean_centroid_error_m={cen:.3f} mean_box_iou={iou:.3f} wrong_labels={wrong} "
              f"gt_recall={float(np.mean(gt_recall)):.3f}")
    return 0


def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print(USAGE)
        return 0
    if argv[0] == "check":
        return check(tyro.cli(CheckArgs, args=argv[1:], prog="mopor skills check"))
    if argv[0] == "perception":
        return perception(tyro.cli(PerceptionArgs, args=argv[1:], prog="mopor skills perception"))
    print(f"mopor skills: unknown subcommand {argv[0]!r}\n{USAGE}", file=sys.stderr)
    return 2
