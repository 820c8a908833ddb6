"""Backends of ``run_tasks``: local worker processes and a real (local) Ray runtime.

The task functions (``mopor_eval_fakes``, picklable by reference) are stand-ins for
``run_task``: they build a row from the task alone, so every backend must deliver exactly the
same rows, or die the ways a simulator worker can.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import sys

import pytest
from mopor_eval_fakes import (
    die_on_index,
    die_once,
    fake_row,
    raise_error,
    sigkill_once_on_index,
    sigkill_self,
    torch_threads_row,
)

from mopor_maniskill.eval.backends import RAY_INSTALL_HINT, RayMissingError, failed_row, run_tasks
from mopor_maniskill.eval.rows import EpisodeRow
from mopor_maniskill.eval.task import EvalConfig, EvalTask

TASKS = [EvalTask("multi-10-po", 7, i, m, EvalConfig(camera=64)) for i in range(3) for m in ("oracle", "ours")]


def _collect(tasks, **kw) -> list[EpisodeRow]:
    rows: list[EpisodeRow] = []
    n = run_tasks(tasks, on_row=rows.append, progress=False, **kw)
    assert n == len(rows) == len(tasks)
    return rows


def _by_key(rows):
    rows = list(rows)
    d = {r.key: r for r in rows}
    assert len(d) == len(rows), "one row per task"
    return d


def _same(a, b) -> bool:
    return all(x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y))
               for x, y in zip(dataclasses.astuple(a), dataclasses.astuple(b), strict=True))


# ------------------------------------------------------------------------------------ local


def test_failed_row_from_task():
    t = EvalTask("multi-10-po", 3, 12, "ours-gt", git_sha="abc")
    r = failed_row(t, "worker process killed by SIGSEGV")
    assert r.key == t.key and r.episode_id == "multi-10-po-s3-0012" and r.git_sha == "abc"
    assert not r.success and r.error == "[worker_failed] worker process killed by SIGSEGV"
    assert r.n_steps == 0 and r.srn != r.srn and r.wall_s != r.wall_s  # NaN
    assert failed_row(dataclasses.replace(t, episode={"episode_id": "x-1"}), "e").episode_id == "x-1"


def test_local_processes_match_inprocess():
    expected = _by_key(fake_row(t) for t in TASKS)
    for workers in (0, 1, 2):
        got = _by_key(_collect(TASKS, backend="local", workers=workers, fn=fake_row))
        assert got.keys() == expected.keys()
        assert all(_same(got[k], expected[k]) for k in expected), workers


def test_workers_use_config_torch_threads():
    tasks = [dataclasses.replace(TASKS[0], config=EvalConfig(torch_threads=1)),
             dataclasses.replace(TASKS[1], config=EvalConfig(torch_threads=2))]
    rows = _by_key(_collect(tasks, backend="local", workers=1, fn=torch_threads_row))
    assert [rows[t.key].n_steps for t in tasks] == [1, 2]


def test_local_retries_a_worker_that_died(tmp_path):
    rows = _collect(TASKS[:4], backend="local", workers=2, fn=functools.partial(die_once, str(tmp_path)),
                    max_retries=1)
    assert all(r.success and r.error == "" for r in rows)
    assert len(list(tmp_path.glob("*.started"))) == 4  # every task died once, then passed


def test_local_always_dying_task_becomes_failed_row():
    rows = _by_key(_collect(TASKS, backend="local", workers=2, fn=functools.partial(die_on_index, 1),
                            max_retries=1))
    bad = [r for r in rows.values() if r.episode_index == 1]
    assert len(bad) == 2 and all(not r.success for r in bad)
    assert all("exited with code 3" in r.error and "after 2 attempts" in r.error for r in bad)
    assert all(r.success for r in rows.values() if r.episode_index != 1)


def test_local_sigkill_and_no_retries():
    rows = _collect(TASKS[:2], backend="local", workers=1, fn=sigkill_self, max_retries=0)
    assert all(not r.success and "SIGKILL" in r.error and "after 1 attempt" in r.error for r in rows)


def test_exception_is_a_failed_row_not_a_retry():
    for workers in (0, 2):
        rows = _collect(TASKS[:3], backend="local", workers=workers, fn=raise_error)
        assert all(not r.success and "RuntimeError: boom in the task" in r.error for r in rows)


def test_on_row_error_propagates_and_stops_workers():
    def on_row(row):
        raise KeyError("writer failed")

    with pytest.raises(KeyError, match="writer failed"):
        run_tasks(TASKS, backend="local", workers=2, fn=fake_row, on_row=on_row, progress=False)
    import multiprocessing as mp

    assert not [p for p in mp.active_children() if p.name == "mopor-eval-worker"]


def test_bad_arguments():
    with pytest.raises(ValueError, match="unknown backend"):
        run_tasks(TASKS, backend="dask", workers=1, on_row=print)
    with pytest.raises(ValueError, match="workers"):
        run_tasks(TASKS, backend="local", workers=-1, on_row=print)
    assert run_tasks([], backend="ray", workers=1, on_row=print) == 0  # nothing to do: no Ray needed


def test_missing_ray_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now raises ImportError
    with pytest.raises(RayMissingError, match=r"pip install -e '\.\[ray\]'") as info:
        run_tasks(TASKS, backend="ray", workers=2, on_row=print, fn=fake_row)
    assert "mopor-maniskill[ray]" in str(info.value) and str(info.value) == RAY_INSTALL_HINT
    assert isinstance(info.value, ImportError)


# ------------------------------------------------------------------------------------ ray


@pytest.mark.ray
def test_ray_starts_and_stops_its_own_runtime():
    ray = pytest.importorskip("ray")
    if ray.is_initialized():
        pytest.skip("a Ray runtime is already running in this process")
    rows = _collect(TASKS[:2], backend="ray", workers=1, fn=fake_row)
    assert all(r.success for r in rows) and not ray.is_initialized()


@pytest.mark.ray
def test_ray_matches_local(ray_runtime):
    local = _by_key(_collect(TASKS, backend="local", workers=2, fn=fake_row))
    ray_rows = _by_key(_collect(TASKS, backend="ray", workers=2, fn=fake_row))
    assert local.keys() == ray_rows.keys()
    assert all(_same(local[k], ray_rows[k]) for k in local)
    assert ray_runtime.is_initialized()  # a runtime it did not start is left running


@pytest.mark.ray
def test_ray_retries_a_worker_that_died(ray_runtime, tmp_path):
    rows = _collect(TASKS[:2], backend="ray", workers=2, fn=functools.partial(die_once, str(tmp_path)),
                    max_retries=1)
    assert all(r.success and r.error == "" for r in rows)
    assert len(list(tmp_path.glob("*.started"))) == 2


@pytest.mark.ray
def test_ray_always_dying_task_becomes_failed_row(ray_runtime):
    tasks = [t for t in TASKS if t.method == "oracle"]
    rows = _by_key(_collect(tasks, backend="ray", workers=2, fn=functools.partial(die_on_index, 1),
                            max_retries=1))
    bad = rows[("multi-10-po", 7, 1, "oracle")]
    assert not bad.success and "ray worker process died" in bad.error and "after 2 attempts" in bad.error
    assert all(r.success for k, r in rows.items() if k[2] != 1)
    rows = _collect(tasks[:1], backend="ray", workers=2, fn=raise_error)
    assert not rows[0].success and "RuntimeError: boom in the task" in rows[0].error


BOTH = ["local", pytest.param("ray", marks=pytest.mark.ray)]


def _runtime_for(backend, request) -> None:
    if backend == "ray":
        request.getfixturevalue("ray_runtime")


@pytest.mark.parametrize("backend", BOTH)
def test_worker_sigkilled_mid_run_is_retried_and_no_row_lost(backend, request, tmp_path):
    """Episode 1's worker is SIGKILLed on its first attempt while the others run: every task
    still gives exactly one row, the killed one from its retry, and the rows match fake_row."""
    _runtime_for(backend, request)
    fn = functools.partial(sigkill_once_on_index, 1, str(tmp_path))
    rows = _by_key(_collect(TASKS, backend=backend, workers=2, fn=fn, max_retries=1))
    expected = _by_key(fake_row(t) for t in TASKS)
    assert rows.keys() == expected.keys() and all(_same(rows[k], expected[k]) for k in expected)
    assert sorted(p.name for p in tmp_path.glob("*.started")) == [
        "multi-10-po-1-oracle.started", "multi-10-po-1-ours.started"]  # killed once each, then passed


@pytest.mark.parametrize("backend", BOTH)
def test_worker_sigkilled_without_retries_is_a_failed_row(backend, request, tmp_path):
    _runtime_for(backend, request)
    fn = functools.partial(sigkill_once_on_index, 1, str(tmp_path))
    rows = _by_key(_collect(TASKS, backend=backend, workers=2, fn=fn, max_retries=0))
    assert len(rows) == len(TASKS)
    bad = [r for r in rows.values() if r.episode_index == 1]
    assert len(bad) == 2 and all(not r.success and "after 1 attempt" in r.error for r in bad)
    died = "ray worker process died" if backend == "ray" else "worker process killed by SIGKILL"
    assert all(died in r.error for r in bad), [r.error for r in bad]
    assert all(_same(r, fake_row(t)) for t in TASKS if t.index != 1 for r in [rows[t.key]])
