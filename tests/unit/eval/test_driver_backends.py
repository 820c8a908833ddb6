"""``run_eval`` (the driver, the only CSV writer) on the local and a real local Ray backend:
the same episodes.csv and summaries, the same resume and merge semantics, a killed worker
loses no finished row; ``mopor eval --backend ray`` without Ray says how to install it.

The task function is a stand-in for ``run_task`` (``mopor_eval_fakes``): no simulator here.
"""

from __future__ import annotations

import csv
import functools
import math
import sys

import pytest
from mopor_eval_fakes import fake_row, recorded_row, sigkill_once_on_index

from mopor_maniskill.cli import main as mopor
from mopor_maniskill.eval.driver import EvalRun, EvalRunError, run_eval
from mopor_maniskill.eval.merge import merge_runs
from mopor_maniskill.eval.results import read_rows
from mopor_maniskill.eval.rows import COLUMNS
from mopor_maniskill.eval.task import EvalConfig

METHODS = ("ours", "oracle")
TIMINGS = {"perception_s", "planning_s", "skills_s", "wall_s"}


def _run(out, backend="local", episodes=3, fn=fake_row, **kw) -> EvalRun:
    workers = kw.pop("workers", 2)
    return EvalRun(METHODS, ("multi-10-po",), episodes, 7, out, EvalConfig(camera=64), workers=workers,
                   backend=backend, progress=False, **kw), fn


def _eval(out, backend="local", episodes=3, fn=fake_row, **kw):
    run, fn = _run(out, backend, episodes, fn, **kw)
    return run_eval(run, fn=fn)


def _table(path, ignore=TIMINGS) -> dict:
    """episodes.csv as {key: {column: text}} without the timing columns."""
    return {r.key: {c: v for c, v in r.to_dict().items() if c not in ignore} for r in read_rows(path)}


def _summary(path) -> list[dict]:
    with open(path, encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _same_summary(a, b) -> bool:
    """Same summary records; numbers equal up to float summation order."""
    if len(a) != len(b) or any(x.keys() != y.keys() for x, y in zip(a, b, strict=True)):
        return False
    for x, y in zip(a, b, strict=True):
        for k in x:
            try:
                fx, fy = float(x[k]), float(y[k])
            except ValueError:
                if x[k] != y[k]:
                    return False
                continue
            if not (math.isclose(fx, fy, rel_tol=1e-9, abs_tol=1e-12) or (math.isnan(fx) and math.isnan(fy))):
                return False
    return True


def _eq_nan(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(
        a[k] == b[k] or (isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k])) for k in a)


