"""The evaluation driver: tasks → a backend → rows written as they finish → summaries.

The driver is the only writer of ``episodes.csv``. Rows are flushed one by one, so a killed
run loses only the episodes in flight; ``resume`` skips every (split, seed, index, method)
already in the file. At the end (and by :func:`finalize` at any time) the oracle TTL column
is filled and ``summary.csv``, ``summary.md``, ``ttl_vs_objects.png`` and ``run.json`` written.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from mopor_maniskill.benchmark.splits import get_split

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

__all__ = ["EvalRun", "EvalRunError", "build_tasks", "finalize", "run_eval"]


class EvalRunError(RuntimeError):
    """A run that cannot start (e.g. an existing results file without ``resume``)."""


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
        raise EvalRunError(f"episodes must be >= 1, got {run.episodes}")
    for s in run.splits:
        get_split(s)
    tasks = [EvalTask(s, run.seed, i, m, run.config, git_sha=git_sha)
             for s in run.splits for i in range(run.episodes) for m in run.methods]
    return shard_items(tasks, *run.shard)


def finalize(out: Path, methods: Sequence[str] | None = None, run_config: dict | None = None,
             argv: Sequence[str] | None = None, started=None) -> list[EpisodeRow]:
    """Fill the oracle TTL column and write the summaries of ``out/episodes.csv``."""

    csv = out / "episodes.csv"
    rows = fill_oracle_ttl(read_rows(csv)) if csv.exists() else []
    if rows:
        rewrite(csv, rows)
        write_summary_csv(rows, out / "summary.csv", methods)
        write_summary_md(rows, out / "summary.md", methods)
        plot_ttl_vs_objects(rows, out / "ttl_vs_objects.png", methods)
    if run_config is not None or not (out / "run.json").exists():  # `summarize` keeps the run's own
        write_run_json(out / "run.json", run_config or {}, argv, started=started)
    return rows


def run_eval(run: EvalRun, argv: Sequence[str] | None = None, fn=None) -> list[EpisodeRow]:
    """Run the evaluation; returns every row of ``out/episodes.csv`` afterwards."""

    check_backend(run.backend)  # an unknown backend or a missing Ray: fail before writing anything
    out = Path(run.out)
    out.mkdir(parents=True, exist_ok=True)
    csv = out / "episodes.csv"
    if csv.exists() and not run.resume:
        raise EvalRunError(f"{csv} already exists: pass --resume to continue that run, or choose another --out")
    sha = git_sha()
    config = run.config
    tasks = build_tasks(run, sha)
    done = finished_keys(csv) if csv.exists() else set()
    todo = [t for t in tasks if t.key not in done]
    started = now()
    run_config = {"methods": list(run.methods), "splits": list(run.splits), "episodes": run.episodes,
                  "seed": run.seed, "workers": run.workers, "backend": run.backend,
                  "shard": f"{run.shard[0]}/{run.shard[1]}", "eval_config": config.to_dict(),
                  "config_hash": config_hash(config), "git_sha": sha, "n_tasks": len(tasks),
                  "n_skipped_resume": len(tasks) - len(todo)}
    write_run_json(out / "run.json", run_config, argv, started=started, ended=False)
    with ResultsWriter(csv) as writer:
        run_tasks(todo, backend=run.backend, workers=run.workers, on_row=writer.write,
                  fn=fn or run_task, address=run.address, max_retries=run.max_retries, progress=run.progress)
    return finalize(out, run.methods, run_config, argv, started)
