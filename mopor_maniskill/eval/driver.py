"""The evaluation driver: tasks → a backend → rows written as they finish → summaries.

The driver is the only writer of ``episodes.csv``. Rows are flushed one by one, so a killed
run loses only the episodes in flight; ``resume`` skips every (split, seed, index, method)
already in the file. At the end (and by :func:`finalize` at any time) the oracle TTL column
is filled and ``summary.csv``, ``summary.md``, ``ttl_vs_objects.png`` and ``run.json`` written.

Two kinds of error (docs/design.md, "Driver, backends and results"): :class:`EvalRunError`, a run
that cannot start (bad arguments, an unusable ``out``, a resume with other settings), raised
before anything is created or changed; :class:`EvalRunFailed`, a run that started but whose
results cannot be trusted (writing them failed, or every row of the run failed for an internal
error), raised after every finished row is on disk.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from mopor_maniskill.benchmark.splits import get_split
from mopor_maniskill.core.agent_episode import MAPS
from mopor_maniskill.core.asset_tiers import AssetTierError, check_asset_tier
from mopor_maniskill.core.status import EpisodeFailure, failure_codes
from mopor_maniskill.skills.motion import NAVIGATION_MODES

from .backends import check_backend, run_tasks
from .methods import get_method
from .results import ResultsWriter, fill_oracle_ttl, finished_keys, read_rows, rewrite
from .rows import EpisodeRow
from .searchers import make_searcher
from .shards import shard_items
from .summary import (
    git_sha,
    now,
    plot_ttl_vs_objects,
    write_run_json,
    write_summary_csv,
    write_summary_md,
)
from .task import EvalConfig, EvalTask, config_hash, run_task

__all__ = ["INTERNAL_FAILURES", "EvalRun", "EvalRunError", "EvalRunFailed", "build_tasks", "check_run",
           "finalize", "internal_failure", "run_eval"]

INTERNAL_FAILURES: frozenset[str] = frozenset(
    c.value for c in (EpisodeFailure.CRASH, EpisodeFailure.ENV_FAILED, EpisodeFailure.WORKER_FAILED))
"""Failure codes that say the evaluation itself broke (an exception, an env that did not build,
a dead worker), as opposed to a method's outcome (step limit, gave up, ...)."""

_FLAGS = {"camera": "--camera", "asset_tier": "--asset-tier", "miss_rate": "--miss-rate", "confusion_rate": "--confusion-rate",
          "navigation": "--navigation", "maps": "--maps"}
"""EvalConfig fields set by a ``mopor eval`` flag (named so in messages; others by field name)."""


class EvalRunError(RuntimeError):
    """A run that cannot start (bad arguments, an unusable ``out``, an existing results file
    without ``resume``, a resume with other settings). Raised before anything is written."""


class EvalRunFailed(RuntimeError):
    """A run that started but gave no results to trust: writing them failed, or every row of
    this run failed for an internal error. Every row finished before is on disk."""

    def __init__(self, message: str, rows: Sequence[EpisodeRow] = ()):
        super().__init__(message)
        self.rows = list(rows)
        """The rows of ``episodes.csv`` after the run (empty when writing failed)."""


@dataclass(frozen=True)
class EvalRun:
    """What to evaluate and where the results go."""

    methods: tuple[str, ...]
    splits: tuple[str, ...]
    episodes: int
    seed: int
    out: Path
    config: EvalConfig = field(default_factory=EvalConfig)
    workers: int = 1
    """Worker processes of the local backend (0: in the driver process, serially; Ray: CPUs)."""
    backend: str = "local"
    address: str | None = None
    resume: bool = False
    shard: tuple[int, int] = (0, 1)
    max_retries: int = 1
    progress: bool = True


def build_tasks(run: EvalRun, git_sha: str = "") -> list[EvalTask]:
    """Every (split, episode index, method) of the run, in that order, then this shard's part."""

    for m in run.methods:  # unknown methods and search strategies fail before any work starts
        make_searcher(get_method(m).search)
    if run.episodes < 1:
        raise EvalRunError(f"--episodes must be >= 1, got {run.episodes}")
    for s in run.splits:
        get_split(s)
    tasks = [EvalTask(s, run.seed, i, m, run.config, git_sha=git_sha)
             for s in run.splits for i in range(run.episodes) for m in run.methods]
    return shard_items(tasks, *run.shard)


