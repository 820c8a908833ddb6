"""Behaviour-data generation for ``mopor planner train --backend ray`` on Ray workers.

The one module of ``policies`` that touches Ray, an optional dependency (``pip install -e
.[ray]``): it is imported only when ``--backend ray`` is chosen and imports ``ray`` lazily
inside :func:`ray_collect`. The work itself is :func:`.train.collect_chunk`, a pure function of
(args, episode numbers), so the chunks give the same data set wherever they run; they are put
back in episode order here and the learner stays in the driver.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from .train import TrainArgs, Transitions, collect_chunk

RAY_INSTALL_HINT = ("--backend ray needs Ray, an optional dependency: "
                    "pip install -e '.[ray]'  (or: pip install 'mopor-maniskill[ray]')")

# Workers unpickle collect_chunk by importing mopor_maniskill: skip the simulator there.
WORKER_ENV = {"MOPOR_NO_SIM": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _chunk_task(args: TrainArgs, episodes: Sequence[int]) -> Transitions:
    import torch

    torch.set_num_threads(1)
    return collect_chunk(args, episodes)


def ray_collect(args: TrainArgs, chunks: Sequence[Sequence[int]], log: Callable[[str], None] = print,
                max_retries: int = 2) -> list[Transitions]:
    """Run :func:`collect_chunk` on each chunk as one Ray task (``num_cpus=1``); return the
    results in chunk order. Uses a running Ray if there is one, else ``ray.init(address=
    args.ray_address)`` or a local ``ray.init(num_cpus=args.workers)`` (shut down after)."""
    try:
        import ray
    except ImportError as exc:
        raise ImportError(RAY_INSTALL_HINT) from exc
    owned = not ray.is_initialized()
    if owned:
        if args.ray_address:
            ray.init(address=args.ray_address)
        else:
            ray.init(num_cpus=max(1, int(args.workers)), include_dashboard=False)
    try:
        remote = ray.remote(num_cpus=1, max_retries=max_retries)(_chunk_task).options(
            runtime_env={"env_vars": WORKER_ENV})
        args_ref = ray.put(args)
        refs = [remote.remote(args_ref, list(c)) for c in chunks]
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
    finally:
        if owned:
            ray.shutdown()
