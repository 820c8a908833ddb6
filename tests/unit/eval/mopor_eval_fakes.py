"""Picklable stand-ins for ``run_task`` used by the backend and driver tests.

Module-level functions (pickled by reference: workers import this module; ``conftest.py`` puts
this folder on ``sys.path``). Each builds a row from the task alone, so every backend must
deliver exactly the same rows; the others die or fail in the ways a simulator worker can.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import time
from pathlib import Path

from mopor_maniskill.core.status import EpisodeFailure, tagged
from mopor_maniskill.eval.backends import failed_row
from mopor_maniskill.eval.rows import EpisodeRow
from mopor_maniskill.eval.task import EvalTask


def fake_row(task: EvalTask) -> EpisodeRow:
    """A deterministic 'successful' row computed from the task alone."""
    base = failed_row(task, "")
    k = 3 * task.index + (task.method != "oracle")
    return dataclasses.replace(base, success=True, error="", n_objects=10, n_visible=6, n_po=2, n_fo=2,
                               n_steps=k + 1, srn=0.1 * k, eod=0.5, ttl_m=1.5 * task.index + 0.25 * k,
                               traversal_m=2.0 + k, exploration_m=4.0, perception_s=0.01 * k,
                               planning_s=0.02, skills_s=0.03, wall_s=0.25)


def torch_threads_row(task: EvalTask) -> EpisodeRow:
    """Reports the worker's torch intra-op threads in ``n_steps``."""
    import torch

    return dataclasses.replace(fake_row(task), n_steps=torch.get_num_threads())


def _first_attempt(marker_dir: str, task: EvalTask) -> bool:
    """True the first time any process sees ``task`` (a marker file in ``marker_dir``)."""
    marker = Path(marker_dir) / f"{task.split}-{task.index}-{task.method}.started"
    try:
        marker.touch(exist_ok=False)
    except FileExistsError:
        return False
    return True


def die_once(marker_dir: str, task: EvalTask) -> EpisodeRow:
    """Dies (``os._exit``) the first time it sees a task, succeeds the second time."""
    if _first_attempt(marker_dir, task):
        os._exit(1)
    return fake_row(task)


def sigkill_once_on_index(index: int, marker_dir: str, task: EvalTask) -> EpisodeRow:
    """SIGKILLs its own worker process on the first attempt at episode ``index``; other tasks
    (and the retry) return ``fake_row``."""
    if task.index == index and _first_attempt(marker_dir, task):
        os.kill(os.getpid(), signal.SIGKILL)
    return fake_row(task)


def die_on_index(index: int, task: EvalTask) -> EpisodeRow:
    """Always dies on one episode index (exit code 3), fine on the others."""
    if task.index == index:
        os._exit(3)
    return fake_row(task)


def sigkill_self(task: EvalTask) -> EpisodeRow:
    os.kill(os.getpid(), signal.SIGKILL)
    return fake_row(task)


def raise_error(task: EvalTask) -> EpisodeRow:
    raise RuntimeError("boom in the task")


def recorded_row(marker_dir: str, task: EvalTask) -> EpisodeRow:
    """``fake_row``, leaving a marker file per task run (to see which tasks a run executed)."""
    _first_attempt(marker_dir, task)
    return fake_row(task)


def env_failed_row(task: EvalTask) -> EpisodeRow:
    """The row ``run_task`` records when every episode's env fails to build the same way (a
    broken asset archive): ``[env_failed] BadZipFile: ...``."""
    return dataclasses.replace(failed_row(task, ""), error=tagged(
        EpisodeFailure.ENV_FAILED, "BadZipFile: File is not a zip file | zipfile.py:1341 _RealGetContents"))


def step_limit_row(task: EvalTask) -> EpisodeRow:
    """A method's own failure (not an internal one): the step limit was reached."""
    return dataclasses.replace(fake_row(task), success=False, srn=0.0, ttl_m=float("nan"),
                               error=tagged(EpisodeFailure.STEP_LIMIT, "step limit 50 reached"))


def env_failed_but_index(index: int, task: EvalTask) -> EpisodeRow:
    """``env_failed_row`` except on episode ``index``, which succeeds."""
    return fake_row(task) if task.index == index else env_failed_row(task)


def slow_row(delay_s: float, task: EvalTask) -> EpisodeRow:
    """``fake_row`` after ``delay_s`` seconds (an episode that takes a while)."""
    time.sleep(delay_s)
    return fake_row(task)


def block_on_index(index: int, marker_dir: str, task: EvalTask) -> EpisodeRow:
    """On the first attempt at episode ``index``: writes its pid to ``marker_dir/<task>.pid`` and
    waits (an episode in progress) until someone kills the process, 60 s at most; else
    ``fake_row``."""
    if task.index == index and _first_attempt(marker_dir, task):
        pid_file = Path(marker_dir) / f"{task.split}-{task.index}-{task.method}.pid"
        tmp = pid_file.with_suffix(".tmp")
        tmp.write_text(str(os.getpid()))
        tmp.replace(pid_file)
        time.sleep(60.0)
    return fake_row(task)
