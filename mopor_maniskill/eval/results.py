"""``episodes.csv``: append-as-you-go writing, crash-tolerant reading, resume keys, oracle TTL.

Every row is flushed and fsync'ed as it is written, so a killed run loses only the rows in
flight; the torn last record such a kill can leave is skipped on reading (with a warning) and cut
off before the next append. Records are plain ``csv`` (quoted where needed: an ``error`` field
may hold a multi-line traceback).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import math
import os
import warnings
from collections.abc import Iterable
from pathlib import Path

from mopor_maniskill.core.output_paths import atomic_write_text

from .rows import COLUMNS, EpisodeRow, RowKey

__all__ = ["ResultsWriter", "fill_oracle_ttl", "finished_keys", "read_rows", "rewrite"]

ORACLE = "oracle"
_NL = "\n"


def _format(v) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else repr(v)
    return str(v)


def _record(row: EpisodeRow) -> list[str]:
    d = row.to_dict()
    return [_format(d[c]) for c in COLUMNS]


def _csv_line(fields: Iterable[str]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator=_NL).writerow(list(fields))
    return buf.getvalue()


def _parse(path: Path) -> tuple[list[str] | None, list[tuple[int, list[str]]], int | None]:
    """(header, [(line number, record)], byte offset where a torn last record starts or None).

    The last record is torn when the file does not end with a newline (every written record
    does) or when it does not parse into a full row. Any other bad record is an error.
    """
    data = path.read_bytes()
    if not data:
        return None, [], None
    # Complete lines decode strictly; a torn tail may end inside a multi-byte character.
    cut = data.rfind(b"\n") + 1
    text = data[:cut].decode("utf-8") + data[cut:].decode("utf-8", errors="replace")
    # Record boundaries: csv.reader over lines keeps the quoting state across embedded newlines.
    # Split on "\n" only (str.splitlines would also cut at \x0c, \u2028, ... inside a field).
    parts = text.split(_NL)
    lines = [p + _NL for p in parts[:-1]] + ([parts[-1]] if parts[-1] else [])
    reader = csv.reader(lines)
    records: list[tuple[int, int, list[str]]] = []  # (start line index, start char offset, fields)
    offsets = [0]
    for ln in lines:
        offsets.append(offsets[-1] + len(ln))
    while True:
        start_line = reader.line_num
        try:
            rec = next(reader)
        except StopIteration:
            break
        except csv.Error as e:  # pragma: no cover - only with malformed quoting mid-file
            raise ValueError(f"{path}: unreadable CSV near line {start_line + 1}: {e}") from None
        records.append((start_line, offsets[start_line], rec))
    header = records[0][2]
    body = records[1:]
    torn_at: int | None = None
    if body and not text.endswith(_NL):
        torn_at = body[-1][1]
    elif not body and not text.endswith(_NL):
        if _csv_line(COLUMNS).startswith(text):  # killed while writing the header
            return None, [], 0
        raise ValueError(f"{path}: the header line is incomplete and not this version's header")
    out: list[tuple[int, list[str]]] = []
    for k, (line_idx, char_off, rec) in enumerate(body):
        last = k == len(body) - 1
        if last and torn_at is not None:
            break
        if len(rec) != len(header):
            if last:
                torn_at = char_off
                break
            raise ValueError(f"{path}: line {line_idx + 1} has {len(rec)} fields, the header {len(header)}")
        out.append((line_idx + 1, rec))
    if torn_at is not None:
        torn_at = len(text[:torn_at].encode("utf-8"))
    return header, out, torn_at


def _check_header(path: Path, header: list[str]) -> None:
    if tuple(header) != COLUMNS:
        missing = [c for c in COLUMNS if c not in header]
        extra = [c for c in header if c not in COLUMNS]
        raise ValueError(
            f"{path} has a different header from this version's EpisodeRow "
            f"(missing {missing}, unexpected {extra}{', order differs' if not (missing or extra) else ''}); "
            "write to a new results folder or merge with the version that wrote it")


class ResultsWriter:
    """Append :class:`EpisodeRow` records to an ``episodes.csv`` (header written once).

    Opening an existing file checks its header (a different one is a ``ValueError``) and cuts a
    torn last record left by a killed run. A write that fails (``OSError``: a full disk, a file
    made read-only) cuts what it wrote of its record before raising, so the file keeps whole
    records only. Usable as a context manager.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        new = not self.path.exists() or self.path.stat().st_size == 0
        if not new:
            header, _, torn_at = _parse(self.path)
            if header is None:
                new = True
            else:
                _check_header(self.path, header)
            if torn_at is not None:
                warnings.warn(f"{self.path}: cutting a torn last record (a killed run) before appending",
                              stacklevel=2)
                with open(self.path, "r+b") as f:
                    f.truncate(torn_at)
                    f.flush()
                    os.fsync(f.fileno())
        # a raw descriptor, no buffer: a failed write leaves nothing behind to be flushed later
        self._fd: int | None = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        if new:
            try:
                self._write(_csv_line(COLUMNS))
            except OSError:
                self.close()
                raise

    def _write(self, text: str) -> None:
        data = text.encode("utf-8")
        start = os.fstat(self._fd).st_size
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(self._fd, view):]
            os.fsync(self._fd)
        except OSError as exc:
            with contextlib.suppress(OSError):
                os.ftruncate(self._fd, start)
            if exc.filename is None:
                exc.filename = str(self.path)
            raise

    def write(self, row: EpisodeRow) -> None:
        """Append one row; it is on disk when this returns."""
        if self._fd is None:
            raise ValueError(f"ResultsWriter for {self.path} is closed")
        self._write(_csv_line(_record(row)))

    def write_many(self, rows: Iterable[EpisodeRow]) -> None:
        for r in rows:
            self.write(r)

    def close(self) -> None:
        if self._fd is not None:
            fd, self._fd = self._fd, None
            os.close(fd)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def read_rows(path: str | os.PathLike) -> list[EpisodeRow]:
    """Every complete row of an ``episodes.csv``, in file order (a torn last record is skipped
    with a warning; a missing or empty file has no rows)."""
    path = Path(path)
    if not path.exists():
        return []
    header, records, torn_at = _parse(path)
    if header is None:
        if torn_at is not None:
            warnings.warn(f"{path}: only a torn header (the run was killed while starting)", stacklevel=2)
        return []
    _check_header(path, header)
    rows = []
    for line_no, rec in records:
        try:
            rows.append(EpisodeRow.from_dict(dict(zip(header, rec))))
        except (ValueError, TypeError) as e:
            raise ValueError(f"{path}: line {line_no}: {e}") from None
    if torn_at is not None:
        warnings.warn(f"{path}: skipping a torn last record (the run was killed while writing it)",
                      stacklevel=2)
    return rows


