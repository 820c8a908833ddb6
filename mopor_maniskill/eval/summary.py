"""Summaries of ``episodes.csv``: Table 1 of the paper, a summary CSV, a TTL plot, ``run.json``.

Aggregation per (split, method), from the per-episode metrics of :mod:`mopor_maniskill.core.metrics`:

- **success rate**: successful episodes / episodes (errored rows count as failures).
- **SRN**: mean over *all* episodes (a failure scores 0), as the paper's S x N / N_S averaged.
- **EOD**: pooled over the episodes, ``sum N_unseen / sum N_search_attempts``, ``N_unseen`` the
  episode's P.O. + F.O. count (the paper's N_V̄, objects unseen initially); NaN ("NC", the
  paper's non-computable) when no episode searched. An episode whose unseen objects were all
  found without a search counts with its objects and no attempts. ``eod_mean_searched`` keeps the
  mean of the per-episode EOD over the episodes with at least one attempt (the aggregate of
  earlier runs); it leaves those episodes out, so a method that often needs no search is judged
  on its few worst episodes.
- **TTL**: mean metres over the successful episodes; NaN ("NC") when none succeeded.
- **oracle TTL** and **TTL / oracle**: over the episodes where both the method's TTL and the
  oracle's exist (paired), the ratio of the two paired means (robust to an oracle TTL of ~0).
"""

from __future__ import annotations

import csv
import datetime as _dt
import importlib.metadata
import json
import math
import os
import platform
import socket
import subprocess
import sys
from collections import Counter
from collections.abc import Iterable, Sequence
from pathlib import Path

from mopor_maniskill.core.status import failure_codes

from .intervals import mean_interval, table1_intervals
from .rows import EpisodeRow

__all__ = [
    "METHOD_ORDER",
    "SUMMARY_COLUMNS",
    "git_sha",
    "method_label",
    "now",
    "order_methods",
    "plot_ttl_vs_objects",
    "summarize",
    "versions",
    "write_run_json",
    "write_summary_csv",
    "write_summary_md",
]

METHOD_ORDER: tuple[str, ...] = ("ours", "ours-gt", "ours-rs", "ours-ge", "ours-hp", "ours-prior", "oracle")
"""Default method order of tables and plots; methods not listed follow, sorted by name."""

_LABELS = {"ours": "Ours", "ours-gt": "Ours-GT", "ours-rs": "Ours-RS", "ours-ge": "Ours-GE",
           "ours-hp": "Ours-HP", "ours-prior": "Ours-Prior", "oracle": "Oracle"}

SUMMARY_COLUMNS: tuple[str, ...] = (
    "split", "method", "episodes", "n_objects", "n_visible", "n_po", "n_fo", "n_swap_pairs",
    "successes", "success_rate", "srn", "eod", "eod_episodes", "eod_mean_searched", "ttl_m", "ttl_episodes",
    "paired_episodes", "paired_ttl_m", "oracle_ttl_m", "ttl_over_oracle", "mean_steps",
    "mean_search_attempts", "mean_wall_s", "errors", "failures",
)
"""Keys of every :func:`summarize` record (and the columns of ``summary.csv``)."""

NC = "NC"


def method_label(method: str) -> str:
    """The paper's spelling of a method name (``ours-gt`` -> ``Ours-GT``); others unchanged."""
    return _LABELS.get(method, method)


def order_methods(methods: Iterable[str], order: Sequence[str] | None = None) -> list[str]:
    """``methods`` (deduplicated) in ``order`` (default :data:`METHOD_ORDER`), the rest sorted after."""
    order = METHOD_ORDER if order is None else tuple(order)
    present = set(methods)
    head = [m for m in order if m in present]
    return head + sorted(present - set(head))


def _mean(xs: Sequence[float]) -> float:
    return math.fsum(xs) / len(xs) if xs else math.nan


def _finite(x: float) -> bool:
    return not (math.isnan(x) or math.isinf(x))


def _descriptor(values: Iterable[int]) -> int | str:
    vs = sorted(set(values))
    if not vs:
        return ""
    return vs[0] if len(vs) == 1 else f"{vs[0]}-{vs[-1]}"


def _split_sort_key(split: str, rows: list[EpisodeRow]) -> tuple:
    n = min(r.n_objects for r in rows)
    fo = min(r.n_fo for r in rows)
    return (n, fo, split)


