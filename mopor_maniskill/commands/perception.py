"""``mopor perception``: the learned segmenter's data, training and evaluation.

- ``data``: render labelled frames (both phases, open and closed receptacles, the skills'
  kinds of viewpoint) of generated benchmark episodes into one ``.npz`` per episode;
- ``train``: train :class:`~mopor_maniskill.perception.segnet.SegNet` on such frames (``--data``,
  one folder or several, e.g. one per asset tier; from scratch or from ``--init`` weights; with
  ``--generate`` the data step runs first) and write the weights;
- ``eval``: per-category instance precision / recall, mean IoU and the frame time on held-out
  frames; a table on stdout and a CSV.

See docs/design.md, "Learned perception".
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from mopor_maniskill.core.output_paths import OutputPathError, atomic_write_text, check_output_dir
from mopor_maniskill.core.subcommands import run_subcommand

__all__ = ["DataArgs", "EvalArgs", "TrainArgs", "main", "make_data"]

DEFAULT_DATA = Path.home() / ".cache" / "mopor" / "perception"
"""Where frames go unless told otherwise (outside the repository: data is never committed)."""
TRAIN_SPLITS = ("multi-10-po", "multi-10-fo", "multi-20-po", "multi-20-fo", "multi-40-po", "multi-40-fo")
TRAIN_SEED = 7000
"""Generator seed of the training episodes: disjoint from every evaluation seed (small ones)."""
HELD_OUT_SEED = 8000
"""Generator seed of the held-out episodes of ``mopor perception eval``."""

USAGE = """usage: mopor perception <subcommand> [options]

subcommands:
  data   render labelled frames of generated episodes (npz, one per episode)
  train  train the segmenter (from scratch or warm; optionally generating its data first); write weights
  eval   per-category precision/recall and mean IoU on held-out frames; frame time on one core

