"""``mopor eval``: headless evaluation of methods on benchmark splits → metric CSVs and Table 1.

    mopor eval --methods ours ours-gt ours-rs ours-ge ours-hp ours-prior oracle --split multi-10-po \\
        --episodes 20 --seed 0 --workers 2 --out DIR
    mopor eval merge DIR_A DIR_B ... --out DIR
    mopor eval summarize DIR

Writes ``DIR/episodes.csv`` (one row per episode and method, flushed as each finishes),
``DIR/summary.csv``, ``DIR/summary.md`` (the paper's Table 1 layout), ``DIR/ttl_vs_objects.png``
and ``DIR/run.json``. ``--resume`` skips finished rows; ``--shard i/n`` runs one part of the
task list (merge the parts with ``mopor eval merge``); ``--backend ray`` runs one Ray task per
(episode, method).

Exit status: 0 done; 2 the run could not start (a bad argument, an unusable --out, a resume with
other settings: one line on stderr, nothing written); 1 the run started but its results cannot be
trusted (writing them failed, or every row of this run failed for an internal error: crash,
env_failed, worker_failed); the rows finished are in episodes.csv.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import tyro

from mopor_maniskill.eval.driver import EvalRun, EvalRunError, EvalRunFailed, finalize, run_eval
from mopor_maniskill.eval.merge import merge_runs
from mopor_maniskill.eval.methods import get_method, method_names
from mopor_maniskill.eval.shards import parse_shard
from mopor_maniskill.eval.summary import summarize
from mopor_maniskill.eval.task import EvalConfig

DEFAULT_METHODS = ("ours", "ours-gt", "ours-rs", "ours-ge", "ours-hp", "ours-prior", "oracle")


@dataclass(frozen=True)
class EvalArgs:
    """Evaluate methods on benchmark episodes; writes episodes.csv, summary.csv/.md, a plot, run.json."""

    out: Path
    """Output folder."""
    methods: tuple[str, ...] = DEFAULT_METHODS
    """Methods to run (see `mopor eval methods`)."""
    split: tuple[str, ...] = ("multi-10-po",)
    """Benchmark split(s)."""
    episodes: int = 20
    """Episodes per split (indices 0 .. episodes-1)."""
    seed: int = 0
    """Base seed of the episode generator."""
    workers: int = 1
    """Parallel worker processes (each simulates and renders on its own CPU); 0: run the tasks
    in this process, one after another (for a debugger: no crash isolation, no retries)."""
    backend: str = "local"
    """'local' (processes on this machine) or 'ray' (pip install -e .[ray])."""
    address: str | None = None
    """Ray cluster address (e.g. 'auto'); default: a local Ray runtime with --workers CPUs."""
    resume: bool = False
    """Continue a run in --out: skip every (episode, method) already in episodes.csv. The
    settings that change a row's numbers (--seed, --camera, --asset-tier, --navigation, --maps, --miss-rate,
    --confusion-rate) must be the run's own; methods, splits and episodes may be added."""
    shard: str = "0/1"
    """Run part i of n of the task list ('i/n', 0-based); merge parts with `mopor eval merge`."""
    video: bool = False
    """Also write egocentric and top-down mp4s per episode and method under OUT/videos."""
    camera: int = 128
    """Egocentric camera width and height (pixels)."""
    asset_tier: str = EvalConfig.asset_tier
    """'primitive' (boxes and cylinders) or 'real' (Sweet Home 3D furniture and YCB scans as
    visuals, the same collision boxes; see ASSETS.md)."""
    navigation: str = EvalConfig.navigation
    """How the skills move the base: 'physical' or 'kinematic' (docs/design.md, "Simulation cost")."""
    maps: str = EvalConfig.maps
    """Where the agent's maps come from: 'privileged' (the episode spec) or 'perceived' (its own
    depth and perceived receptacle boxes; docs/design.md, "Agent side and skills")."""
    miss_rate: float = 0.0
    """rgbd perception: per-frame detection miss rate."""
    confusion_rate: float = 0.0
    """rgbd perception: per-frame label confusion rate."""
    max_retries: int = 1
    """Times a task whose worker died is run again before it is recorded as failed."""
    progress: bool = True
    """Show a progress bar on stderr."""


@dataclass(frozen=True)
class MergeArgs:
    """Join the episodes.csv of several runs (e.g. shards) and rewrite the summaries."""

    inputs: tyro.conf.Positional[tuple[Path, ...]]
    """Run folders (or episodes.csv files) to merge."""
    out: Path
    """Output folder."""


def _eval(argv: list[str]) -> int:

    args = tyro.cli(EvalArgs, args=argv, prog="mopor eval")
    try:
        shard = parse_shard(args.shard)
    except ValueError as exc:
        print(f"mopor eval: --shard: {exc}", file=sys.stderr)
        return 2
    cfg = EvalConfig(camera=args.camera, asset_tier=args.asset_tier, miss_rate=args.miss_rate, confusion_rate=args.confusion_rate,
                     navigation=args.navigation, maps=args.maps,
                     video_dir=str(args.out / "videos") if args.video else "")
    run = EvalRun(tuple(args.methods), tuple(args.split), args.episodes, args.seed, args.out, cfg,
                  workers=args.workers, backend=args.backend, address=args.address, resume=args.resume,
                  shard=shard, max_retries=args.max_retries, progress=args.progress)
    try:
        rows = run_eval(run, argv=["mopor", "eval", *argv])
    except (EvalRunError, ValueError, ImportError) as exc:  # nothing was written
        print(f"mopor eval: {exc}", file=sys.stderr)
        return 2
    except EvalRunFailed as exc:  # the rows finished are written
        print(f"mopor eval: {exc}", file=sys.stderr)
        return 1
    _print_summary(rows, args.methods, summarize)
    print(f"wrote {args.out}/episodes.csv, summary.csv, summary.md, ttl_vs_objects.png, run.json")
    return 0


def _print_summary(rows, methods, summarize) -> None:
    for rec in summarize(rows, methods):
        print("  " + "  ".join(f"{k}={_short(v)}" for k, v in rec.items()))


def _short(v) -> str:
    if isinstance(v, float):
        return "NC" if math.isnan(v) else f"{v:.3f}"
    return str(v)


def _merge(argv: list[str]) -> int:

    args = tyro.cli(MergeArgs, args=argv, prog="mopor eval merge")
    try:
        rows = merge_runs(list(args.inputs), args.out, argv=["mopor", "eval", "merge", *argv])
    except (ValueError, FileNotFoundError) as exc:
        print(f"mopor eval merge: {exc}", file=sys.stderr)
        return 2
    _print_summary(rows, None, summarize)
    print(f"merged {len(rows)} rows into {args.out}")
    return 0


def _summarize(argv: list[str]) -> int:

    if len(argv) != 1 or argv[0].startswith("-"):
        print("usage: mopor eval summarize DIR   (rewrite DIR's summaries from DIR/episodes.csv)", file=sys.stderr)
        return 2
    out = Path(argv[0])
    if not (out / "episodes.csv").exists():
        print(f"mopor eval summarize: {out / 'episodes.csv'} not found", file=sys.stderr)
        return 2
    _print_summary(finalize(out, argv=["mopor", "eval", "summarize", *argv]), None, summarize)
    return 0


def main(argv: list[str]) -> int:
    if argv and argv[0] == "merge":
        return _merge(argv[1:])
    if argv and argv[0] == "summarize":
        return _summarize(argv[1:])
    if argv and argv[0] == "methods":
        width = max(map(len, method_names()))
        for m in method_names():
            print(f"  {m:{width}s} {get_method(m).description}")
        return 0
    return _eval(argv)
