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

import json
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import mopor_maniskill.tasks  # noqa: F401  (registers the env)
from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.core.asset_tiers import AssetTierError
from mopor_maniskill.core.default_episode import default_episode
from mopor_maniskill.core.subcommands import run_subcommand
from mopor_maniskill.perception import PerceptionConfig, compare_entries
from mopor_maniskill.skills.explore import explore
from mopor_maniskill.skills.primitives import Perceiver, SkillContext
from mopor_maniskill.skills.tidy import scripted_tidy
from mopor_maniskill.tasks.assets.real import MissingRealAssetsError
from mopor_maniskill.tasks.envs.env_kwargs import require_asset_tier

USAGE = ("usage: mopor skills check [--split S] [--episodes N] [--seed S] [--asset-tier T] ...\n"
         "       mopor skills perception [--split S] [--episodes N] [--seed S] [--miss-rate P] [--asset-tier T] ...\n"
         "       mopor skills recall [--splits S ...] [--episodes N] [--seed S] [--method M] [--workers W]"
         " [--asset-tier T] --out DIR\n"
         "subcommands: check (scripted tidy), perception (goal-state exploration: rgbd against gt),\n"
         "             recall (goal-state exploration: which objects a method's perception finds, by size and place)")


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
    asset_tier: str = "primitive"
    """'primitive' or 'real' (Sweet Home 3D furniture and YCB scans as visuals; ASSETS.md)."""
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
                           control_mode="pd_base_pos", camera_width=args.camera, camera_height=args.camera,
                           asset_tier=args.asset_tier)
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
    asset_tier: str = "primitive"
    """'primitive' or 'real' (Sweet Home 3D furniture and YCB scans as visuals; ASSETS.md)."""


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
                           control_mode="pd_base_pos", camera_width=args.camera, camera_height=args.camera,
                           asset_tier=args.asset_tier)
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


@dataclass(frozen=True)
class RecallArgs:
    """Goal-state exploration of benchmark episodes as a method's runner does it; writes one row
    per object (found or not, by size and by where it sits) to ``OUT/objects.csv``, one per
    episode to ``OUT/episodes.csv``, and prints the recall tables."""

    out: Path
    """Output folder (created); with ``--resume`` the episodes already in it are skipped."""
    splits: tuple[str, ...] = ("multi-10-po",)
    """Benchmark splits."""
    episodes: int = 10
    """Episodes per split (indices 0 .. episodes-1)."""
    seed: int = 0
    """Base seed of the generator."""
    method: str = "ours"
    """Method whose exploration and perception settings are used (``mopor eval methods``)."""
    workers: int = 1
    """Worker processes (one env each)."""
    camera: int = 128
    """Egocentric camera width and height (pixels)."""
    asset_tier: str = "primitive"
    """'primitive' or 'real' (Sweet Home 3D furniture and YCB scans as visuals; ASSETS.md)."""
    resume: bool = False
    """Keep the rows already in ``out`` and run only the missing episodes."""


def _recall_task(job):
    """One episode of ``mopor skills recall`` (a worker process): (EpisodeRecall, rows) or an error."""
    split, seed, index, method, camera, asset_tier = job
    from mopor_maniskill.eval.config import EvalConfig
    from mopor_maniskill.eval.episode_task import make_env
    from mopor_maniskill.eval.exploration_recall import explore_episode

    torch.set_num_threads(1)
    try:
        spec = generate_episode(split, seed, index)
    except Exception as exc:  # noqa: BLE001  (a split the generator cannot fill: reported, the rest run)
        return split, index, None, f"generator failed: {exc}"
    config = EvalConfig(camera=camera, asset_tier=asset_tier)
    env = make_env(spec, config)
    try:
        return split, index, explore_episode(env, spec, method, seed, index, config), ""
    finally:
        env.close()


def recall(args: RecallArgs) -> int:
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    from mopor_maniskill.eval.exploration_recall import (
        EpisodeRecall,
        ObjectRecall,
        read_rows,
        recall_table,
        write_rows,
    )
    from mopor_maniskill.eval.methods import get_method

    get_method(args.method)  # an unknown method fails here, before any episode runs
    out = Path(args.out)
    ep_csv, obj_csv, settings_json = out / "episodes.csv", out / "objects.csv", out / "settings.json"
    settings = {"seed": args.seed, "method": args.method, "camera": args.camera, "asset_tier": args.asset_tier}
    if args.resume and settings_json.exists():
        kept = json.loads(settings_json.read_text())
        differ = [f"--{k.replace('_', '-')} {kept[k]} (this run: {v})" for k, v in settings.items()
                  if k in kept and kept[k] != v]
        if differ:
            print(f"mopor skills recall: --resume: {out} holds rows made with other settings: "
                  f"{'; '.join(differ)}", file=sys.stderr)
            return 2
    out.mkdir(parents=True, exist_ok=True)
    if not args.resume:
        for f in (ep_csv, obj_csv):
            f.unlink(missing_ok=True)
    settings_json.write_text(json.dumps(settings, indent=1) + "\n")
    done = {(e.split, e.index) for e in read_rows(ep_csv, EpisodeRecall)} if ep_csv.exists() else set()
    jobs = [(s, args.seed, i, args.method, args.camera, args.asset_tier)
            for s in args.splits for i in range(args.episodes) if (s, i) not in done]
    t0 = time.perf_counter()
    failed = 0

    def record(result):
        nonlocal failed
        split, index, value, err = result
        if value is None:
            failed += 1
            print(f"{split} {index}: {err}")
            return
        ep, rows = value
        write_rows(ep_csv, [ep])
        write_rows(obj_csv, rows)
        print(f"{split} {index}: found {ep.n_found}/{ep.n_objects}, {ep.exploration_m:.1f} m, {ep.n_views} views, "
              f"{ep.seconds:.1f} s" + (f"; missed {ep.missed}" if ep.missed else ""), flush=True)

    if args.workers <= 1:
        for job in jobs:
            record(_recall_task(job))
    else:
        with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
            for result in pool.map(_recall_task, jobs):
                record(result)
    if not ep_csv.exists():
        print("no episode could be run", file=sys.stderr)
        return 1
    print(f"{len(jobs) - failed} episodes explored in {time.perf_counter() - t0:.0f} s ({failed} not generated)")
    print(recall_table(read_rows(obj_csv, ObjectRecall), read_rows(ep_csv, EpisodeRecall)))
    return 0


def _tier_checked(run):
    """``run`` after the asset tier's check: before the first episode, since every one of them
    would fail the same way."""
    def checked(args) -> int:
        require_asset_tier(args.asset_tier)
        return run(args)
    return checked


_SUBCOMMANDS = {"check": (CheckArgs, _tier_checked(check)), "perception": (PerceptionArgs, _tier_checked(perception)),
                "recall": (RecallArgs, _tier_checked(recall))}


def main(argv: list[str]) -> int:
    return run_subcommand("mopor skills", USAGE, _SUBCOMMANDS, argv,
                          errors={(AssetTierError, MissingRealAssetsError): 2})
