"""Merge the result folders of sharded (or resumed, or repeated) runs into one.

A key (split, seed, episode_index, method) found more than once is kept once when the copies
agree on every result field; copies that disagree are an error naming the key and both folders.
Timings (``perception_s``, ``planning_s``, ``skills_s``, ``wall_s``), ``git_sha`` and
``oracle_ttl_m`` (re-filled after the merge) are not compared: a rerun of the same
deterministic episode on another machine differs only there.
"""

from __future__ import annotations

import json
import math
import os
import warnings
from collections.abc import Sequence
from pathlib import Path

from .results import fill_oracle_ttl, read_rows, rewrite
from .rows import COLUMNS, EpisodeRow, RowKey
from .summary import plot_ttl_vs_objects, write_run_json, write_summary_csv, write_summary_md

__all__ = ["COMPARED_COLUMNS", "conflicting_columns", "merge_runs"]

_NOT_COMPARED = frozenset({"perception_s", "planning_s", "skills_s", "wall_s", "git_sha", "oracle_ttl_m"})
COMPARED_COLUMNS: tuple[str, ...] = tuple(c for c in COLUMNS if c not in _NOT_COMPARED)
"""The fields two copies of one key must agree on."""

EPISODES_CSV = "episodes.csv"


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def conflicting_columns(a: EpisodeRow, b: EpisodeRow) -> list[str]:
    """The :data:`COMPARED_COLUMNS` on which two rows differ (empty: the same result)."""
    da, db = a.to_dict(), b.to_dict()
    return [c for c in COMPARED_COLUMNS if not _same(da[c], db[c])]


def _csv_of(p: Path) -> Path:
    return p if p.is_file() or p.suffix == ".csv" else p / EPISODES_CSV


def _run_json_of(p: Path) -> dict | None:
    f = (p.parent if p.is_file() else p) / "run.json"
    try:
        return json.loads(f.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def merge_runs(inputs: Sequence[str | os.PathLike], out: str | os.PathLike,
               methods: Sequence[str] | None = None, argv: Sequence[str] | None = None) -> list[EpisodeRow]:
    """Join the ``episodes.csv`` of each input folder (or CSV path) into ``out``.

    Writes ``out/episodes.csv`` (oracle TTL filled), ``summary.csv``, ``summary.md``,
    ``ttl_vs_objects.png`` and ``run.json`` (listing the inputs). Rows keep the order of the
    inputs; a duplicate key keeps its first copy. Returns the merged rows.
    """
    if not inputs:
        raise ValueError("merge_runs: no input folders given")
    out = Path(out)
    seen: dict[RowKey, tuple[EpisodeRow, Path]] = {}
    merged: list[EpisodeRow] = []
    listed = []
    duplicates = 0
    for inp in map(Path, inputs):
        csv_path = _csv_of(inp)
        if not csv_path.exists():
            raise FileNotFoundError(f"merge_runs: {inp} has no {EPISODES_CSV}")
        rows = read_rows(csv_path)
        src = csv_path.parent
        for r in rows:
            prev = seen.get(r.key)
            if prev is None:
                seen[r.key] = (r, src)
                merged.append(r)
                continue
            diff = conflicting_columns(prev[0], r)
            if diff:
                a, b = prev[0].to_dict(), r.to_dict()
                detail = ", ".join(f"{c}: {a[c]!r} vs {b[c]!r}" for c in diff)
                raise ValueError(f"merge_runs: key {r.key} has different results in {prev[1]} and "
                                 f"{src} ({detail})")
            duplicates += 1
        rj = _run_json_of(inp)
        listed.append({"path": str(inp), "rows": len(rows),
                       "config": None if rj is None else rj.get("config"),
                       "git_sha": None if rj is None else rj.get("git_sha")})
    hashes = sorted({r.config_hash for r in merged})
    if len(hashes) > 1:
        warnings.warn(f"merge_runs: the inputs mix config hashes {hashes}", stacklevel=2)
    merged = fill_oracle_ttl(merged)
    out.mkdir(parents=True, exist_ok=True)
    rewrite(out / EPISODES_CSV, merged)
    write_summary_csv(merged, out / "summary.csv", methods)
    write_summary_md(merged, out / "summary.md", methods)
    plot_ttl_vs_objects(merged, out / "ttl_vs_objects.png", methods)
    configs = [d["config"] for d in listed if d["config"] is not None]
    same_config = bool(configs) and all(c == configs[0] for c in configs)
    # config: the inputs' common config; {} when they differ or have no run.json (see merged_inputs)
    write_run_json(out / "run.json", configs[0] if same_config else {}, argv,
                   extra={"merged_inputs": listed, "input_configs_agree": same_config if configs else None,
                          "rows": len(merged), "duplicates_dropped": duplicates,
                          "config_hashes": hashes})
    return merged
