"""``mopor generate``: write benchmark episodes of a named split as EpisodeSpec JSON files."""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import tyro

from mopor_maniskill.benchmark.generator import (
    GENERATOR_VERSION,
    GenerationError,
    check_request,
    generate_episode,
)
from mopor_maniskill.benchmark.splits import SplitConfig, get_split
from mopor_maniskill.core.output_paths import atomic_write_text, check_output_dir


@dataclass(frozen=True)
class GenerateArgs:
    """Generate ``count`` episodes of ``split``; same arguments give byte-identical files."""

    split: str
    """Split name (multi-10-po, multi-10-fo, ..., multi-40-fo, single-room-5, single-room-10, large-100)."""
    out: Path
    """Output folder: one <episode_id>.json per episode and index.json (a folder, or a path that
    can become one)."""
    count: int = 20
    """Number of episodes (>= 1). Each is written as soon as it is made; index.json last."""
    seed: int = 0
    """Base seed (>= 0); episode i is generated from (split, seed, i)."""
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


_OVERRIDES = (("objects", "n_objects", 1), ("visible", "n_visible", 0), ("po", "n_po", 0), ("fo", "n_fo", 0),
              ("swap_pairs", "n_swap_pairs", 0), ("blocked", "n_blocked", 0), ("rooms", "n_rooms", 1))
"""(option, SplitConfig field, least value) of each count override."""


class GenerateArgsError(ValueError):
    """An option of ``mopor generate`` out of range; ``option`` names it (key on that)."""

    def __init__(self, option: str, value, allowed: str):
        self.option = option
        self.value = value
        super().__init__(f"--{option.replace('_', '-')} {value!r} is not allowed: {allowed}")


def _split_of(a: GenerateArgs) -> SplitConfig:
    base = get_split(a.split)
    over = {}
    for option, field_name, least in _OVERRIDES:
        v = getattr(a, option)
        if v is None:
            continue
        if v < least:
            raise GenerateArgsError(option, v, f"it must be >= {least}")
        over[field_name] = v
    if not over:
        return base
    return dataclasses.replace(base, name=f"{base.name}-custom", **over)


def check_args(a: GenerateArgs) -> SplitConfig:
    """The split to generate, once every option has been checked (nothing is written yet).
    Raises :class:`GenerateArgsError`, :class:`~mopor_maniskill.core.output_paths.OutputPathError`,
    ``KeyError`` (unknown split) or ``ValueError`` (inconsistent counts)."""
    if a.count < 1:
        raise GenerateArgsError("count", a.count, "it must be >= 1")
    if a.seed < 0:
        raise GenerateArgsError("seed", a.seed, "it must be >= 0")
    split = _split_of(a)
    check_output_dir(a.out, "--out")
    return split


def main(argv: list[str]) -> int:
    a = tyro.cli(GenerateArgs, args=argv, prog="mopor generate")
    try:
        split = check_args(a)
        check_request(split)  # counts no apartment of the split can hold: before any episode
    except GenerationError as exc:
        print(f"mopor generate: {exc} (nothing written)", file=sys.stderr)
        return 1
    except (KeyError, ValueError) as exc:  # GenerateArgsError, OutputPathError, an unknown split
        print(f"mopor generate: {exc.args[0] if isinstance(exc, KeyError) and exc.args else exc}", file=sys.stderr)
        return 2
    episodes = []
    t0 = time.time()
    try:
        for i in range(a.count):
            e = generate_episode(split, a.seed, i)
            if not episodes:  # the folder appears with its first episode; a stale index goes
                a.out.mkdir(parents=True, exist_ok=True)
                (a.out / "index.json").unlink(missing_ok=True)
            # each episode is on disk as soon as it is made: an interrupted run keeps them
            atomic_write_text(a.out / f"{e.episode_id}.json", e.to_json())
            episodes.append(e)
            print(f"  {e.episode_id}  ({time.time() - t0:.1f} s)", file=sys.stderr)
    except (GenerationError, KeyboardInterrupt) as exc:
        kept = (f"kept the {len(episodes)} episode(s) made in {a.out}, no index.json" if episodes
                else "nothing written")
        what = "interrupted" if isinstance(exc, KeyboardInterrupt) else str(exc)
        print(f"mopor generate: {what} ({kept})", file=sys.stderr)
        return 130 if isinstance(exc, KeyboardInterrupt) else 1
    index = {"split": split.name, "seed": a.seed, "count": a.count, "generator": GENERATOR_VERSION,
             "split_config": dataclasses.asdict(split),
             "episodes": [{"episode_id": e.episode_id, "file": f"{e.episode_id}.json",
                           "tags": dataclasses.asdict(e.tags)} for e in episodes]}
    atomic_write_text(a.out / "index.json", json.dumps(index, indent=1) + "\n")  # last: the run is whole
    print(f"wrote {len(episodes)} episodes of {split.name} to {a.out} in {time.time() - t0:.1f} s")
    return 0