def _order_splits(rows: Sequence[EpisodeRow], splits: Sequence[str] | None) -> list[str]:
    by: dict[str, list[EpisodeRow]] = {}
    for r in rows:
        by.setdefault(r.split, []).append(r)
    if splits is not None:
        head = [s for s in splits if s in by]
        rest = [s for s in by if s not in head]
    else:
        head, rest = [], list(by)
    return head + sorted(rest, key=lambda s: _split_sort_key(s, by[s]))


def summarize(rows: Iterable[EpisodeRow], methods: Sequence[str] | None = None,
              splits: Sequence[str] | None = None) -> list[dict]:
    """One record per (split, method) with the keys :data:`SUMMARY_COLUMNS` (see the module doc
    for how each is aggregated). Splits sorted by (objects, F.O. count, name) unless ``splits``
    gives an order; methods within a split in ``methods`` order (default :data:`METHOD_ORDER`)."""
    rows = list(rows)
    groups: dict[tuple[str, str], list[EpisodeRow]] = {}
    for r in rows:
        groups.setdefault((r.split, r.method), []).append(r)
    out = []
    for split in _order_splits(rows, splits):
        for method in order_methods({m for s, m in groups if s == split}, methods):
            g = groups[(split, method)]
            succ = [r for r in g if r.success]
            searched = [r.eod for r in g if r.n_search_attempts > 0 and _finite(r.eod)]
            attempts = sum(r.n_search_attempts for r in g)
            pooled_eod = sum(r.n_po + r.n_fo for r in g) / attempts if attempts else math.nan
            ttls = [r.ttl_m for r in succ if _finite(r.ttl_m)]
            paired = [r for r in g if _finite(r.ttl_m) and _finite(r.oracle_ttl_m)]
            p_ttl = _mean([r.ttl_m for r in paired])
            p_or = _mean([r.oracle_ttl_m for r in paired])
            out.append({
                "split": split,
                "method": method,
                "episodes": len(g),
                "n_objects": _descriptor(r.n_objects for r in g),
                "n_visible": _descriptor(r.n_visible for r in g),
                "n_po": _descriptor(r.n_po for r in g),
                "n_fo": _descriptor(r.n_fo for r in g),
                "n_swap_pairs": _descriptor(r.n_swap_pairs for r in g),
                "successes": len(succ),
                "success_rate": len(succ) / len(g),
                "srn": _mean([r.srn for r in g]),
                "eod": pooled_eod,
                "eod_episodes": len(searched),
                "eod_mean_searched": _mean(searched),
                "ttl_m": _mean(ttls),
                "ttl_episodes": len(ttls),
                "paired_episodes": len(paired),
                "paired_ttl_m": p_ttl,
                "oracle_ttl_m": p_or,
                "ttl_over_oracle": p_ttl / p_or if paired and p_or > 0 else math.nan,
                "mean_steps": _mean([r.n_steps for r in g]),
                "mean_search_attempts": _mean([r.n_search_attempts for r in g]),
                "mean_wall_s": _mean([r.wall_s for r in g if _finite(r.wall_s)]),
                "errors": sum(1 for r in g if r.error),
                "failures": failure_counts(g),
            })
    return out


def failure_counts(rows: Iterable[EpisodeRow]) -> str:
    """Failed rows counted by the first failure code of their ``error`` (``"gave_up=2 crash=1"``,
    most frequent first; ``uncoded`` for an error without a code); empty when none failed."""
    counts = Counter((failure_codes(r.error) or ["uncoded"])[0] for r in rows if not r.success)
    return " ".join(f"{code}={n}" for code, n in sorted(counts.items(), key=lambda t: (-t[1], t[0])))


def _csv_value(v) -> str:
    if isinstance(v, float):
        return NC if math.isnan(v) else f"{v:.6g}"
    return str(v)


def write_summary_csv(rows: Iterable[EpisodeRow], path: str | os.PathLike,
                      methods: Sequence[str] | None = None) -> list[dict]:
    """Write :func:`summarize` to ``path`` (NaN written as ``NC``); returns the records."""
    recs = summarize(rows, methods)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", encoding="utf-8", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(SUMMARY_COLUMNS)
        for r in recs:
            w.writerow([_csv_value(r[c]) for c in SUMMARY_COLUMNS])
    return recs


def _fmt(v: float, digits: int = 2) -> str:
    return NC if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def _md_table(header: list[str], align: list[str], body: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |",
             "|" + "|".join(":---" if a == "l" else "---:" for a in align) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in body]
    return lines


