"""Faults during a run lose no finished row: the driver SIGKILLed at random points and resumed,
a torn last record, a disk that fills (or a file that turns unwritable) mid-run, a local
worker process killed while it runs an episode.

The episodes are stand-ins (``mopor_eval_fakes``): no simulator. Each check compares the final
``episodes.csv`` with one clean run: the same keys once each, the same values (timings aside).
"""

from __future__ import annotations

import errno
import functools
import math
import os
import random
import signal
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import pytest
from mopor_eval_fakes import block_on_index, fake_row, recorded_row

from mopor_maniskill.cli import main as mopor
from mopor_maniskill.core.status import failure_codes
from mopor_maniskill.eval import driver, results
from mopor_maniskill.eval.driver import EvalRun, EvalRunFailed, run_eval
from mopor_maniskill.eval.results import ResultsWriter, read_rows
from mopor_maniskill.eval.task import EvalConfig

METHODS = ("ours", "oracle")
SPLIT = "multi-10-po"
# not compared: the timings, and the commit a row names (a commit made while the test runs
# changes it between the clean run and the killed ones)
NOT_COMPARED = {"perception_s", "planning_s", "skills_s", "wall_s", "git_sha"}
HERE = Path(__file__).resolve().parent


def _run(out: Path, episodes: int, **kw) -> EvalRun:
    kw.setdefault("workers", 0)
    return EvalRun(METHODS, (SPLIT,), episodes, 7, out, EvalConfig(camera=64), progress=False, **kw)


def _values(row) -> dict:
    return {k: ("nan" if isinstance(v, float) and math.isnan(v) else v)
            for k, v in row.to_dict().items() if k not in NOT_COMPARED}


def _table(path: Path) -> dict:
    rows = read_rows(path)
    keys = [r.key for r in rows]
    assert len(keys) == len(set(keys)), "a key written twice"
    return {r.key: _values(r) for r in rows}


@pytest.fixture
def clean(tmp_path) -> callable:
    """The table of one uninterrupted run of ``episodes`` episodes."""
    def table(episodes: int) -> dict:
        out = tmp_path / f"clean-{episodes}"
        if not out.exists():
            run_eval(_run(out, episodes), fn=fake_row)
        return _table(out / "episodes.csv")
    return table


# ------------------------------------------------------------------------------------ kill -9


_DRIVER = """
import functools, sys
from pathlib import Path
sys.path.insert(0, {here!r})
from mopor_eval_fakes import slow_row
from mopor_maniskill.eval.driver import EvalRun, run_eval
from mopor_maniskill.eval.task import EvalConfig
if __name__ == "__main__":  # the spawned workers import this file as their __main__
    run = EvalRun({methods!r}, ({split!r},), {episodes}, 7, Path({out!r}), EvalConfig(camera=64),
                  workers={workers}, resume=True, progress=False)
    run_eval(run, fn=functools.partial(slow_row, {delay}))
"""


def _complete_rows(csv: Path) -> int:
    if not csv.exists():
        return -1
    return max(0, csv.read_bytes().count(b"\n") - 1)


@pytest.mark.slow
@pytest.mark.parametrize("workers", [0, 2])
def test_driver_killed_at_random_points_then_resumed_loses_and_repeats_no_row(tmp_path, clean, workers):
    """``kill -9`` of the driver (episodes in-process, or in two worker processes left orphaned)
    at seeded random moments, each after a random number of rows and a random fraction of the
    next episode; every partial file holds only whole clean rows, and resuming after the last
    kill gives the clean run."""
    episodes, delay = 6, 0.05
    out = tmp_path / "run"
    csv = out / "episodes.csv"
    want = clean(episodes)
    script = tmp_path / "driver.py"
    script.write_text(_DRIVER.format(here=str(HERE), methods=METHODS, split=SPLIT, episodes=episodes,
                                     out=str(out), workers=workers, delay=delay))
    rng = random.Random(25)
    kills = 0
    for _ in range(3):
        at_rows, extra = rng.randint(0, 3), rng.uniform(0.0, delay)
        log = open(tmp_path / "driver.log", "w")  # noqa: SIM115 - closed in finally
        proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.DEVNULL, stderr=log)
        try:
            start = _complete_rows(csv)
            deadline = time.monotonic() + 600  # a driver's start-up is slow on a loaded machine
            while proc.poll() is None and _complete_rows(csv) < max(start, 0) + at_rows + 1:
                assert time.monotonic() < deadline, (tmp_path / "driver.log").read_text()
                time.sleep(0.005)
            time.sleep(extra)
            if proc.poll() is None:
                os.kill(proc.pid, signal.SIGKILL)
                kills += 1
        finally:
            proc.wait(120)
            log.close()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a torn last record is reported and skipped
            got = _table(csv)
        assert all({c: v for c, v in got[k].items() if c != "oracle_ttl_m"}
                   == {c: v for c, v in want[k].items() if c != "oracle_ttl_m"} for k in got)
    assert kills >= 1
    rows = run_eval(_run(out, episodes, resume=True), fn=fake_row)
    assert len(rows) == len(want)
    assert _table(csv) == want


