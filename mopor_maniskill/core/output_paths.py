"""Where a command writes: checks run before any work, and atomic writes of finished files.

A command that checks its output paths first loses nothing to a bad one: without the check, a
run could compute for minutes and then fail on its first write (a ``--out`` that names an
existing file, or whose parent is a file). The checks key on :class:`OutputProblem`; the
message is for people. See docs/design.md, "Failure codes".
"""

from __future__ import annotations

import os
import shutil
import tempfile
import uuid
from collections.abc import Callable
from pathlib import Path

from .status import OutputProblem

__all__ = ["OutputPathError", "OutputProblem", "atomic_write_bytes", "atomic_write_text",
           "atomic_write_with", "check_output_dir", "check_output_file"]

_WHY = {
    OutputProblem.IS_DIRECTORY: "is a directory, not a file",
    OutputProblem.NOT_A_DIRECTORY: "exists and is not a directory",
    OutputProblem.PARENT_NOT_DIRECTORY: "cannot be created: {where} is a file, not a directory",
    OutputProblem.NOT_WRITABLE: "cannot be written: {where} is not writable",
    OutputProblem.SHIPPED: "is a shipped file",
}


class OutputPathError(ValueError):
    """An output path a command cannot (or must not) write; ``problem`` says why, ``path``
    names it and ``option`` the command-line option that gave it."""

    def __init__(self, path: str | os.PathLike, problem: OutputProblem, option: str = "--out",
                 where: str | os.PathLike | None = None, hint: str = ""):
        self.path = Path(path)
        self.problem = problem
        self.option = option
        why = _WHY[problem].format(where=where if where is not None else self.path)
        super().__init__(f"{option} {self.path} {why}" + (f" ({hint})" if hint else ""))


def _nearest_existing(path: Path) -> Path:
    for p in (path, *path.parents):
        if p.exists():
            return p
    return Path(".")  # pragma: no cover  (the root always exists)


def _check_creatable(path: Path, option: str) -> None:
    """``path`` does not exist yet: the folders above it must be (or become) directories we can
    write in."""
    base = _nearest_existing(path.absolute().parent)
    if not base.is_dir():
        raise OutputPathError(path, OutputProblem.PARENT_NOT_DIRECTORY, option, where=base)
    if not os.access(base, os.W_OK | os.X_OK):
        raise OutputPathError(path, OutputProblem.NOT_WRITABLE, option, where=base)


def check_output_file(path: str | os.PathLike, option: str = "--out") -> Path:
    """``path`` as a file a command may write (replacing one that is there); raises
    :class:`OutputPathError`. Nothing is created."""
    path = Path(path)
    if path.is_dir():
        raise OutputPathError(path, OutputProblem.IS_DIRECTORY, option)
    if path.exists():
        if not os.access(path, os.W_OK) and not os.access(path.absolute().parent, os.W_OK):
            raise OutputPathError(path, OutputProblem.NOT_WRITABLE, option, where=path)
        return path
    _check_creatable(path, option)
    return path


def check_output_dir(path: str | os.PathLike, option: str = "--out") -> Path:
    """``path`` as a folder a command may create or write files in; raises
    :class:`OutputPathError`. Nothing is created."""
    path = Path(path)
    if path.exists():
        if not path.is_dir():
            raise OutputPathError(path, OutputProblem.NOT_A_DIRECTORY, option)
        if not os.access(path, os.W_OK | os.X_OK):
            raise OutputPathError(path, OutputProblem.NOT_WRITABLE, option, where=path)
        return path
    _check_creatable(path, option)
    return path


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temp file in the same folder and ``os.replace``: a
    reader (or an interrupted run) sees the old file or the new one, never half of one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # not mkstemp: its file is private (0600) and the result should get the usual permissions
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        with open(tmp, "xb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """:func:`atomic_write_bytes` of ``text`` in UTF-8."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_with(path: str | os.PathLike, write: Callable[[Path], object]) -> Path:
    """Let ``write(p)`` make the file at a temporary ``p`` (a private folder beside ``path``, same
    file name, so formats that record their own name, as torch's zip archives do, come out as a
    direct write would), then ``os.replace`` it onto ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp_dir = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    try:
        tmp = tmp_dir / path.name
        write(tmp)
        os.replace(tmp, path)
    finally:
        shutil.rmtree(tmp_dir, ignore_errors=True)
    return path
