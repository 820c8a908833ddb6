"""Shared fixtures of the evaluation tests.

The task functions the backends run live in ``mopor_eval_fakes.py`` next to this file. Worker
processes (multiprocessing *spawn* children, Ray workers) unpickle them by importing that
module, so this folder goes on ``sys.path`` here (spawn children inherit the driver's
``sys.path``) and on ``PYTHONPATH`` while a test runs (Ray workers inherit the environment
``ray.init`` was called in, not ``sys.path``). Without this, plain ``pytest``
(``--import-mode=importlib``, the root folder not on ``sys.path``) gives workers that cannot
import the module the functions came from.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)


@pytest.fixture(autouse=True)
def _worker_env(monkeypatch):
    """Worker processes inherit this: ``import mopor_eval_fakes`` works there."""
    _set_worker_env(monkeypatch)


def _set_worker_env(mp: pytest.MonkeyPatch) -> None:
    mp.setenv("PYTHONPATH", os.pathsep.join(p for p in (_HERE, os.environ.get("PYTHONPATH")) if p))


@pytest.fixture(scope="module")
def ray_runtime():
    """A real local Ray runtime with 2 CPUs for one test module (shut down after it)."""
    ray = pytest.importorskip("ray")
    if ray.is_initialized():
        pytest.skip("a Ray runtime is already running in this process")
    with pytest.MonkeyPatch.context() as mp:
        _set_worker_env(mp)  # the Ray workers inherit the environment of ray.init
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()