def test_a_torn_last_record_is_dropped_and_its_episode_rerun_on_resume(tmp_path, clean):
    """A kill while a record was being written leaves part of it: resume cuts it and runs that
    (episode, method) again, and only that one."""
    out, ran = tmp_path / "run", tmp_path / "ran"
    ran.mkdir()
    run_eval(_run(out, 2), fn=fake_row)
    csv = out / "episodes.csv"
    data = csv.read_bytes()
    last = data.rstrip(b"\n").rfind(b"\n") + 1
    csv.write_bytes(data[: last + (len(data) - last) // 2])  # half of the last record
    with pytest.warns(UserWarning):  # the torn record is reported and skipped
        torn_key = set(clean(2)) - {r.key for r in read_rows(csv)}
    assert len(torn_key) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run_eval(_run(out, 2, resume=True), fn=functools.partial(recorded_row, str(ran)))
    (split, _, index, method), = torn_key
    assert [p.name for p in ran.iterdir()] == [f"{split}-{index}-{method}.started"]
    assert _table(csv) == clean(2)


# ------------------------------------------------------------------------------------ disk full


@pytest.fixture
def writes_fail_after(monkeypatch):
    """Make the ``k``-th and later ``ResultsWriter.write`` calls raise ``OSError(code)``."""
    def arm(k: int, code: int):
        real = ResultsWriter.write
        calls = {"n": 0}

        def write(self, row):
            calls["n"] += 1
            if calls["n"] > k:
                raise OSError(code, os.strerror(code), str(self.path))
            return real(self, row)
        monkeypatch.setattr(ResultsWriter, "write", write)
    return arm


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EROFS, errno.EACCES],
                         ids=["disk-full", "read-only", "unwritable"])
def test_a_write_failing_mid_run_stops_it_with_one_line_and_keeps_the_rows(tmp_path, capsys, monkeypatch,
                                                                          writes_fail_after, clean, code):
    want = clean(3)
    monkeypatch.setattr(driver, "run_task", fake_row)
    writes_fail_after(3, code)
    out = tmp_path / "run"
    rc = mopor(["eval", "--methods", *METHODS, "--split", SPLIT, "--episodes", "3", "--seed", "7",
                "--camera", "64", "--workers", "0", "--no-progress", "--out", str(out)])
    assert rc == 1
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "episodes.csv" in err[0], err
    got = _table(out / "episodes.csv")
    assert len(got) == 3 and all(_values_but_oracle(got[k]) == _values_but_oracle(want[k]) for k in got)
    monkeypatch.undo()  # the disk has room again
    run_eval(_run(out, 3, resume=True), fn=fake_row)
    assert _table(out / "episodes.csv") == want


def _values_but_oracle(d: dict) -> dict:
    return {c: v for c, v in d.items() if c != "oracle_ttl_m"}


class _FullDisk:
    """``os`` for :mod:`mopor_maniskill.eval.results`: the ``k``-th and later writes put half
    their bytes on disk, then fail with ENOSPC."""

    def __init__(self, k: int):
        self.k = k

    def write(self, fd, data):
        if self.k <= 0:
            os.write(fd, bytes(data[: max(1, len(data) // 2)]))
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.k -= 1
        return os.write(fd, data)

    def __getattr__(self, name):
        return getattr(os, name)


def test_a_write_that_fails_half_way_leaves_whole_records_only(tmp_path, monkeypatch):
    from mopor_maniskill.eval.task import EvalTask

    rows = [fake_row(EvalTask(SPLIT, 7, i, "ours")) for i in range(4)]
    csv = tmp_path / "episodes.csv"
    monkeypatch.setattr(results, "os", _FullDisk(1 + 2))  # the header and two rows
    with ResultsWriter(csv) as w:
        w.write(rows[0])
        w.write(rows[1])
        with pytest.raises(OSError) as exc:
            w.write(rows[2])
        assert exc.value.errno == errno.ENOSPC and exc.value.filename == str(csv)
    monkeypatch.undo()
    assert csv.read_bytes().endswith(b"\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no torn record to skip
        assert read_rows(csv) == rows[:2]
    with ResultsWriter(csv) as w:  # appending goes on after the last whole record
        w.write(rows[3])
    assert read_rows(csv) == [rows[0], rows[1], rows[3]]


def test_run_eval_raises_run_failed_when_the_csv_cannot_be_written(tmp_path, writes_fail_after):
    writes_fail_after(0, errno.ENOSPC)
    with pytest.raises(EvalRunFailed):
        run_eval(_run(tmp_path / "run", 1), fn=fake_row)
    assert read_rows(tmp_path / "run" / "episodes.csv") == []


# ------------------------------------------------------------------------------------ worker killed


def _kill_when_started(marker_dir: Path, n: int, stop: threading.Event) -> list[int]:
    """Thread body: SIGKILL each of the ``n`` worker processes that write a pid file into
    ``marker_dir`` (while they run an episode); returns the pids killed."""
    killed: list[int] = []

    def loop():
        while len(killed) < n and not stop.is_set():
            for p in marker_dir.glob("*.pid"):
                pid = int(p.read_text())
                if pid not in killed:
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
            time.sleep(0.01)
    threading.Thread(target=loop, daemon=True).start()
    return killed


@pytest.mark.parametrize("max_retries", [0, 1])
def test_a_local_worker_killed_during_an_episode(tmp_path, clean, max_retries):
    """Both episode-1 tasks' workers are SIGKILLed from outside while they run: with a retry the
    run equals a clean one; without, those rows are ``worker_failed`` and every other row is
    there and unchanged. The run ends either way."""
    marker = tmp_path / "markers"
    marker.mkdir()
    stop = threading.Event()
    killed = _kill_when_started(marker, 2, stop)
    out = tmp_path / "run"
    try:
        run_eval(_run(out, 3, workers=2, max_retries=max_retries),
                 fn=functools.partial(block_on_index, 1, str(marker)))
    finally:
        stop.set()
    assert len(killed) == 2
    got, want = _table(out / "episodes.csv"), clean(3)
    assert got.keys() == want.keys()
    for k, r in got.items():
        if k[2] == 1 and max_retries == 0:
            assert not r["success"] and failure_codes(r["error"]) == ["worker_failed"]
        else:
            assert _values_but_oracle(r) == _values_but_oracle(want[k])
