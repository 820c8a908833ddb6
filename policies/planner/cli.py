"""``mopor planner <train|bench> [options]``."""

from __future__ import annotations

import sys

USAGE = """usage: mopor planner <subcommand> [options]

subcommands:
  train   collect ε-greedy data on random configurations and generated benchmark episodes, train
          the DSG-CQL Q-network (with rounds of ε-greedy rollouts of the learned Q)
          (--backend ray: generate the data on Ray workers; same data for the same seed)
  bench   benchmark planners (dsg-cql, hp, nearest, random, ...) against the oracle; write a CSV

Run 'mopor planner <subcommand> --help' for its options."""


def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(USAGE)
        return 0
    sub, rest = argv[0], argv[1:]
    # a subcommand's module is imported once chosen, as in mopor_maniskill/cli.py (help stays instant)
    if sub == "train":
        from .train import main as run
    elif sub == "bench":
        from .bench import main as run
    else:
        print(f"mopor planner: unknown subcommand {sub!r}\n\n{USAGE}", file=sys.stderr)
        return 2
    return int(run(rest) or 0)
