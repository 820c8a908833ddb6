"""Run many :class:`~mopor_maniskill.eval.task.EvalTask` s: local worker processes or Ray.

One entry point, :func:`run_tasks`. Whatever the backend, each finished
:class:`~mopor_maniskill.eval.rows.EpisodeRow` is handed to ``on_row`` *in the calling (driver)
process* as soon as it arrives (in completion order, not task order), so the driver stays the
only writer of the CSV and a run that is interrupted keeps every row already delivered.

Exactly one row per task comes back, always:

- ``fn`` returns a row: delivered as is.
- ``fn`` raises (``run_task`` never does; a custom ``fn`` may): a failed row (``success`` False,
  the exception in ``error``); not retried, an exception is deterministic.
- the worker process dies (segfault, ``os._exit``, SIGKILL, out of memory): the task is retried
  in a fresh process up to ``max_retries`` times, then a failed row whose ``error`` says how the
  worker died. The run always completes.

Backends:

``local`` (default)
    ``workers`` child processes (multiprocessing *spawn* context, so no simulator or CUDA state
    is forked), each running one task at a time, ``torch.set_num_threads(config.torch_threads)``
    (1 by default: one core per simulator process). ``workers=1`` also runs in one child process,
    so a crash of the simulator never takes the driver down and is retried like any other.
    ``workers=0`` runs in the driver process itself, serially (for debugging with pdb; no crash
    isolation and no retries).
``ray``
    One Ray task per EvalTask (``num_cpus=1``, Ray ``max_retries=max_retries`` for worker
    crashes), gathered with ``ray.wait`` as they complete. Uses an already initialised Ray if
    there is one (and leaves it running), else ``ray.init(address=address)`` for an existing
    cluster or a local ``ray.init(num_cpus=workers)``, shut down at the end. Ray is an optional
    dependency (``pip install -e .[ray]``), imported only here and only when chosen.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing as mp
import os
import signal
import sys
import traceback
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import fields
from multiprocessing.connection import wait as mp_wait

from mopor_maniskill.core.status import EpisodeFailure, tagged
from mopor_maniskill.ray_support import RayMissingError, import_ray, install_hint, ray_runtime

from .rows import EpisodeRow
from .task import EvalTask, config_hash, run_task

__all__ = ["BACKENDS", "RAY_INSTALL_HINT", "RayMissingError", "check_backend", "failed_row", "run_tasks"]

BACKENDS = ("local", "ray")

RAY_FEATURE = "the 'ray' backend"
RAY_INSTALL_HINT = install_hint(RAY_FEATURE)

TaskFn = Callable[[EvalTask], EpisodeRow]


# ------------------------------------------------------------------------------------ rows


def episode_id_of(task: EvalTask) -> str:
    """The id the benchmark generator gives this task's episode (or the given spec's own id)."""
    if task.episode and task.episode.get("episode_id"):
        return str(task.episode["episode_id"])
    return f"{task.split}-s{int(task.seed)}-{int(task.index):04d}"


def failed_row(task: EvalTask, reason: str) -> EpisodeRow:
    """A row for a task that produced none: what the task says is filled, counts are 0, metrics
    NaN, ``success`` False and ``error`` = ``reason`` headed by ``[worker_failed]``."""
    known = {"episode_id": episode_id_of(task), "split": task.split, "method": task.method,
             "seed": int(task.seed), "episode_index": int(task.index), "success": False,
             "error": tagged(EpisodeFailure.WORKER_FAILED, reason or "failed"), "config_hash": config_hash(task.config),
             "git_sha": task.git_sha}
    values = {}
    for f in fields(EpisodeRow):
        if f.name in known:
            values[f.name] = known[f.name]
        elif f.type == "float":
            values[f.name] = math.nan
        elif f.type == "int":
            values[f.name] = 0
        elif f.type == "bool":
            values[f.name] = False
        else:
            values[f.name] = ""
    return EpisodeRow(**values)


def _exception_reason(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}".strip()


def _exit_reason(exitcode: int | None) -> str:
    if exitcode is None:
        return "worker process died"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"worker process killed by {name}"
    return f"worker process exited with code {exitcode}"


def _set_threads(task: EvalTask, worker: bool) -> None:
    """``config.torch_threads`` intra-op threads for torch in this process.

    If torch is not imported yet, a worker process sets ``OMP_NUM_THREADS``/``MKL_NUM_THREADS``
    so that torch starts with that many threads when ``fn`` imports it (importing torch here
    would add seconds to every process start); once it is imported, ``torch.set_num_threads``.
    """
    n = max(1, int(getattr(task.config, "torch_threads", 1) or 1))
    torch = sys.modules.get("torch")
    if torch is not None:
        if torch.get_num_threads() != n:
            torch.set_num_threads(n)
    elif worker:
        os.environ["OMP_NUM_THREADS"] = os.environ["MKL_NUM_THREADS"] = str(n)


def _call(fn: TaskFn, task: EvalTask, worker: bool = True) -> EpisodeRow:
    """Run ``fn`` on ``task`` in this process; an exception becomes a failed row."""
    try:
        _set_threads(task, worker)
        row = fn(task)
        if not isinstance(row, EpisodeRow):
            return failed_row(task, f"task function returned {type(row).__name__}, not EpisodeRow")
        return row
    except Exception as exc:  # noqa: BLE001 - a failing task is a row, never a crashed run
        return failed_row(task, _exception_reason(exc) + "\n" + traceback.format_exc(limit=8))


def _progress_bar(total: int, backend: str, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=f"eval[{backend}]", unit="ep", file=sys.stderr,
                disable=not enabled, dynamic_ncols=True, smoothing=0.1)


# ------------------------------------------------------------------------------------ public


def check_backend(backend: str) -> None:
    """Fail now, before any work or output, on an unknown ``backend`` (``ValueError``) or on
    ``"ray"`` without Ray installed (:class:`RayMissingError`, saying how to install it)."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    if backend == "ray":
        import_ray(RAY_FEATURE)


