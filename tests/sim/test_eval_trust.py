"""``mopor eval`` on a real episode: result files with the usual mode, a resume with another
camera refused before any episode runs, a worker killed inside an episode recorded as
``worker_failed`` (the run ends, exit 1: its only row failed for an internal error).

One oracle episode of single-room-5 at 64 px (the oracle needs no detection). The simulator-free
versions of these checks, with stand-in episodes, are in tests/unit/eval/test_eval_trust.py and
test_eval_faults.py.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import stat
import threading
import time
from pathlib import Path

import pytest

from mopor_maniskill.cli import main as mopor
from mopor_maniskill.core.status import failure_codes
from mopor_maniskill.eval.driver import EvalRun, EvalRunFailed, run_eval
from mopor_maniskill.eval.results import read_rows
from mopor_maniskill.eval.task import EvalConfig

pytestmark = [pytest.mark.sim, pytest.mark.slow]

SPLIT, SEED = "single-room-5", 11


def _args(out: Path, *extra: str) -> list[str]:
    return ["eval", "--methods", "oracle", "--split", SPLIT, "--episodes", "1", "--seed", str(SEED),
            "--camera", "64", "--workers", "1", "--no-progress", "--out", str(out), *extra]


def _snapshot(root: Path) -> dict:
    return {str(p.relative_to(root)): (p.read_bytes(), p.stat().st_mode, p.stat().st_mtime_ns)
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("trust") / "run"
    old = os.umask(0o022)
    try:
        rc = mopor(_args(out))
    finally:
        os.umask(old)
    return out, rc


def test_a_real_run_writes_its_files_with_the_umask_mode(cli_run):
    out, rc = cli_run
    assert rc == 0
    modes = {p.name: stat.S_IMODE(p.stat().st_mode) for p in out.iterdir()}
    assert {"episodes.csv", "summary.csv", "summary.md", "run.json"} <= set(modes)
    assert modes == dict.fromkeys(modes, 0o644), {k: oct(v) for k, v in modes.items()}


def test_resume_with_another_camera_is_refused_and_with_the_same_settings_runs_nothing(cli_run, capsys):
    out, _ = cli_run
    capsys.readouterr()
    before = _snapshot(out)
    assert mopor(_args(out, "--resume", "--camera", "96")) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "--camera" in err[0], err
    assert _snapshot(out) == before
    rows = read_rows(out / "episodes.csv")
    assert mopor(_args(out, "--resume")) == 0  # nothing left to run: the same row
    assert read_rows(out / "episodes.csv") == rows


def _kill_inside_the_episode(stop: threading.Event, killed: list) -> None:
    """SIGKILL the eval worker once it has loaded the simulator (only ``run_task`` imports
    SAPIEN, so the episode is under way)."""
    while not stop.is_set():
        for child in mp.active_children():
            if child.name != "mopor-eval-worker":
                continue
            try:
                maps = Path(f"/proc/{child.pid}/maps").read_text()
            except OSError:
                continue
            if "sapien" in maps:
                os.kill(child.pid, signal.SIGKILL)
                killed.append(child.pid)
                return
        time.sleep(0.05)


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="reads /proc/PID/maps")
def test_a_worker_killed_inside_a_real_episode_is_a_worker_failed_row(tmp_path):
    stop, killed = threading.Event(), []
    threading.Thread(target=_kill_inside_the_episode, args=(stop, killed), daemon=True).start()
    out = tmp_path / "run"
    run = EvalRun(("oracle",), (SPLIT,), 1, SEED, out, EvalConfig(camera=64), workers=1, max_retries=0,
                  progress=False)
    try:
        with pytest.raises(EvalRunFailed):  # its only row failed for an internal error
            run_eval(run)
    finally:
        stop.set()
    assert len(killed) == 1
    (row,) = read_rows(out / "episodes.csv")
    assert not row.success and failure_codes(row.error) == ["worker_failed"]
