"""Scaling of the Ray evaluation backend on this machine: episodes per minute with 1 and 2 Ray
workers on real episodes, the per-task overhead of Ray, and the peak memory of a worker.

Three measurements, printed with their ratios, all from this one run:

1. **Overhead per task** (``--overhead-tasks`` trivial tasks, no simulator): a trivial task
   function (builds one EpisodeRow) called directly in this process vs. through
   ``run_tasks(backend="ray")`` on an already started Ray runtime with 1 and 2 workers, after a
   warm-up round (worker start and imports are reported apart, as is ``ray.init``). Also the
   local process backend for comparison (``--no-local-overhead`` to skip).
2. **Episodes per minute** on real episodes: ``mopor_maniskill.eval.driver.run_eval`` with
   ``backend="ray"`` and the default task function (generate the episode, build the ManiSkill env,
   render with lavapipe on the worker's CPU, run the method) for ``--episodes`` episodes of
   ``--method`` on ``--split``, once per worker count in ``--workers`` (a fresh Ray runtime each:
   cold workers, so the figure includes their start-up, as a short cluster job would). The
   driver's wall time of ``run_eval`` gives episodes/min; the rows' own ``wall_s`` gives the mean
   time of one episode inside a worker.
3. **Peak RSS per simulator worker**: every task reports ``resource.getrusage(RUSAGE_SELF)
   .ru_maxrss`` of its worker process (Ray reuses a worker for several tasks; the peak covers all
   of them). Reported per worker process (max and mean over processes), next to the peak RSS of
   a worker that ran only trivial tasks (Ray worker + this package, no simulator).

Usage (the CPUs should be otherwise idle: the figures are wall-clock)::

    .venv/bin/python benchmarks/ray_scaling.py                       # 4 episodes, 1 and 2 workers
    .venv/bin/python benchmarks/ray_scaling.py --episodes 2 --method ours-gt
    .venv/bin/python benchmarks/ray_scaling.py --skip-episodes        # only the overhead part (~1 min)
    .venv/bin/python benchmarks/ray_scaling.py --json out.json        # also write the figures

Needs the [ray] extra (``pip install -e '.[ray]'``).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

from mopor_maniskill.eval.backends import failed_row, run_tasks
from mopor_maniskill.eval.driver import EvalRun, run_eval
from mopor_maniskill.eval.task import EvalConfig, EvalTask, run_task
from mopor_maniskill.ray_support import RayMissingError, import_ray

MiB = 1024.0  # ru_maxrss is in KiB on Linux


def _trivial_row(task):
    """The cheapest real task function: one EpisodeRow built from the task, no simulator."""
    return dataclasses.replace(failed_row(task, ""), success=True, error="")


def _slow_trivial_row(task):
    """``_trivial_row`` after 0.3 s: a warm-up round of these keeps every worker busy at once, so
    all of them are started (and have imported this package) before the timed round."""
    time.sleep(0.3)
    return _trivial_row(task)


def _measured(rss_dir: str, fn, task):
    """Run ``fn(task)``, then record this worker process's peak RSS in ``rss_dir/<pid>.json``."""
    row = fn(task)
    peak_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    path = Path(rss_dir) / f"{os.getpid()}.json"
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps({"pid": os.getpid(), "peak_rss_mib": peak_kib / MiB}))
    os.replace(tmp, path)
    return row


def _peaks(rss_dir: Path) -> list[float]:
    return sorted(json.loads(p.read_text())["peak_rss_mib"] for p in rss_dir.glob("*.json"))


def _tasks(n: int, split: str, seed: int, method: str):
    return [EvalTask(split, seed, i, method, EvalConfig()) for i in range(n)]


def _ray_init(ray, workers: int) -> float:
    t = time.perf_counter()
    ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    return time.perf_counter() - t


def _time_run_tasks(tasks, **kw) -> float:
    rows = []
    t = time.perf_counter()
    run_tasks(tasks, on_row=rows.append, progress=False, **kw)
    dt = time.perf_counter() - t
    bad = [r.error for r in rows if r.error]
    if bad:
        raise RuntimeError(f"trivial tasks failed: {bad[0]}")
    return dt