def run_tasks(tasks: Sequence[EvalTask], *, backend: str = "local", workers: int = 1,
              on_row: Callable[[EpisodeRow], None], fn: TaskFn = run_task,
              address: str | None = None, max_retries: int = 1, progress: bool = True) -> int:
    """Run every task with ``fn`` and hand each resulting row to ``on_row`` (driver process,
    completion order). Returns the number of rows delivered (always ``len(tasks)``).

    ``fn`` must be picklable (a module-level function, or a ``functools.partial`` of one).
    ``max_retries`` is how many times a task whose worker *died* is run again. ``address`` (Ray
    only) names an existing Ray cluster (``"auto"``, ``"ray://host:10001"``). If ``on_row``
    raises, the workers are stopped and the exception propagates.
    """
    tasks = list(tasks)
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    if max_retries < 0:
        raise ValueError("max_retries must be >= 0")
    if workers < 0 or (backend == "ray" and workers < 1 and address is None):
        raise ValueError(f"workers must be >= 1 (got {workers})")
    if not tasks:
        return 0
    if backend == "ray":
        return _run_ray(tasks, workers, on_row, fn, address, max_retries, progress)
    if workers == 0:
        return _run_inprocess(tasks, on_row, fn, progress)
    return _run_local(tasks, workers, on_row, fn, max_retries, progress)


# ------------------------------------------------------------------------------------ in-process


def _run_inprocess(tasks, on_row, fn, progress) -> int:
    with _progress_bar(len(tasks), "inproc", progress) as bar:
        for task in tasks:
            on_row(_call(fn, task, worker=False))
            bar.update(1)
    return len(tasks)


# ------------------------------------------------------------------------------------ local


def _worker_main(conn, fn: TaskFn) -> None:
    """Child process: receive (job id, task), send back (job id, row) until told to stop."""
    try:
        while True:
            try:
                msg = conn.recv()
            except (EOFError, OSError):
                return
            if msg is None:
                return
            job, task = msg
            conn.send((job, _call(fn, task)))
    except KeyboardInterrupt:
        return


class _Slot:
    """One child process and the job it is running (``None``: idle)."""

    def __init__(self, ctx, fn: TaskFn):
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=_worker_main, args=(child, fn), daemon=True,
                                name="mopor-eval-worker")
        self.proc.start()
        child.close()
        self.job: tuple[int, int] | None = None  # (task index, attempt)

    def stop(self, timeout: float = 5.0) -> None:
        try:
            if self.proc.is_alive():
                self.conn.send(None)
        except (OSError, BrokenPipeError, ValueError):
            pass
        self.proc.join(timeout)
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join(2.0)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join(1.0)
        self.conn.close()


