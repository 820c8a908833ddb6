"""The options of ``mopor planner train`` (:class:`TrainArgs`), shared by the learner
(:mod:`.train`) and the behaviour-data collection (:mod:`.data`, :mod:`.distributed`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .checkpoint import DEFAULT_CHECKPOINT


@dataclass(frozen=True)
class TrainArgs:
    """Train the DSG-CQL Q-network."""

    seed: int = 0
    """seeds numpy and torch (data, initialisation, batches)."""
    episodes: int = 1500
    """random configurations to collect behaviour episodes from."""
    min_objects: int = 5
    """fewest objects in a training configuration."""
    max_objects: int = 40
    """most objects in a training configuration."""
    behaviour_mix: tuple[float, float, float, float] = (0.6, 0.2, 0.1, 0.1)
    """probabilities of the behaviour policies (window-hk, nearest, hp, random)."""
    epsilon: tuple[float, float] = (0.05, 0.3)
    """(min, max) of the per-episode ε of the ε-greedy behaviour."""
    updates: int = 4000
    """gradient updates."""
    batch_size: int = 32
    """transitions per update."""
    lr: float = 1e-3
    """Adam learning rate."""
    alpha: float = 1.0
    """weight of the conservative term."""
    gamma: float = 1.0
    """discount (1.0: the episode's total travel is what counts)."""
    tau: float = 0.005
    """Polyak rate of the target network."""
    hidden: int = 48
    """node embedding width."""
    layers: int = 3
    """message-passing rounds."""
    heads: int = 1
    """attention heads."""
    eval_episodes: int = 20
    """fully observed N=20 episodes for the final greedy-Q check."""
    out: Path = DEFAULT_CHECKPOINT
    """checkpoint path."""
    log_every: int = 100
    """updates between loss lines."""
    max_minutes: float = 24.0
    """stop updating after this much wall time (data collection included)."""
    threads: int = 1
    """torch CPU threads."""
    backend: str = "local"
    """where behaviour episodes are generated: 'local' (this process) or 'ray' (Ray workers;
    needs pip install -e '.[ray]'). The data are identical for the same seed."""
    workers: int = 2
    """Ray workers (CPUs) for a local Ray runtime (ignored with --ray-address)."""
    ray_address: str | None = None
    """an existing Ray cluster ('auto', 'ray://host:10001'); default: start a local one."""
    chunk_episodes: int = 50
    """behaviour episodes per generation task."""
