"""One dispatcher for the commands made of subcommands (``mopor uodm``, ``mopor perception``,
``mopor skills``): help, an unknown name, the subcommand's options, and its bad arguments."""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping, Sequence

import tyro

__all__ = ["run_subcommand"]


def run_subcommand(prog: str, usage: str, subcommands: Mapping[str, tuple[type, Callable]],
                   argv: Sequence[str],
                   errors: Mapping[tuple[type[BaseException], ...], int] | None = None) -> int:
    """Run ``argv[0]`` of ``subcommands`` (name -> (options dataclass, function of the parsed
    options returning the exit status)). No name or ``-h``/``--help``/``help``: ``usage``, exit 0;
    an unknown name: exit 2. An exception of one of the types of ``errors`` (types -> exit
    status, e.g. 2 for a bad argument refused before any work) is one line on stderr."""
    argv = list(argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage)
        return 0
    name, rest = argv[0], argv[1:]
    if name not in subcommands:
        print(f"{prog}: unknown subcommand {name!r}\n\n{usage}", file=sys.stderr)
        return 2
    args_type, fn = subcommands[name]
    args = tyro.cli(args_type, args=rest, prog=f"{prog} {name}")
    try:
        return fn(args)
    except tuple(t for types in (errors or {}) for t in types) as e:
        print(f"{prog} {name}: error: {e}", file=sys.stderr)
        return next(code for types, code in (errors or {}).items() if isinstance(e, types))