# ------------------------------------------------------------------------------------ checks


def _duplicates(items: Sequence[str]) -> list[str]:
    return sorted(k for k, n in Counter(items).items() if n > 1)


def _check_names(flag: str, names: Sequence[str], check) -> None:
    if not names:
        raise EvalRunError(f"{flag}: give at least one name")
    dup = _duplicates(names)
    if dup:
        raise EvalRunError(f"{flag}: each name once; repeated: {', '.join(dup)}")
    for n in names:
        try:
            check(n)
        except KeyError as exc:  # MethodError is one; get_split raises KeyError with the known names
            raise EvalRunError(f"{flag}: {exc.args[0] if exc.args else exc}") from None


def _check_asset_tier(tier: str) -> None:
    """An unknown tier, or the real tier without its sources installed, stops the run before
    any row: every episode would otherwise fail as ``env_failed``."""
    try:
        check_asset_tier(tier)
    except AssetTierError as exc:
        raise EvalRunError(str(exc)) from None
    if tier == "real":  # loads the simulator; a primitive run's parent process does not
        from mopor_maniskill.tasks.assets.real import MissingRealAssetsError
        from mopor_maniskill.tasks.envs.env_kwargs import require_asset_tier

        try:
            require_asset_tier(tier)
        except MissingRealAssetsError as exc:
            raise EvalRunError(f"--asset-tier real: {exc}") from None


def _check_numbers(run: EvalRun) -> None:
    if run.episodes < 1:
        raise EvalRunError(f"--episodes must be >= 1 (episodes 0 .. N-1 of each split), got {run.episodes}")
    if run.workers < 0:
        raise EvalRunError(f"--workers must be >= 1 (worker processes), or 0 to run in this process; got {run.workers}")
    if run.backend == "ray" and run.workers < 1 and run.address is None:
        raise EvalRunError(f"--workers must be >= 1 with --backend ray (CPUs of the local Ray runtime), got {run.workers}")
    if run.max_retries < 0:
        raise EvalRunError(f"--max-retries must be >= 0, got {run.max_retries}")
    cfg = run.config
    if cfg.camera < 1:
        raise EvalRunError(f"--camera must be >= 1 (pixels), got {cfg.camera}")
    if cfg.navigation not in NAVIGATION_MODES:
        raise EvalRunError(f"--navigation must be one of {', '.join(NAVIGATION_MODES)}, got {cfg.navigation!r}")
    if cfg.maps not in MAPS:
        raise EvalRunError(f"--maps must be one of {', '.join(MAPS)}, got {cfg.maps!r}")
    _check_asset_tier(cfg.asset_tier)
    for name in ("miss_rate", "confusion_rate"):
        v = getattr(cfg, name)
        if not 0.0 <= v <= 1.0:
            raise EvalRunError(f"{_FLAGS[name]} must be in [0, 1] (a per-frame rate), got {v}")
    try:
        shard_items((), *run.shard)
    except ValueError as exc:
        raise EvalRunError(f"--shard: {exc}") from None


def _check_out(out: Path, resume: bool) -> None:
    """``out`` is, or can be made as, a writable folder; its ``episodes.csv`` may be appended to."""
    if out.exists() and not out.is_dir():
        raise EvalRunError(f"--out {out} is a file, not a folder")
    p = out
    while not p.exists() and p != p.parent:
        p = p.parent
    if not p.is_dir():
        raise EvalRunError(f"--out {out}: {p} is a file, so no folder can be made under it")
    if not os.access(p, os.W_OK | os.X_OK):
        raise EvalRunError(f"--out {out}: {p} is not writable")
    csv = out / "episodes.csv"
    if csv.exists() and not csv.is_file():
        raise EvalRunError(f"--out {out}: {csv} is not a file")
    if csv.exists() and not resume:
        raise EvalRunError(f"{csv} already exists: pass --resume to continue that run, or choose another --out")


