"""Behaviour-data generation for ``mopor planner train --backend ray`` on Ray workers.

The one module of ``policies`` that uses Ray, an optional dependency (``pip install -e
.[ray]``), through :mod:`mopor_maniskill.ray_support`: Ray is imported when
:func:`ray_collect` runs, not when this module is. The work itself is
:func:`.data.collect_chunk`, a pure function of (args, episode numbers), so the chunks give the
same data set wherever they run; they are put back in episode order here and the learner stays
in the driver.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch

from mopor_maniskill.ray_support import ray_runtime

from .data import Transitions, collect_chunk
from .train_args import TrainArgs

RAY_FEATURE = "--backend ray"
"""What needs Ray, as the install hint names it (:func:`mopor_maniskill.ray_support.install_hint`)."""

WORKER_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
"""Environment of the Ray workers: one thread each (one task per CPU)."""


def _chunk_task(args: TrainArgs, episodes: Sequence[int], pool=()) -> Transitions:
    torch.set_num_threads(1)
    return collect_chunk(args, episodes, pool)


def ray_collect(args: TrainArgs, chunks: Sequence[Sequence[int]], log: Callable[[str], None] = print,
                max_retries: int = 2, pool=()) -> list[Transitions]:
    """Run :func:`collect_chunk` on each chunk as one Ray task (``num_cpus=1``); return the
    results in chunk order (``pool``: the generated benchmark episodes' MDPs, sent to the
    workers once). Uses a running Ray if there is one, else ``ray.init(address=
    args.ray_address)`` or a local ``ray.init(num_cpus=args.workers)`` (shut down after);
    :class:`~mopor_maniskill.ray_support.RayMissingError` without Ray."""
    with ray_runtime(RAY_FEATURE, address=args.ray_address, num_cpus=max(1, int(args.workers))) as ray:
        remote = ray.remote(num_cpus=1, max_retries=max_retries)(_chunk_task).options(
            runtime_env={"env_vars": WORKER_ENV})
        args_ref = ray.put(args)
        pool_ref = ray.put(list(pool))
        refs = [remote.remote(args_ref, list(c), pool_ref) for c in chunks]
        order = {r: i for i, r in enumerate(refs)}
        results: list[Transitions | None] = [None] * len(refs)
        pending, episodes, transitions = list(refs), 0, 0
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for r in ready:
                i = order[r]
                results[i] = ray.get(r)
                episodes += len(chunks[i])
                transitions += len(results[i].action)
            log(f"collect[ray] episodes={episodes} transitions={transitions} "
                f"chunks={len(refs) - len(pending)}/{len(refs)}")
        return results  # type: ignore[return-value]