def _same_tables(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(_eq_nan(a[k], b[k]) for k in a)


@pytest.mark.ray
def test_ray_run_writes_the_same_csv_and_summary_as_local(ray_runtime, tmp_path):
    local = _eval(tmp_path / "local")
    ray_rows = _eval(tmp_path / "ray", backend="ray")
    assert len(local) == len(ray_rows) == 6
    a, b = _table(tmp_path / "local" / "episodes.csv"), _table(tmp_path / "ray" / "episodes.csv")
    assert _same_tables(a, b)
    assert all(not math.isnan(r["oracle_ttl_m"]) for r in b.values())  # filled by the driver
    assert _same_summary(_summary(tmp_path / "local" / "summary.csv"), _summary(tmp_path / "ray" / "summary.csv"))
    header = (tmp_path / "ray" / "episodes.csv").read_text(encoding="utf-8").splitlines()[0]
    assert header == ",".join(COLUMNS)
    for d in ("local", "ray"):
        assert {"summary.md", "ttl_vs_objects.png", "run.json"} <= {p.name for p in (tmp_path / d).iterdir()}


@pytest.mark.parametrize("backend", ["local", pytest.param("ray", marks=pytest.mark.ray)])
def test_resume_skips_finished_rows(backend, request, tmp_path):
    """A run of episodes 0-1 ('interrupted'), resumed for 0-2 on ``backend``: only episode 2 runs,
    the result equals one uninterrupted run, and without --resume the run refuses to start."""
    if backend == "ray":
        request.getfixturevalue("ray_runtime")
    out, ran = tmp_path / "run", tmp_path / "ran"
    ran.mkdir()
    _eval(out, episodes=2)
    with pytest.raises(EvalRunError, match="--resume"):
        _eval(out, backend=backend)
    rows = _eval(out, backend=backend, fn=functools.partial(recorded_row, str(ran)), resume=True)
    assert sorted(p.name for p in ran.iterdir()) == ["multi-10-po-2-oracle.started", "multi-10-po-2-ours.started"]
    assert len(rows) == 6
    _eval(tmp_path / "whole")
    assert _same_tables(_table(out / "episodes.csv"), _table(tmp_path / "whole" / "episodes.csv"))
    # nothing left to do: a second resume runs no task
    for p in ran.iterdir():
        p.unlink()
    assert len(_eval(out, backend=backend, fn=functools.partial(recorded_row, str(ran)), resume=True)) == 6
    assert not list(ran.iterdir())


@pytest.mark.ray
def test_shards_on_ray_and_local_merge_into_one_run(ray_runtime, tmp_path):
    _eval(tmp_path / "s0", backend="ray", shard=(0, 2))
    _eval(tmp_path / "s1", backend="local", shard=(1, 2))
    n0, n1 = (len(read_rows(tmp_path / s / "episodes.csv")) for s in ("s0", "s1"))
    assert n0 + n1 == 6 and n0 and n1
    merged = merge_runs([tmp_path / "s0", tmp_path / "s1"], tmp_path / "merged")
    assert len(merged) == 6
    _eval(tmp_path / "whole")
    whole = _table(tmp_path / "whole" / "episodes.csv")
    assert _same_tables(_table(tmp_path / "merged" / "episodes.csv"), whole)
    # the command line the README gives: mopor eval merge DIR... --out DIR
    assert mopor(["eval", "merge", str(tmp_path / "s0"), str(tmp_path / "s1"), "--out", str(tmp_path / "cli")]) == 0
    assert _same_tables(_table(tmp_path / "cli" / "episodes.csv"), whole)


@pytest.mark.ray
def test_ray_worker_killed_mid_run_loses_no_finished_row(ray_runtime, tmp_path):
    """Episode 1's workers are SIGKILLed: with retries the run equals a clean one; without, those
    two rows are failed with the reason and every other row is there and unchanged."""
    fn = functools.partial(sigkill_once_on_index, 1, str(tmp_path / "m1"))
    (tmp_path / "m1").mkdir()
    _eval(tmp_path / "retried", backend="ray", fn=fn, max_retries=1)
    _eval(tmp_path / "clean")
    clean = _table(tmp_path / "clean" / "episodes.csv")
    assert _same_tables(_table(tmp_path / "retried" / "episodes.csv"), clean)

    fn = functools.partial(sigkill_once_on_index, 1, str(tmp_path / "m0"))
    (tmp_path / "m0").mkdir()
    _eval(tmp_path / "failed", backend="ray", fn=fn, max_retries=0)
    got = _table(tmp_path / "failed" / "episodes.csv")
    assert got.keys() == clean.keys()
    for k, r in got.items():
        if k[2] == 1:
            assert not r["success"] and "ray worker process died (after 1 attempt)" in r["error"]
        else:
            keep = {c for c in r if c != "oracle_ttl_m"}
            assert _eq_nan({c: r[c] for c in keep}, {c: clean[k][c] for c in keep})


def test_missing_ray_exit_code_2_and_nothing_written(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now raises ImportError
    out = tmp_path / "run"
    rc = mopor(["eval", "--methods", "oracle", "--split", "multi-10-po", "--episodes", "1", "--backend", "ray",
                "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "needs Ray" in err and "pip install -e '.[ray]'" in err
    assert not out.exists()  # a later run (after installing Ray) starts clean, no --resume needed
    with pytest.raises(ImportError, match="pip install"):
        run_eval(_run(out, backend="ray")[0], fn=fake_row)
    with pytest.raises(ValueError, match="unknown backend"):
        run_eval(_run(out, backend="dask")[0], fn=fake_row)
    assert not out.exists()