def _intervals_md(rows: list[EpisodeRow], splits: Sequence[str]) -> list[str]:
    """The section of paired bootstrap intervals (:mod:`.intervals`); empty when no claim's two
    methods ran on a split."""
    ivs = table1_intervals(rows, splits)
    if not ivs:
        return []
    body = [[iv.split, iv.claim.label, str(iv.n), _fmt(iv.estimate, 3),
             f"[{_fmt(iv.low, 3)}, {_fmt(iv.high, 3)}]", f"{iv.claim.expect} {iv.claim.null:g}",
             "yes" if iv.holds else "no", "yes" if iv.excludes_null else "no"] for iv in ivs]
    return ["", "## Paired differences (95% bootstrap intervals)", "",
            *_md_table(["Split", "Claim", "Episodes", "Estimate", "95% interval", "Paper", "Holds",
                        "Interval excludes no difference"], ["l", "l", "r", "r", "r", "r", "r", "r"], body),
            "", ("Rows paired by episode; the interval resamples the paired episodes (2000 times, seeded). TTL over "
                 "the episodes both methods solved (the ratio: of their mean TTLs); EOD pooled and SRN over every "
                 "paired episode. \"Paper\": the side of no difference the paper reports.")]


def write_summary_md(rows: Iterable[EpisodeRow], path: str | os.PathLike,
                     methods: Sequence[str] | None = None, title: str = "Results") -> str:
    """Write a Markdown summary to ``path`` and return its text.

    First the paper's Table 1 layout: one line per split with its object counts (N, visible,
    P.O., F.O., swap pairs), then a group of SRN / EOD / TTL columns per method, methods in
    ``methods`` order (default :data:`METHOD_ORDER`); ``NC`` where EOD had no search attempt or
    TTL no success, ``—`` where a method did not run on a split. Then one line per (split,
    method) with episodes, success rate, oracle-relative TTL and errors; then the paired
    bootstrap intervals of the claims of :data:`.intervals.CLAIMS` whose methods ran.
    """
    rows = list(rows)
    recs = summarize(rows, methods)
    meths = order_methods({r["method"] for r in recs}, methods)
    splits = list(dict.fromkeys(r["split"] for r in recs))
    cell = {(r["split"], r["method"]): r for r in recs}

    out = [f"# {title}", "",
           "## Table 1: multi-room rearrangement (SRN, EOD, TTL per method)", ""]
    header = ["Split", "N", "Visible", "P.O.", "F.O.", "Swap"]
    for m in meths:
        lab = method_label(m)
        header += [f"{lab} SRN", f"{lab} EOD", f"{lab} TTL"]
    body = []
    for s in splits:
        any_rec = next(cell[(s, m)] for m in meths if (s, m) in cell)
        line = [s] + [str(any_rec[k]) for k in ("n_objects", "n_visible", "n_po", "n_fo", "n_swap_pairs")]
        for m in meths:
            r = cell.get((s, m))
            line += ["—"] * 3 if r is None else [_fmt(r["srn"]), _fmt(r["eod"]), _fmt(r["ttl_m"])]
        body.append(line)
    out += _md_table(header, ["l"] + ["r"] * (len(header) - 1), body)
    out += ["",
            ("SRN = S x N / N_S, mean over all episodes. EOD = N_unseen / N_search_attempts, pooled over the "
             "episodes (sum of P.O. + F.O. objects / sum of search attempts; NC: no attempt). TTL = metres travelled in a "
             "successful episode, mean over successes (NC: none)."),
            "", "## Per split and method", ""]
    header = ["Split", "Method", "Episodes", "Success", "SRN", "EOD", "TTL (m)", "Oracle TTL (m)",
              "TTL / oracle", "Steps", "Searches", "Errors", "Failures by code"]
    body = [[r["split"], method_label(r["method"]), str(r["episodes"]), _fmt(r["success_rate"]),
             _fmt(r["srn"]), _fmt(r["eod"]), _fmt(r["ttl_m"]), _fmt(r["oracle_ttl_m"]),
             _fmt(r["ttl_over_oracle"]), _fmt(r["mean_steps"], 1), _fmt(r["mean_search_attempts"], 1),
             str(r["errors"]), r["failures"] or "—"] for r in recs]
    out += _md_table(header, ["l", "l"] + ["r"] * (len(header) - 2), body)
    out += ["", ("Oracle TTL and TTL / oracle are over the episodes where both the method and the "
                 "oracle succeeded (ratio of the paired means).")]
    out += _intervals_md(rows, splits)
    text = "\n".join(out) + "\n"
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return text