def _run_local(tasks, workers, on_row, fn, max_retries, progress) -> int:
    ctx = mp.get_context("spawn")
    queue: deque[tuple[int, int]] = deque((i, 0) for i in range(len(tasks)))
    slots: list[_Slot] = []
    done = 0
    try:
        with _progress_bar(len(tasks), "local", progress) as bar:
            slots = [_Slot(ctx, fn) for _ in range(min(workers, len(tasks)))]
            while done < len(tasks):
                for i, s in enumerate(slots):
                    if s.job is not None or not queue:
                        continue
                    if not s.proc.is_alive():  # died idle, or after a crash: a fresh process
                        s.stop(0.0)
                        slots[i] = s = _Slot(ctx, fn)
                    s.job = queue.popleft()
                    try:
                        s.conn.send((s.job[0], tasks[s.job[0]]))
                    except (OSError, ValueError):
                        pass  # it died before taking the job: handled as a crash below
                busy = [s for s in slots if s.job is not None]
                ready = set(mp_wait([s.conn for s in busy] + [s.proc.sentinel for s in busy]))
                for s in busy:
                    if s.conn not in ready and s.proc.sentinel not in ready:
                        continue
                    row = None
                    if s.conn.poll():
                        try:
                            _, row = s.conn.recv()
                        except (EOFError, OSError):
                            row = None
                    idx, attempt = s.job
                    s.job = None
                    if row is None:  # the worker died holding the job
                        s.proc.join(5.0)
                        reason = _exit_reason(s.proc.exitcode)
                        s.stop(0.5)
                        if attempt < max_retries:
                            queue.appendleft((idx, attempt + 1))
                            bar.write(f"[eval] {tasks[idx].key}: {reason}; "
                                      f"retry {attempt + 1}/{max_retries}", file=sys.stderr)
                            continue
                        n = attempt + 1
                        row = failed_row(tasks[idx], f"{reason} (after {n} attempt{'s' * (n > 1)})")
                    on_row(row)
                    done += 1
                    bar.update(1)
    finally:
        for s in slots:
            s.stop(2.0 if done == len(tasks) else 0.5)
    return done


# ------------------------------------------------------------------------------------ ray


def _ray_entry(fn: TaskFn, task: EvalTask) -> EpisodeRow:
    """Body of one Ray task (runs in a Ray worker process)."""
    return _call(fn, task)


def _ray_error_reason(ray, exc: BaseException, max_retries: int) -> str:
    n = max_retries + 1
    attempts = f" (after {n} attempt{'s' * (n > 1)})"
    oom = getattr(ray.exceptions, "OutOfMemoryError", None)
    if oom is not None and isinstance(exc, oom):
        return f"ray worker killed for memory{attempts}: {exc}"
    crashed = (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError,
               ray.exceptions.LocalRayletDiedError)
    if isinstance(exc, crashed):
        return f"ray worker process died{attempts} ({type(exc).__name__}): {exc}"
    return f"ray task failed ({type(exc).__name__}): {exc}"


def _run_ray(tasks, workers, on_row, fn, address, max_retries, progress) -> int:
    with ray_runtime(RAY_FEATURE, address=address, num_cpus=workers) as ray:
        return _run_ray_tasks(ray, tasks, on_row, fn, max_retries, progress)


def _run_ray_tasks(ray, tasks, on_row, fn, max_retries, progress) -> int:
    remote = ray.remote(num_cpus=1, max_retries=max_retries, retry_exceptions=False)(_ray_entry)
    done = 0
    refs: dict = {}
    try:
        fn_ref = ray.put(fn)
        refs = {remote.remote(fn_ref, t): i for i, t in enumerate(tasks)}
        pending = list(refs)
        with _progress_bar(len(tasks), "ray", progress) as bar:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1, timeout=None)
                for ref in ready:
                    task = tasks[refs.pop(ref)]
                    try:
                        row = ray.get(ref)
                    except Exception as exc:  # noqa: BLE001 - Ray errors (crash, cancel, ...) become rows
                        row = failed_row(task, _ray_error_reason(ray, exc, max_retries))
                    on_row(row)
                    done += 1
                    bar.update(1)
    finally:
        for ref in refs:  # not delivered: on_row raised or the driver was interrupted
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
    return done