def finished_keys(path: str | os.PathLike) -> set[RowKey]:
    """Keys (split, seed, episode_index, method) already in ``path``, for ``--resume``."""
    return {r.key for r in read_rows(path)}


def fill_oracle_ttl(rows: Iterable[EpisodeRow]) -> list[EpisodeRow]:
    """Rows with ``oracle_ttl_m`` set from the ``oracle`` row's ``ttl_m`` on the same
    (split, seed, episode_index) (NaN when the oracle failed there). Episodes without an oracle
    row keep the value they had. The first oracle row of an episode wins."""
    rows = list(rows)
    oracle: dict[tuple[str, int, int], float] = {}
    for r in rows:
        if r.method == ORACLE:
            oracle.setdefault(r.key[:3], r.ttl_m)
    out = []
    for r in rows:
        ep = r.key[:3]
        if ep in oracle:
            v = oracle[ep]
            same = r.oracle_ttl_m == v or (math.isnan(r.oracle_ttl_m) and math.isnan(v))
            if not same:
                r = dataclasses.replace(r, oracle_ttl_m=v)
        out.append(r)
    return out


def rewrite(path: str | os.PathLike, rows: Iterable[EpisodeRow]) -> None:
    """Replace ``path`` with exactly ``rows`` (header included), atomically
    (:func:`~mopor_maniskill.core.output_paths.atomic_write_text`: a temp file beside it,
    fsync'ed, then ``os.replace``; the file gets the usual ``0666 & ~umask`` mode)."""
    buf = io.StringIO(newline="")
    w = csv.writer(buf, lineterminator=_NL)
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow(_record(r))
    atomic_write_text(path, buf.getvalue())