def measure_overhead(ray, n: int, worker_counts, local: bool, tmp: Path) -> dict:
    """Per-task cost of a trivial task: direct call vs. Ray (and the local backend)."""
    tasks = _tasks(n, "multi-10-po", 0, "oracle")
    t = time.perf_counter()
    for task in tasks:
        _trivial_row(task)
    direct_ms = (time.perf_counter() - t) / n * 1e3
    res = {"tasks": n, "direct_ms_per_task": direct_ms, "ray": {}, "local": {}}
    for w in worker_counts:
        init_s = _ray_init(ray, w)
        try:
            first_s = _time_run_tasks(tasks[: 2 * w], backend="ray", workers=w, fn=_slow_trivial_row)  # warm-up
            run_s = _time_run_tasks(tasks, backend="ray", workers=w, fn=_trivial_row)
            rss_dir = tmp / f"rss-trivial-w{w}"
            rss_dir.mkdir(parents=True, exist_ok=True)
            _time_run_tasks(tasks[: 4 * w], backend="ray", workers=w, fn=functools.partial(_measured, str(rss_dir),
                                                                                           _trivial_row))
        finally:
            ray.shutdown()
        ms = run_s / n * 1e3
        peaks = _peaks(rss_dir)
        res["ray"][w] = {"ray_init_s": init_s, "warmup_s": first_s, "ms_per_task": ms,
                         "overhead_ms_per_task": ms - direct_ms, "tasks_per_s": n / run_s,
                         "worker_peak_rss_mib": max(peaks) if peaks else float("nan")}
    if local:
        for w in worker_counts:
            run_s = _time_run_tasks(tasks, backend="local", workers=w, fn=_trivial_row)
            res["local"][w] = {"ms_per_task": run_s / n * 1e3, "tasks_per_s": n / run_s,
                               "note": "includes starting the worker processes"}
    return res


def measure_episodes(ray, args, tmp: Path) -> dict:
    """Episodes per minute of ``run_eval(backend="ray")`` on real episodes, per worker count."""
    res = {}
    for w in args.workers:
        out = tmp / f"episodes-ray-w{w}"
        rss_dir = tmp / f"rss-episodes-w{w}"
        rss_dir.mkdir(parents=True, exist_ok=True)
        init_s = _ray_init(ray, w)
        try:
            run = EvalRun((args.method,), (args.split,), args.episodes, args.seed, out,
                          EvalConfig(camera=args.camera), workers=w, backend="ray", progress=False)
            t = time.perf_counter()
            rows = run_eval(run, fn=functools.partial(_measured, str(rss_dir), run_task))
            run_s = time.perf_counter() - t
        finally:
            ray.shutdown()
        walls = [r.wall_s for r in rows if r.wall_s == r.wall_s]
        peaks = _peaks(rss_dir)
        res[w] = {"ray_init_s": init_s, "run_s": run_s, "episodes": len(rows),
                  "succeeded": sum(r.success for r in rows), "errors": [r.error[:200] for r in rows if r.error],
                  "episodes_per_min": len(rows) / run_s * 60.0,
                  "mean_episode_wall_s": statistics.fmean(walls) if walls else float("nan"),
                  "worker_peak_rss_mib": peaks, "csv": str(out / "episodes.csv")}
    return res