def plot_ttl_vs_objects(rows: Iterable[EpisodeRow], path: str | os.PathLike,
                        methods: Sequence[str] | None = None) -> Path:
    """Mean TTL of the successful episodes against the number of objects, one line per method,
    error bars the 95% bootstrap interval of the mean (:func:`.intervals.mean_interval`; none for
    a single episode). Written with the Agg canvas, no pyplot state; a run without successes still
    gets a figure saying so."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    rows = [r for r in rows if r.success and _finite(r.ttl_m)]
    fig = Figure(figsize=(6.4, 4.2), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for m in order_methods({r.method for r in rows}, methods):
        by_n: dict[int, list[float]] = {}
        for r in rows:
            if r.method == m:
                by_n.setdefault(r.n_objects, []).append(r.ttl_m)
        ns = sorted(by_n)
        means = [_mean(by_n[n]) for n in ns]
        bounds = [mean_interval(by_n[n]) for n in ns]
        yerr = [[mu - lo for mu, (lo, _) in zip(means, bounds)], [hi - mu for mu, (_, hi) in zip(means, bounds)]]
        ax.errorbar(ns, means, yerr=yerr, marker="o", capsize=3, label=method_label(m))
    if rows:
        ax.legend()
    else:
        ax.text(0.5, 0.5, "no successful episodes", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("number of objects")
    ax.set_ylabel("TTL of successful episodes (m), 95% interval")
    ax.set_title("Total traversal length vs. objects")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


_REPO = Path(__file__).resolve().parents[2]


def _git(*args: str) -> str | None:
    try:
        p = subprocess.run(["git", "-C", str(_REPO), *args], check=False, capture_output=True, text=True,
                           timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return p.stdout if p.returncode == 0 else None


def git_sha() -> str:
    """``git rev-parse HEAD`` of the repository this package is imported from, ``-dirty``
    appended when ``git status --porcelain`` lists changes (untracked, non-ignored files
    included); ``"unknown"`` when the package is not inside a git checkout (e.g. installed in
    site-packages) or git is missing."""
    if not _git("ls-files", "--error-unmatch", "mopor_maniskill/__init__.py"):
        return "unknown"
    head = _git("rev-parse", "HEAD")
    if not head:
        return "unknown"
    sha = head.strip()
    status = _git("status", "--porcelain")
    return sha + "-dirty" if status is None or status.strip() else sha


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def versions() -> dict[str, str]:
    """Python and key package versions, read from installed metadata (nothing is imported)."""
    out = {"python": platform.python_version()}
    for key, dist in (("torch", "torch"), ("numpy", "numpy"), ("mani_skill", "mani-skill"),
                      ("sapien", "sapien"), ("mopor_maniskill", "mopor-maniskill")):
        out[key] = _version(dist)
    return out


def _iso(t) -> str | None:
    if t is None:
        return None
    if isinstance(t, (int, float)):
        t = _dt.datetime.fromtimestamp(t, tz=_dt.timezone.utc)
    if isinstance(t, _dt.datetime):
        if t.tzinfo is None:
            t = t.astimezone()
        return t.isoformat(timespec="seconds")
    return str(t)


def now() -> str:
    """The current local time, ISO 8601 with offset (what ``run.json`` stores)."""
    return _iso(_dt.datetime.now().astimezone())


def write_run_json(path: str | os.PathLike, config: dict, argv: Sequence[str] | None = None,
                   started=None, ended=None, extra: dict | None = None) -> dict:
    """Write ``run.json``: the config, command line, versions, host, times and git SHA.

    ``started`` / ``ended`` are datetimes, POSIX timestamps or strings; ``started`` defaults to
    now, ``ended`` to now (pass ``ended=False`` at the start of a run to store null and call again
    at the end). ``argv`` defaults to ``sys.argv``. ``extra`` keys are added at the top level.
    Written atomically; returns the dict.
    """
    info = {
        "config": config,
        "argv": list(sys.argv if argv is None else argv),
        "git_sha": git_sha(),
        "versions": versions(),
        "hostname": socket.gethostname(),
        "started": _iso(started) if started is not None else now(),
        "ended": None if ended is False else (_iso(ended) if ended is not None else now()),
    }
    if extra:
        info.update(extra)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(info, indent=2, sort_keys=False, default=str) + "\n", encoding="utf-8")
    os.replace(tmp, path)
    return info
