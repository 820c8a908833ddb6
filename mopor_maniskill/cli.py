"""The ``mopor`` command: one explicit table of subcommands, each a module with ``main(argv)``.

Subcommand modules are imported only when chosen, so a command pays only for its own imports:
the simulator-free ones (``mopor uodm``, ``mopor planner``) never load SAPIEN or ManiSkill
(``tests/unit/test_layering.py`` checks it). Each module parses its own arguments with tyro.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable

# name -> (module path, one-line help). A new command is one line here.
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("mopor_maniskill.commands.demo", "the main job: run ours on a multi-10 episode; CSV, Table-1 summary, path picture, mp4"),
    "generate": ("mopor_maniskill.commands.generate", "generate benchmark episodes of a split (EpisodeSpec JSON)"),
    "validate": ("mopor_maniskill.commands.validate", "re-check episode files: schema, tags, visibility, reachability, physics"),
    "selfcheck": ("mopor_maniskill.selfcheck", "check that SAPIEN can render on this machine (Vulkan / Mesa)"),
    "uodm": ("mopor_maniskill.policies.uodm.cli", "unseen-object discovery: train, score pairs, evaluate (NDCG@5)"),
    "planner": ("mopor_maniskill.policies.planner.cli", "DSG-CQL task planner: train the Q-network, benchmark planners against the oracle"),
    "eval": ("mopor_maniskill.commands.eval", "evaluate methods on benchmark splits: episodes.csv, Table-1 summary, TTL plot"),
    "perception": ("mopor_maniskill.commands.perception", "learned segmenter: render labelled frames, train it, evaluate it (precision/recall, IoU)"),
    "skills": ("mopor_maniskill.commands.skills_check", "scripted skills: tidy benchmark episodes with ground-truth positions (check)"),
}


def _usage() -> str:
    width = max(len(n) for n in COMMANDS)
    lines = ["usage: mopor <command> [options]", "", "commands:"]
    lines += [f"  {n.ljust(width)}  {h}" for n, (_, h) in COMMANDS.items()]
    lines += ["", "Run 'mopor <command> --help' for a command's options."]
    return "\n".join(lines)


def _resolve(name: str) -> Callable[[list[str]], int | None]:
    module_path, _ = COMMANDS[name]
    return importlib.import_module(module_path).main


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(_usage())
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"mopor: unknown command {name!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    rc = _resolve(name)(rest)
    return int(rc or 0)


if __name__ == "__main__":
    raise SystemExit(main())