Run 'mopor perception <subcommand> --help' for its options."""


@dataclass(frozen=True)
class DataArgs:
    """Render labelled frames of ``episodes`` generated episodes, cycling over ``splits``."""

    out: Path = DEFAULT_DATA / "train"
    """Output folder (one <split>_<seed>_<index>.npz per episode and index.json)."""
    episodes: int = 48
    """Number of episodes."""
    seed: int = TRAIN_SEED
    """Generator seed (episode i of split s is generate_episode(s, seed, i // len(splits)))."""
    splits: tuple[str, ...] = TRAIN_SPLITS
    """Benchmark splits to cycle over."""
    camera: int = 128
    """Camera width and height (pixels)."""
    asset_tier: str = "primitive"
    """'primitive' or 'real'."""
    per_receptacle: int = 1
    """Views of each receptacle per phase."""
    per_object: int = 2
    """Views of each object per phase."""
    random_views: int = 10
    """Random free poses per phase."""


def make_data(args: DataArgs) -> list[Path]:
    """Render the frames of ``args`` (skips episodes whose file exists); returns the files."""
    import gymnasium as gym
    import numpy as np
    import torch

    import mopor_maniskill.tasks  # noqa: F401  (registers MoPOR-Rearrange-v1)
    from mopor_maniskill.benchmark.generator import generate_episode
    from mopor_maniskill.skills.labelled_views import ViewPlan, episode_frames
    from mopor_maniskill.tasks.envs.env_kwargs import require_asset_tier

    require_asset_tier(args.asset_tier)  # before any file: an unknown tier or missing real sources
    torch.set_num_threads(1)
    check_output_dir(args.out)
    args.out.mkdir(parents=True, exist_ok=True)
    plan = ViewPlan(per_receptacle=args.per_receptacle, per_object=args.per_object, random_views=args.random_views)
    env, files, t0 = None, [], time.perf_counter()
    try:
        for i in range(args.episodes):
            split, index = args.splits[i % len(args.splits)], i // len(args.splits)
            path = args.out / f"{split}_{args.seed}_{index}.npz"
            files.append(path)
            if path.exists():
                continue
            spec = generate_episode(split, args.seed, index)
            if env is None:
                env = gym.make("MoPOR-Rearrange-v1", episode=spec.to_dict(), obs_mode="rgb+depth+segmentation",
                               control_mode="pd_base_pos", camera_width=args.camera, camera_height=args.camera,
                               asset_tier=args.asset_tier)
            env.reset(options={"episode": spec.to_dict()})
            frames = episode_frames(env, np.random.default_rng([args.seed, i]), plan)
            tmp = path.with_suffix(".tmp.npz")
            np.savez_compressed(tmp, **vars(frames))
            tmp.rename(path)
            print(f"[{i + 1}/{args.episodes}] {path.name}: {len(frames.phase)} frames "
                  f"({time.perf_counter() - t0:.0f} s)", flush=True)
    finally:
        if env is not None:
            env.close()
    atomic_write_text(args.out / "index.json", json.dumps(
        {"files": [p.name for p in files], "seed": args.seed, "splits": list(args.splits),
         "camera": args.camera, "asset_tier": args.asset_tier}, indent=1))
    return files


def _data(args: DataArgs) -> int:
    from mopor_maniskill.core.asset_tiers import AssetTierError
    from mopor_maniskill.tasks.assets.real import MissingRealAssetsError

    try:
        make_data(args)
    except (AssetTierError, MissingRealAssetsError) as exc:
        print(f"mopor perception data: {exc}", file=sys.stderr)
        return 2
    return 0


@dataclass(frozen=True)
class TrainArgs:
    """Train the segmenter on the frames in ``data`` (from scratch, or from ``init``) and write its weights."""

    data: tuple[Path, ...] = (DEFAULT_DATA / "train",)
    """Folders of training frames (``mopor perception data``), pooled: e.g. one per asset tier."""
    out: Path = Path("mopor_maniskill/perception/weights/segnet.pt")
    """Weights file to write."""
    generate: bool = False
    """Render the training frames first (``mopor perception data`` with its defaults, into ``data``)."""
    minutes: float = 40.0
    """Training time budget (wall clock, one core)."""
    batch: int = 12
    """Pixels per batch, in full 128 px frames (cut into ``crop`` px crops)."""
    crop: int = 64
    """Crop side (pixels); most crops are centred near an object."""
    lr: float = 3e-3
    """AdamW learning rate (cosine decay over the budget)."""
    width: int = 12
    """Channels of the first U-Net stage (doubling per stage)."""
    seed: int = 0
    """Seed of initialisation and batch order."""
    threads: int = 1
    """Torch threads."""
    init: Path | None = None
    """Weights to start from (warm start, e.g. the shipped ones); default: from scratch."""
    balance: Literal["frame", "dataset", "support"] = "frame"
    """How an object crop's category is drawn: 'frame' (among the frame's), 'dataset' (among
    all the data's, then a frame showing it: rare categories as often as common ones) or
    'support' (half as 'dataset', half by the receptacle the object stands on: objects on rarely
    seen supports as often as the others)."""
    kind_loss: float = 0.0
    """Weight of a second loss term over the kinds (background / object / receptacle), which
    prices an object read as the receptacle it stands on; 0: the class loss alone."""


def _train(args: TrainArgs) -> int:
    from mopor_maniskill.perception.segnet_train import TrainConfig, train

    if args.generate:
        for folder in args.data:
            make_data(DataArgs(out=folder))
    cfg = TrainConfig(minutes=args.minutes, batch=args.batch, crop=args.crop, lr=args.lr, width=args.width, seed=args.seed,
                      threads=args.threads, init=str(args.init) if args.init is not None else "", balance=args.balance,
                      kind_loss=args.kind_loss)
    train(args.data, args.out, cfg)
    return 0


@dataclass(frozen=True)
class EvalArgs:
    """Score the segmenter on held-out frames (render them first with ``mopor perception data
    --seed 8000 --out ...``)."""

    data: tuple[Path, ...] = (DEFAULT_DATA / "heldout128",)
    """Folders of held-out frames (one row block per folder, e.g. a 128 px and a 256 px set)."""
    weights: Path | None = None
    """Weights file (default: the shipped ones)."""
    out: Path = Path("results/perception_eval.csv")
    """CSV of per-category rows."""
    min_pixels: tuple[int, ...] = field(default_factory=lambda: (4, 20))
    """An instance counts (for recall) when visible with at least this many pixels (one block each)."""
    cover: float = 0.5
    """An instance is found when predicted pixels of its class cover this fraction of it."""
    frames: int = 0
    """Use at most this many frames per folder (0: all)."""
    min_confidence: tuple[float, ...] = (0.4,)
    """Pixels whose class has a lower softmax probability count as background (learned
    perception's PerceptionConfig.min_confidence); several values: one row block each."""


def _eval(args: EvalArgs) -> int:
    from mopor_maniskill.perception.segnet_eval import evaluate_folders

    evaluate_folders(args.data, args.weights, args.out, args.min_pixels, args.cover, args.frames,
                     args.min_confidence)
    return 0


SUBCOMMANDS = {"data": (DataArgs, _data), "train": (TrainArgs, _train), "eval": (EvalArgs, _eval)}


def main(argv: list[str] | None = None) -> int:
    return run_subcommand("mopor perception", USAGE, SUBCOMMANDS, sys.argv[1:] if argv is None else argv,
                          errors={(OutputPathError,): 2})

if __name__ == "__main__":
    raise SystemExit(main())