def _fmt_mib(v: float) -> str:
    return f"{v:.0f} MiB"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description="Ray backend scaling on this machine: episodes/min with 1 and 2 workers (real episodes), "
                    "per-task overhead, per-worker peak RSS. A benchmark, not a test: run it on idle CPUs.",
        epilog="Needs the [ray] extra (pip install -e '.[ray]'). Prints every figure; --json also saves them.")
    ap.add_argument("--episodes", type=int, default=4,
                    help="real episodes per worker count, each one Ray task (default 4; at least 2x the largest "
                         "worker count for a meaningful ratio)")
    ap.add_argument("--method", default="oracle", help="evaluation method, see `mopor eval methods` (default oracle)")
    ap.add_argument("--split", default="multi-10-po", help="benchmark split of the episodes (default multi-10-po)")
    ap.add_argument("--seed", type=int, default=0, help="episode generator seed (default 0)")
    ap.add_argument("--camera", type=int, default=128, help="egocentric camera width and height in pixels (default 128)")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="Ray worker counts (CPUs) to compare (default: 1 2)")
    ap.add_argument("--overhead-tasks", type=int, default=200, help="trivial tasks timed for the per-task overhead (default 200)")
    ap.add_argument("--skip-episodes", action="store_true", help="only the overhead part (no simulator episodes)")
    ap.add_argument("--skip-overhead", action="store_true", help="only the real-episode part")
    ap.add_argument("--no-local-overhead", dest="local_overhead", action="store_false",
                    help="do not also time the local process backend on the trivial tasks")
    ap.add_argument("--out", type=Path, default=None,
                    help="folder for the runs' episodes.csv and RSS records (default: a new temporary folder)")
    ap.add_argument("--json", type=Path, default=None, help="also write every figure to this JSON file")
    a = ap.parse_args(argv)
    if a.episodes < 1 or a.overhead_tasks < 1 or min(a.workers) < 1:
        ap.error("--episodes, --overhead-tasks and --workers must be >= 1")
    try:
        ray = import_ray("this benchmark")
    except RayMissingError as exc:
        print(exc, file=sys.stderr)
        return 2
    if ray.is_initialized():
        ray.shutdown()
    tmp = a.out or Path(tempfile.mkdtemp(prefix="mopor-ray-scaling-"))
    tmp.mkdir(parents=True, exist_ok=True)
    load0 = os.getloadavg()
    print(f"machine: {os.cpu_count()} CPUs, load average {load0[0]:.2f} (1 min) at start; ray {ray.__version__}; "
          f"records under {tmp}")
    report: dict = {"cpus": os.cpu_count(), "ray_version": ray.__version__, "load_avg_start": load0,
                    "args": {k: str(v) for k, v in vars(a).items()}}

    if not a.skip_overhead:
        ov = measure_overhead(ray, a.overhead_tasks, a.workers, a.local_overhead, tmp)
        report["overhead"] = ov
        print(f"\noverhead per task ({ov['tasks']} trivial tasks, after a warm-up round of 2 x 0.3 s tasks per "
              "worker; ray.init and worker start apart):")
        print(f"  direct call in this process        {ov['direct_ms_per_task']:8.3f} ms/task")
        for w, r in ov["ray"].items():
            print(f"  ray, {w} worker{'s' * (w > 1)}                      {r['ms_per_task']:8.3f} ms/task "
                  f"(overhead {r['overhead_ms_per_task']:.3f} ms; {r['tasks_per_s']:.0f} tasks/s; "
                  f"ray.init {r['ray_init_s']:.1f} s, warm-up round {r['warmup_s']:.1f} s; "
                  f"worker peak RSS {_fmt_mib(r['worker_peak_rss_mib'])} without simulator)")
        for w, r in ov["local"].items():
            print(f"  local processes, {w} worker{'s' * (w > 1)}          {r['ms_per_task']:8.3f} ms/task "
                  f"(incl. starting the processes)")

    if not a.skip_episodes:
        ep = measure_episodes(ray, a, tmp)
        report["episodes"] = ep
        print(f"\nreal episodes: {a.episodes} x method {a.method!r} on {a.split} (seed {a.seed}, "
              f"camera {a.camera}), run_eval(backend='ray'), cold workers:")
        for w, r in ep.items():
            peaks = r["worker_peak_rss_mib"]
            rss = (f"peak RSS per worker max {_fmt_mib(max(peaks))}, mean {_fmt_mib(statistics.fmean(peaks))} "
                   f"over {len(peaks)} process{'es' * (len(peaks) > 1)}") if peaks else "no RSS record"
            print(f"  ray, {w} worker{'s' * (w > 1)}: {r['episodes_per_min']:.2f} episodes/min "
                  f"({r['episodes']} in {r['run_s']:.1f} s, {r['succeeded']} succeeded; ray.init {r['ray_init_s']:.1f} s "
                  f"not counted); mean episode {r['mean_episode_wall_s']:.1f} s in its worker; {rss}")
            for e in r["errors"][:3]:
                print(f"    error: {e}")
        ws = sorted(ep)
        if len(ws) > 1 and a.episodes < 2 * ws[-1]:
            print(f"  note: {a.episodes} episode{'s' * (a.episodes > 1)} cannot keep {ws[-1]} workers busy "
                  f"(use --episodes {2 * ws[-1]} or more): the ratio below is not a scaling figure")
        if len(ws) > 1:
            base = ep[ws[0]]["episodes_per_min"]
            for w in ws[1:]:
                sp = ep[w]["episodes_per_min"] / base
                print(f"  speed-up {w} vs {ws[0]} worker{'s' * (ws[0] > 1)}: {sp:.2f}x "
                      f"(ideal {w / ws[0]:.0f}x; {sp / (w / ws[0]):.0%} parallel efficiency)")
                report.setdefault("speedup", {})[f"{w}_vs_{ws[0]}"] = sp

    load1 = os.getloadavg()
    report["load_avg_end"] = load1
    print(f"\nload average {load1[0]:.2f} (1 min) at the end; other processes on these CPUs change the figures")
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(report, indent=2, default=str))
        print(f"wrote {a.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
