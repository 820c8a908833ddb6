"""``mopor demo``: the main job. Generate a benchmark episode, run a method on it, write everything.

A multi-10 episode (10 objects in a 4-room apartment, 4 of them out of the first view, two swap
pairs and a blocked goal) is generated, and ``ours`` (rgbd perception, UODM search, CEM buffers,
DSG-CQL) runs Algorithm 1 on it in ManiSkill: explore the tidy goal state, look at the shuffled
one, then plan and act until every object is back. Writes to ``--out`` (default
``outputs/demo``):

- ``episodes.csv`` (the columns of ``mopor eval``), ``summary.md`` / ``summary.csv`` (Table-1
  layout), ``ttl_vs_objects.png``, ``run.json``: the evaluation files of a one-episode run;
- ``agent_path.png``: the agent's path over the map, step by step, with every object's start and
  goal; ``steps.csv``: what each high-level step did;
- ``<episode>_<method>_ego.mp4``: the agent's egocentric view of the rearrangement (and with
  ``--topdown-every N`` a top-down time-lapse ``..._topdown.mp4``);
- ``topdown_map.png`` (labelled map, goal and current state), ``topdown_render.png`` /
  ``topdown_render_end.png`` (the rendered apartment before and after), ``ego_rgb.png``,
  ``ego_depth.png``, ``ego_segmentation.png`` (the first egocentric view), ``episode.json``
  (the EpisodeSpec) and ``demo.json`` (what was written, the metrics, each step with its path,
  the wall time).
"""

from __future__ import annotations

import csv
import json
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import torch
import tyro

from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.benchmark.splits import SPLITS, get_split
from mopor_maniskill.core.output_paths import OutputPathError, check_output_dir
from mopor_maniskill.eval.driver import finalize
from mopor_maniskill.eval.episode_task import episode_row, make_env
from mopor_maniskill.eval.methods import MethodError, get_method
from mopor_maniskill.eval.results import ResultsWriter
from mopor_maniskill.eval.runner import EpisodeRunner
from mopor_maniskill.eval.searchers import make_searcher
from mopor_maniskill.eval.summary import git_sha, now
from mopor_maniskill.eval.task import EvalConfig, EvalTask, config_hash
from mopor_maniskill.notebook_helpers import camera_images
from mopor_maniskill.tasks.assets.real import MissingRealAssetsError
from mopor_maniskill.tasks.envs.env_kwargs import ASSET_TIERS, require_asset_tier
from mopor_maniskill.viz import color_segmentation, colorize_depth, save_steps, save_topdown

__all__ = ["DemoArgs", "DemoArgsError", "check_demo_args", "main", "run_demo"]

EVAL_FILES = ("episodes.csv", "summary.csv", "summary.md", "ttl_vs_objects.png", "run.json")


@dataclass(frozen=True)
class DemoArgs:
    """Generate a benchmark episode, run a method on it and write the CSV, plots and mp4."""

    out: Path = Path("outputs/demo")
    """Output folder (the demo's own files in it are replaced)."""
    split: str = "multi-10-po"
    """Benchmark split of the episode (see `mopor generate --help`)."""
    seed: int = 0
    """Generator seed."""
    index: int = 0
    """Episode index in the split for this seed: the episode of that `mopor eval` row."""
    method: str = "ours"
    """Method to run (see `mopor eval methods`)."""
    camera: int = 128
    """Egocentric camera width and height in pixels."""
    asset_tier: str = "primitive"
    """'primitive' (procedural geometry) or 'real' (Sweet Home 3D + YCB meshes)."""
    video: bool = True
    """Write the egocentric mp4 (and the rendered top-down pictures)."""
    topdown_every: int = 0
    """Also film a top-down time-lapse, one rendered frame every this many control steps (0: none)."""


