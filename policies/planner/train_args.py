"""The options of ``mopor planner train`` (:class:`TrainArgs`), shared by the learner
(:mod:`.train`) and the behaviour-data collection (:mod:`.data`, :mod:`.distributed`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from mopor_maniskill.core.output_paths import OutputPathError, OutputProblem, check_output_file

from .checkpoint import DEFAULT_CHECKPOINT
from .episode_pool import DEFAULT_POOL_SPLITS, MIN_TRAIN_EPISODE_SEED

DEFAULT_OUT = Path("outputs/planner/dsg_cql.pt")
"""Where ``mopor planner train`` writes without ``--out`` (relative to the working directory):
never the shipped ``policies/weights/dsg_cql.pt`` that every result was made with."""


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
    behaviour_mix: tuple[float, float, float, float] = (0.7, 0.15, 0.05, 0.1)
    """probabilities of the behaviour policies (window-hk, nearest, hp, random)."""
    expert_window: int = 9
    """objects the window-hk expert orders exactly (Held-Karp) per decision."""
    epsilon: tuple[float, float] = (0.05, 0.3)
    """(min, max) of the per-episode ε of the ε-greedy behaviour."""
    pool_frac: float = 0.3
    """share of the training episodes (behaviour and Q rollouts) run on generated benchmark
    episodes (the pool) instead of random configurations; 0: no pool."""
    pool_splits: tuple[str, ...] = DEFAULT_POOL_SPLITS
    """benchmark splits of the pool."""
    pool_episodes: tuple[int, ...] = (12, 12, 10, 10, 6)
    """pool episodes per split (indices 0 ..), one count per --pool-splits entry."""
    pool_seed: int = MIN_TRAIN_EPISODE_SEED
    """generator base seed of the pool (>= 5000: disjoint from every evaluation seed)."""
    pool_cache: Path | None = Path("outputs/planner/episodes")
    """folder caching the pool's generated episodes and UODM rankings (None: no cache)."""
    q_rounds: int = 2
    """rounds of ε-greedy rollouts of the learned Q: the updates are split into q_rounds + 1
    equal phases, and after each but the last q_episodes rollouts join the data."""
    q_episodes: int = 200
    """Q-rollout episodes per round."""
    q_epsilon: tuple[float, float] = (0.05, 0.2)
    """(min, max) of the per-episode ε of the Q rollouts."""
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
    out: Path = DEFAULT_OUT
    """checkpoint path. The shipped policies/weights/dsg_cql.pt is written only with --overwrite-shipped."""
    overwrite_shipped: bool = False
    """allow --out to be the shipped checkpoint (the weights every shipped result was made with)."""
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


class TrainArgsError(ValueError):
    """An option of ``mopor planner train`` out of range; ``option`` names it (key on that)."""

    def __init__(self, option: str, value, allowed: str):
        self.option = option
        self.value = value
        super().__init__(f"{option} {value!r} is not allowed: {allowed}")


def _at_least(option: str, value, lo) -> None:
    if not value >= lo:
        raise TrainArgsError(option, value, f"it must be >= {lo}")


def check_train_args(args: TrainArgs) -> None:
    """Refuse, before any data are collected, options that would fail (or overwrite the shipped
    weights) only after minutes of work. Raises :class:`TrainArgsError` or
    :class:`~mopor_maniskill.core.output_paths.OutputPathError`."""
    if Path(args.out).absolute().resolve() == DEFAULT_CHECKPOINT.resolve() and not args.overwrite_shipped:
        raise OutputPathError(args.out, OutputProblem.SHIPPED, "--out",
                              hint="the weights every shipped result was made with; "
                                   "add --overwrite-shipped to replace them")
    check_output_file(args.out, "--out")
    if args.backend not in ("local", "ray"):
        raise TrainArgsError("--backend", args.backend, "'local' or 'ray'")
    for option, value in (("--episodes", args.episodes), ("--min-objects", args.min_objects),
                          ("--updates", args.updates), ("--batch-size", args.batch_size),
                          ("--eval-episodes", args.eval_episodes), ("--hidden", args.hidden),
                          ("--layers", args.layers), ("--heads", args.heads),
                          ("--log-every", args.log_every), ("--threads", args.threads),
                          ("--workers", args.workers), ("--chunk-episodes", args.chunk_episodes),
                          ("--expert-window", args.expert_window)):
        _at_least(option, value, 1)
    _at_least("--q-rounds", args.q_rounds, 0)
    _at_least("--q-episodes", args.q_episodes, 0)
    if args.expert_window > 12:
        raise TrainArgsError("--expert-window", args.expert_window, "at most 12 (Held-Karp is exponential in it)")
    if not 0.0 <= args.pool_frac <= 1.0:
        raise TrainArgsError("--pool-frac", args.pool_frac, "it must be in [0, 1]")
    if args.pool_frac > 0:
        if args.pool_seed < MIN_TRAIN_EPISODE_SEED:
            raise TrainArgsError("--pool-seed", args.pool_seed,
                                 f"it must be >= {MIN_TRAIN_EPISODE_SEED} (evaluation seeds lie below)")
        if len(args.pool_episodes) != len(args.pool_splits):
            raise TrainArgsError("--pool-episodes", args.pool_episodes,
                                 f"one count per --pool-splits entry ({len(args.pool_splits)})")
        if any(c < 0 for c in args.pool_episodes) or sum(args.pool_episodes) < 1:
            raise TrainArgsError("--pool-episodes", args.pool_episodes, "counts >= 0, at least one episode in all")
        from mopor_maniskill.benchmark.splits import SPLITS

        unknown = [sp for sp in args.pool_splits if sp not in SPLITS]
        if unknown:
            raise TrainArgsError("--pool-splits", unknown, f"known splits: {sorted(SPLITS)}")
    if args.max_objects < args.min_objects:
        raise TrainArgsError("--max-objects", args.max_objects, f"it must be >= --min-objects ({args.min_objects})")
    for option, (lo, hi) in (("--epsilon", args.epsilon), ("--q-epsilon", args.q_epsilon)):
        if not 0.0 <= lo <= hi <= 1.0:
            raise TrainArgsError(option, (lo, hi), "(min, max) with 0 <= min <= max <= 1")
    mix = args.behaviour_mix
    if not all(math.isfinite(w) and w >= 0 for w in mix) or sum(mix) <= 0:
        raise TrainArgsError("--behaviour-mix", mix, "four finite weights >= 0 that do not all vanish")
    if not (math.isfinite(args.lr) and args.lr > 0):
        raise TrainArgsError("--lr", args.lr, "it must be > 0")
    if not (math.isfinite(args.alpha) and args.alpha >= 0):
        raise TrainArgsError("--alpha", args.alpha, "it must be >= 0")
    if not 0.0 <= args.gamma <= 1.0:
        raise TrainArgsError("--gamma", args.gamma, "it must be in [0, 1]")
    if not 0.0 < args.tau <= 1.0:
        raise TrainArgsError("--tau", args.tau, "it must be in (0, 1]")
    if not args.max_minutes > 0:
        raise TrainArgsError("--max-minutes", args.max_minutes, "it must be > 0")
