"""``mopor generate``: write benchmark episodes of a named split as EpisodeSpec JSON files."""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import tyro

from mopor_maniskill.benchmark.generator import GENERATOR_VERSION, GenerationError, generate_episode
from mopor_maniskill.benchmark.splits import SplitConfig, get_split


@dataclass(frozen=True)
class GenerateArgs:
    """Generate ``count`` episodes of ``split``; same arguments give byte-identical files."""

    split: str
    """Split name (multi-10-po, multi-10-fo, ..., multi-40-fo, single-room-5, single-room-10, large-100)."""
    out: Path
    """Output folder: one <episode_id>.json per episode and index.json."""
    count: int = 20
    """Number of episodes."""
    seed: int = 0
    """Base seed; episode i is generated from (split, seed, i)."""
    objects: int | None = None
    """Override the split's object count (custom requests)."""
    visible: int | None = None
    """Override the number of objects visible in the first view."""
    po: int | None = None
    """Override the number of out-of-view (P.O.) objects."""
    fo: int | None = None
    """Override the number of objects inside closed receptacles (F.O.)."""
    swap_pairs: int | None = None
    """Override the number of swap pairs."""
    blocked: int | None = None
    """Override the number of blocked goals."""
    rooms: int | None = None
    """Override the number of rooms."""


def _split_of(a: GenerateArgs) -> SplitConfig:
    base = get_split(a.split)
    over = {k: v for k, v in {"n_objects": a.objects, "n_visible": a.visible, "n_po": a.po, "n_fo": a.fo,
                              "n_swap_pairs": a.swap_pairs, "n_blocked": a.blocked, "n_rooms": a.rooms}.items()
            if v is not None}
    if not over:
        return base
    return dataclasses.replace(base, name=f"{base.name}-custom", **over)


def main(argv: list[str]) -> int:
    a = tyro.cli(GenerateArgs, args=argv, prog="mopor generate")
    try:
        split = _split_of(a)
    except (KeyError, ValueError) as exc:
        print(f"mopor generate: {exc.args[0] if exc.args else exc}", file=sys.stderr)
        return 2
    episodes = []
    t0 = time.time()
    try:  # everything is generated before anything is written
        for i in range(a.count):
            episodes.append(generate_episode(split, a.seed, i))
            print(f"  {episodes[-1].episode_id}  ({time.time() - t0:.1f} s)", file=sys.stderr)
    except GenerationError as exc:
        print(f"mopor generate: {exc} (nothing written)", file=sys.stderr)
        return 1
    a.out.mkdir(parents=True, exist_ok=True)
    for e in episodes:
        (a.out / f"{e.episode_id}.json").write_text(e.to_json())
    index = {"split": split.name, "seed": a.seed, "count": a.count, "generator": GENERATOR_VERSION,
             "split_config": dataclasses.asdict(split),
             "episodes": [{"episode_id": e.episode_id, "file": f"{e.episode_id}.json",
                           "tags": dataclasses.asdict(e.tags)} for e in episodes]}
    (a.out / "index.json").write_text(json.dumps(index, indent=1) + "\n")
    print(f"wrote {len(episodes)} episodes of {split.name} to {a.out} in {time.time() - t0:.1f} s")
    return 0