def _write_steps(steps, path: Path) -> str:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["step", "kind", "object_id", "target", "success", "traversal_m", "found", "searched_empty",
                    "reason"])
        for s in steps:
            w.writerow([s.index + 1, s.kind, s.object_id, s.target, s.success, round(s.traversal_m, 3),
                        " ".join(s.found), " ".join(s.searched_empty), s.reason])
    return str(path)


class DemoArgsError(ValueError):
    """An option of ``mopor demo`` that cannot run; ``option`` names it (key on that)."""

    def __init__(self, option: str, value, allowed: str):
        self.option = option
        self.value = value
        super().__init__(f"--{option.replace('_', '-')} {value!r} is not allowed: {allowed}")


def check_demo_args(args: DemoArgs) -> None:
    """Refuse a demo that would fail part-way, before anything is written: raises
    :class:`DemoArgsError` naming the option, or
    :class:`~mopor_maniskill.core.output_paths.OutputPathError` for ``--out``."""
    try:
        get_split(args.split)
    except KeyError:
        raise DemoArgsError("split", args.split, f"one of {', '.join(SPLITS)}") from None
    try:
        make_searcher(get_method(args.method).search)
    except MethodError as exc:
        raise DemoArgsError("method", args.method, f"{exc}") from None
    for option, least in (("seed", 0), ("index", 0), ("camera", 1), ("topdown_every", 0)):
        value = getattr(args, option)
        if value < least:
            raise DemoArgsError(option, value, f"it must be >= {least}")
    if args.asset_tier not in ASSET_TIERS:
        raise DemoArgsError("asset_tier", args.asset_tier, f"one of {', '.join(ASSET_TIERS)}")
    try:
        require_asset_tier(args.asset_tier)
    except MissingRealAssetsError as exc:
        raise DemoArgsError("asset_tier", args.asset_tier, str(exc)) from None
    check_output_dir(args.out, "--out")


