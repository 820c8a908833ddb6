"""``mopor validate``: re-check episode files; exit 0 when all hold, else one line per problem."""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import tyro

from mopor_maniskill.benchmark.validate import validate_paths


@dataclass(frozen=True)
class ValidateArgs:
    """Check schema, tags, first-view visibility, swaps/blocked, reachability and physics."""

    paths: list[Path] = field(default_factory=list)
    """Episode JSON files or folders of them."""
    physics: bool = True
    """Also check in the simulator that objects rest within 2 cm after 1 s (both phases)."""


def main(argv: list[str]) -> int:
    # accept positional paths: `mopor validate DIR/*.json`
    opts = [x for x in argv if x.startswith("--")]
    pos = [x for x in argv if not x.startswith("--")]
    a = tyro.cli(ValidateArgs, args=opts, prog="mopor validate PATH...")
    paths = list(a.paths) + [Path(p) for p in pos]
    if not paths:
        print("mopor validate: give one or more episode files or folders", file=sys.stderr)
        return 2
    problems = validate_paths(paths, physics=a.physics)
    for p in problems:
        print(p)
    if problems:
        print(f"{len(problems)} problem(s)", file=sys.stderr)
        return 1
    print("all episodes valid")
    return 0