def _previous_run(out: Path) -> dict | None:
    try:
        info = json.loads((out / "run.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return info if isinstance(info, dict) else None


def _resume_differences(run: EvalRun, rows: Sequence[EpisodeRow], previous: dict | None) -> list[str]:
    """The settings that change a row's numbers on which ``rows`` (and the ``run.json`` that
    made them) differ from ``run``: every EvalConfig field but ``video_dir``, and the seed."""
    old = (previous or {}).get("config") or {}
    old_cfg = old.get("eval_config") if isinstance(old.get("eval_config"), dict) else {}
    named = [f"{_FLAGS.get(k, k)} {old_cfg[k]} (this run: {v})" for k, v in run.config.to_dict().items()
             if k != "video_dir" and k in old_cfg and old_cfg[k] != v]
    want_hash = config_hash(run.config)
    other = Counter(r.config_hash for r in rows if r.config_hash != want_hash)
    if other and not named:  # rows made with settings this run.json does not show (or no run.json)
        named.append(f"config_hash {', '.join(f'{h} ({n} rows)' for h, n in sorted(other.items()))} "
                     f"(this run: {want_hash})")
    seeds = {r.seed for r in rows} | ({old["seed"]} if isinstance(old.get("seed"), int) else set())
    if seeds - {run.seed}:
        named.append(f"--seed {', '.join(map(str, sorted(seeds)))} (this run: {run.seed})")
    return named


def _check_resume(run: EvalRun, out: Path) -> None:
    csv = out / "episodes.csv"
    if not (run.resume and csv.exists()):
        return
    try:
        rows = read_rows(csv)
    except ValueError as exc:
        raise EvalRunError(f"--resume: {exc}") from None
    if not rows:
        return
    diffs = _resume_differences(run, rows, _previous_run(out))
    if diffs:
        raise EvalRunError(f"--resume: {csv} holds rows made with other settings: {'; '.join(diffs)}; "
                           "resume with those settings, or choose another --out")


def check_run(run: EvalRun) -> None:
    """Every reason ``run`` cannot start, as one :class:`EvalRunError` (``ValueError`` or
    ``ImportError`` for the backend); reads ``out`` but creates and changes nothing."""
    check_backend(run.backend)  # an unknown backend (ValueError) or a missing Ray (ImportError)
    _check_names("--methods", run.methods, lambda m: make_searcher(get_method(m).search))
    _check_names("--split", run.splits, get_split)
    _check_numbers(run)
    out = Path(run.out)
    _check_out(out, run.resume)
    _check_resume(run, out)


def _make_out(out: Path) -> None:
    """Create ``out`` and check a file can be made in it; on failure remove the folders made."""
    made = []
    p = out
    while not p.exists() and p != p.parent:
        made.append(p)
        p = p.parent
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-check.", dir=out)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        for d in made:  # innermost first; only the empty folders made just now
            try:
                d.rmdir()
            except OSError:
                break
        raise EvalRunError(f"--out {out} is not writable ({exc.strerror or exc})") from None


# ------------------------------------------------------------------------------------ verdict


def internal_failure(row: EpisodeRow) -> str | None:
    """The first :data:`INTERNAL_FAILURES` code of a failed row; None for a success or a row
    that failed as a method's outcome."""
    if row.success:
        return None
    return next((c for c in failure_codes(row.error) if c in INTERNAL_FAILURES), None)


def _error_type(error: str, code: str) -> str:
    """The exception type an error text names right after its code (``[crash] KeyError: ...``),
    for the message only; '' when there is none (a dead worker)."""
    m = re.search(rf"\[{code}\] ([A-Za-z_][\w.]*): ", error)
    return m.group(1) if m else ""


def _all_failed_message(rows: Sequence[EpisodeRow], csv: Path) -> str | None:
    codes = [internal_failure(r) for r in rows]
    if not rows or any(c is None for c in codes):
        return None
    kinds = Counter((c, _error_type(r.error, c)) for r, c in zip(rows, codes))
    what = ", ".join(f"{c}{f' {t}' if t else ''} x{n}" for (c, t), n in kinds.most_common())
    return f"every row of this run failed for an internal error ({len(rows)} rows: {what}); the rows are in {csv}"


# ------------------------------------------------------------------------------------ run


def finalize(out: Path, methods: Sequence[str] | None = None, run_config: dict | None = None,
             argv: Sequence[str] | None = None, started=None, run_extra: dict | None = None) -> list[EpisodeRow]:
    """Fill the oracle TTL column and write the summaries of ``out/episodes.csv``."""

    csv = out / "episodes.csv"
    rows = fill_oracle_ttl(read_rows(csv)) if csv.exists() else []
    if rows:
        rewrite(csv, rows)
        write_summary_csv(rows, out / "summary.csv", methods)
        write_summary_md(rows, out / "summary.md", methods)
        plot_ttl_vs_objects(rows, out / "ttl_vs_objects.png", methods)
    if run_config is not None or not (out / "run.json").exists():  # `summarize` keeps the run's own
        write_run_json(out / "run.json", run_config or {}, argv, started=started, extra=run_extra)
    return rows


def _earlier_runs(previous: dict | None) -> dict | None:
    """``run.json``'s ``earlier_runs`` on a resume: the runs before this one that wrote rows here."""
    if previous is None:
        return None
    keep = {k: previous.get(k) for k in ("config", "argv", "git_sha", "started", "ended")}
    return {"earlier_runs": [*(previous.get("earlier_runs") or []), keep]}


class _WriteFailed(Exception):
    """An ``OSError`` while writing a result file (its ``__cause__``), told apart from the
    backend's own ``OSError`` s."""


def _io(fn, *args, **kwargs):
    try:
        return fn(*args, **kwargs)
    except OSError as exc:
        raise _WriteFailed() from exc


def run_eval(run: EvalRun, argv: Sequence[str] | None = None, fn=None) -> list[EpisodeRow]:
    """Run the evaluation; returns every row of ``out/episodes.csv`` afterwards.

    Raises :class:`EvalRunError` before anything is written when the run cannot start, and
    :class:`EvalRunFailed` when writing the results fails (the rows written so far stay; finish
    with ``resume``) or every row this call ran failed for an internal error (all written).
    """

    check_run(run)
    out = Path(run.out)
    csv = out / "episodes.csv"
    sha = git_sha()
    config = run.config
    tasks = build_tasks(run, sha)
    done = finished_keys(csv) if run.resume and csv.exists() else set()
    previous = _previous_run(out) if run.resume and csv.exists() else None
    todo = [t for t in tasks if t.key not in done]
    _make_out(out)
    started = now()
    run_config = {"methods": list(run.methods), "splits": list(run.splits), "episodes": run.episodes,
                  "seed": run.seed, "workers": run.workers, "backend": run.backend,
                  "shard": f"{run.shard[0]}/{run.shard[1]}", "eval_config": config.to_dict(),
                  "config_hash": config_hash(config), "git_sha": sha, "n_tasks": len(tasks),
                  "n_skipped_resume": len(tasks) - len(todo)}
    extra = _earlier_runs(previous)
    ran: list[EpisodeRow] = []

    def write(row: EpisodeRow) -> None:
        _io(writer.write, row)
        ran.append(row)

    try:
        _io(write_run_json, out / "run.json", run_config, argv, started=started, ended=False, extra=extra)
        with _io(ResultsWriter, csv) as writer:
            run_tasks(todo, backend=run.backend, workers=run.workers, on_row=write,
                      fn=fn or run_task, address=run.address, max_retries=run.max_retries, progress=run.progress)
        rows = _io(finalize, out, run.methods, run_config, argv, started, run_extra=extra)
    except _WriteFailed as failed:
        exc = failed.__cause__
        name = Path(exc.filename).name if getattr(exc, "filename", None) else "the results"
        raise EvalRunFailed(f"writing {name} in {out} failed after {len(ran)} of {len(todo)} rows of this run "
                            f"({exc.strerror or exc}); the rows written are kept: finish with --resume") from exc
    msg = _all_failed_message(ran, csv)
    if msg:
        raise EvalRunFailed(msg, rows)
    return rows