def run_demo(args: DemoArgs, log=print) -> dict:
    """Run the demo; returns the summary also written to ``demo.json``. Bad options fail before
    anything is written (:func:`check_demo_args`)."""
    t0 = time.perf_counter()
    started = now()
    check_demo_args(args)
    config = EvalConfig(camera=args.camera, asset_tier=args.asset_tier)
    # as in an eval worker: one torch thread (the per-step image conversions of a CPU simulator
    # are many times slower with several threads on a busy machine)
    torch.set_num_threads(max(1, config.torch_threads))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in EVAL_FILES:  # a fresh one-episode run each time
        (out / name).unlink(missing_ok=True)
    written: dict[str, str] = {}

    log(f"[demo] generating {args.split} episode {args.index} of seed {args.seed}")
    spec = generate_episode(args.split, args.seed, args.index)
    (out / "episode.json").write_text(spec.to_json())
    written["episode"] = str(out / "episode.json")
    written["topdown_map"] = save_topdown(spec, out / "topdown_map.png", phase="both")

    task = EvalTask(args.split, args.seed, args.index, args.method, config, git_sha=git_sha())
    env = make_env(spec, config, video=args.video)
    try:
        if args.video:
            env.topdown_every = int(args.topdown_every)
        obs, _ = env.reset(options={"phase": "current"})
        imgs = camera_images(obs)
        for key, img in (("ego_rgb", imgs["rgb"]), ("ego_depth", colorize_depth(imgs["depth_m"])),
                         ("ego_segmentation", color_segmentation(imgs["segmentation"]))):
            imageio.imwrite(out / f"{key}.png", img)
            written[key] = str(out / f"{key}.png")
        if env.unwrapped.render_mode == "rgb_array":
            imageio.imwrite(out / "topdown_render.png", env.render()[0].cpu().numpy())
            written["topdown_render"] = str(out / "topdown_render.png")

        log(f"[demo] running {args.method!r} on {spec.episode_id}: explore the goal state, then rearrange")
        runner = EpisodeRunner(env, args.method, config, seed=task.seed * 1000 + task.index)
        outcome = runner.run()
        if env.unwrapped.render_mode == "rgb_array":
            imageio.imwrite(out / "topdown_render_end.png", env.render()[0].cpu().numpy())
            written["topdown_render_end"] = str(out / "topdown_render_end.png")
        if args.video:
            for p in env.write(out, f"{spec.episode_id}_{args.method}"):
                written["ego_video" if p.name.endswith("_ego.mp4") else "topdown_video"] = str(p)
    finally:
        env.close()

    row = episode_row(task, spec, outcome, time.perf_counter() - t0)  # same row as `mopor eval`
    with ResultsWriter(out / "episodes.csv") as w:
        w.write(row)
    run_config = {"methods": [args.method], "splits": [args.split], "episodes": 1, "seed": args.seed,
                  "workers": 0, "backend": "demo", "eval_config": config.to_dict(),
                  "config_hash": config_hash(config), "git_sha": task.git_sha, "n_tasks": 1}
    finalize(out, (args.method,), run_config, argv=None, started=started)
    for name in EVAL_FILES:
        if (out / name).exists():
            written[name.replace(".", "_")] = str(out / name)
    written["agent_path"] = save_steps(spec, outcome.steps, out / "agent_path.png",
                                       title=f"{spec.episode_id}: {args.method}, {outcome.n_steps} steps, "
                                             f"{outcome.traversal_m:.1f} m, success={outcome.success}")
    written["steps"] = _write_steps(outcome.steps, out / "steps.csv")

    summary = {
        "episode_id": spec.episode_id, "split": args.split, "method": args.method,
        "rooms": len(spec.layout.rooms), "receptacles": len(spec.receptacles),
        "articulated": sum(r.articulated for r in spec.receptacles), "objects": len(spec.objects),
        "tags": {k: int(v) for k, v in asdict(spec.tags).items()},
        "success": bool(outcome.success), "num_misplaced": int(outcome.num_misplaced),
        "n_steps": outcome.n_steps, "n_search_attempts": outcome.n_search_attempts,
        "srn": _num(row.srn), "eod": _num(row.eod), "ttl_m": _num(row.ttl_m),
        "traversal_m": round(outcome.traversal_m, 3), "exploration_m": round(outcome.exploration_m, 3),
        "error": outcome.error, "wall_s": round(time.perf_counter() - t0, 1), "files": written,
        "steps": [{"step": st.index + 1, "kind": st.kind, "object_id": st.object_id, "target": st.target,
                   "success": st.success, "traversal_m": round(st.traversal_m, 3), "path": [list(p) for p in st.path]}
                  for st in outcome.steps],
    }
    written["demo"] = str(out / "demo.json")
    (out / "demo.json").write_text(json.dumps(summary, indent=1))
    return summary


def _num(x: float) -> float | None:
    return None if x is None or not np.isfinite(x) else round(float(x), 4)


def main(argv: list[str]) -> int:
    args = tyro.cli(DemoArgs, args=argv, prog="mopor demo")
    try:
        check_demo_args(args)
    except (DemoArgsError, OutputPathError) as exc:
        print(f"mopor demo: {exc}", file=sys.stderr)
        return 2
    s = run_demo(args)
    print(f"demo: {s['episode_id']} ({s['rooms']} rooms, {s['receptacles']} receptacles, {s['objects']} objects: "
          f"{s['tags']['n_visible']} visible, {s['tags']['n_po']} P.O., {s['tags']['n_fo']} F.O., "
          f"{s['tags']['n_swap_pairs']} swap pairs)")
    print(f"      {s['method']}: success={s['success']}, {s['n_steps']} steps ({s['n_search_attempts']} searches), "
          f"SRN={s['srn']}, EOD={s['eod']}, TTL={s['ttl_m']} m; explored {s['exploration_m']:.1f} m first; "
          f"{s['wall_s']:.0f} s" + (f"; {s['error']}" if s["error"] else ""))
    print(f"files in {Path(args.out)}/:")
    for k, v in s["files"].items():
        print(f"  {k:20s} {v}")
    return 0
