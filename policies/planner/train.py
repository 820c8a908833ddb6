"""``mopor planner train``: off-policy data from ε-greedy behaviour over random configurations,
then masked per-graph CQL (Double DQN + Polyak target) on the DSG Q-network.

Reads top to bottom: Args, data collection, the update loop, evaluation, checkpoint.

Data collection is a pure function of (args, episode numbers): behaviour episode ``e`` draws
everything from its own generator ``episode_rng(seed, e)``, so any split of the episodes into
chunks, run anywhere, merges (:func:`merge_transitions`, in episode order) into the same data
set. ``--backend ray`` runs the chunks on Ray workers (:mod:`.distributed`, imported only
then); the learner always runs here.
"""

from __future__ import annotations

import copy
import json
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from .baselines import HeuristicPlanner, NearestPlanner, RandomPlanner
from .behaviour import EpsilonGreedy, WindowHeldKarp
from .checkpoint import DEFAULT_CHECKPOINT, save_checkpoint
from .cql import cql_loss, polyak_update
from .dsg import LENGTH_SCALE_M, DSGArrays, build_dsg, collate
from .generator import FULL, TRAIN, random_mdp
from .gnn import DSGQNet, QNetConfig
from .mdp import run_episode
from .oracle import oracle_solution
from .policy import DSGCQLPlanner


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


@dataclass
class Transitions:
    """Stored off-policy data: states once each; transition ``t`` goes from ``state[t]`` by
    source node ``action[t]`` with reward ``reward[t]`` to ``next_state[t]`` (-1: terminal)."""

    states: list[DSGArrays] = field(default_factory=list)
    state: list[int] = field(default_factory=list)
    action: list[int] = field(default_factory=list)
    reward: list[float] = field(default_factory=list)
    next_state: list[int] = field(default_factory=list)
    done: list[float] = field(default_factory=list)


def episode_rng(seed: int, episode: int) -> np.random.Generator:
    """The generator of behaviour episode ``episode`` of a run seeded ``seed``."""
    return np.random.default_rng([int(seed), int(episode)])


def collect_chunk(args: TrainArgs, episodes: Sequence[int]) -> Transitions:
    """Behaviour transitions of the given episode numbers (pure: depends on nothing else)."""
    data = Transitions()
    experts = [WindowHeldKarp(), NearestPlanner(), HeuristicPlanner(), RandomPlanner()]
    mix = np.array(args.behaviour_mix, dtype=np.float64)
    for ep in episodes:
        rng = episode_rng(args.seed, ep)
        mdp = random_mdp(TRAIN, rng, int(rng.integers(args.min_objects, args.max_objects + 1)))
        inner = experts[int(rng.choice(len(experts), p=mix / mix.sum()))]
        policy = EpsilonGreedy(inner, float(rng.uniform(*args.epsilon)), rng)
        policy.reset(int(rng.integers(1 << 30)))
        state = mdp.reset()
        g = build_dsg(state)
        data.states.append(g)
        done = False
        while not done:
            action = policy.act(state)
            k = g.object_ids.index(action.object_id)
            state, reward, done, _ = mdp.step(action)
            g2 = build_dsg(state)
            data.state.append(len(data.states) - 1)
            data.action.append(k)
            data.reward.append(reward / LENGTH_SCALE_M)
            terminal = done and mdp.success
            data.done.append(1.0 if terminal else 0.0)
            if terminal:
                data.next_state.append(-1)
            else:
                data.states.append(g2)
                data.next_state.append(len(data.states) - 1)
            g = g2
    return data


def merge_transitions(chunks: Iterable[Transitions]) -> Transitions:
    """Concatenate chunks (in the order given), re-basing their state indices."""
    out = Transitions()
    for c in chunks:
        base = len(out.states)
        out.states.extend(c.states)
        out.state.extend(i + base for i in c.state)
        out.next_state.extend(i + base if i >= 0 else -1 for i in c.next_state)
        out.action.extend(c.action)
        out.reward.extend(c.reward)
        out.done.extend(c.done)
    return out


def episode_chunks(episodes: int, size: int) -> list[range]:
    size = max(1, int(size))
    return [range(a, min(a + size, episodes)) for a in range(0, episodes, size)]


def collect(args: TrainArgs, log=print) -> Transitions:
    """All ``args.episodes`` behaviour episodes, generated where ``args.backend`` says."""
    chunks = episode_chunks(args.episodes, args.chunk_episodes)
    if args.backend == "ray":
        from .distributed import ray_collect  # Ray only when asked for (optional dependency)

        parts = ray_collect(args, chunks, log)
    elif args.backend == "local":
        parts, n = [], 0
        for c in chunks:
            parts.append(collect_chunk(args, c))
            n_prev, n = n, n + len(c)
            if n // 100 > n_prev // 100 or n == args.episodes:
                log(f"collect episodes={n} transitions={sum(len(p.action) for p in parts)}")
    else:
        raise ValueError(f"unknown backend {args.backend!r}: 'local' or 'ray'")
    return merge_transitions(parts)


def train(args: TrainArgs) -> dict:
    t_start = time.time()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    log_lines: list[str] = []

    def log(msg: str) -> None:
        line = f"[{time.time() - t_start:7.1f}s] {msg}"
        print(line, flush=True)
        log_lines.append(line)

    # ---------------------------------------------------------------- data
    data = collect(args, log)
    s_idx = np.array(data.state)
    a_idx = np.array(data.action)
    r_all = torch.tensor(data.reward, dtype=torch.float32)
    d_all = torch.tensor(data.done, dtype=torch.float32)
    n_idx = np.array(data.next_state)
    log(f"data transitions={len(a_idx)} states={len(data.states)} mean_reward={float(r_all.mean()):.3f}")

    # ---------------------------------------------------------------- updates
    net = DSGQNet(QNetConfig(args.hidden, args.layers, args.heads))
    target = copy.deepcopy(net)
    for p in target.parameters():
        p.requires_grad_(False)
    opt = torch.optim.Adam(net.parameters(), lr=args.lr)
    history = []
    u = 0
    for u in range(1, args.updates + 1):
        pick = rng.integers(len(a_idx), size=args.batch_size)
        gs = collate([data.states[i] for i in s_idx[pick]])
        live = n_idx[pick] >= 0
        next_of = torch.full((args.batch_size,), -1, dtype=torch.long)
        next_of[torch.from_numpy(live)] = torch.arange(int(live.sum()))
        q_s = net(gs)
        action_nodes = gs.ptr[:-1] + 1 + torch.from_numpy(a_idx[pick])
        if live.any():
            gn = collate([data.states[i] for i in n_idx[pick][live]])
            with torch.no_grad():
                qn_online = net(gn)
                qn_target = target(gn)
            vb, bb = gn.valid, gn.batch
        else:
            qn_online = qn_target = vb = bb = None
        loss = cql_loss(q_s, gs.valid, gs.batch, action_nodes, r_all[pick], d_all[pick],
                        qn_online, qn_target, vb, bb, next_of, args.gamma, args.alpha)
        opt.zero_grad()
        loss.total.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
        opt.step()
        polyak_update(target, net, args.tau)
        history.append((loss.td_loss.item(), loss.conservative_loss.item()))
        if u % args.log_every == 0:
            td, cons = np.mean(history[-args.log_every:], 0)
            log(f"update {u} td_loss={td:.4f} conservative_loss={cons:.4f} total={td + args.alpha * cons:.4f}")
        if time.time() - t_start > args.max_minutes * 60:
            log(f"time budget reached after {u} updates")
            break

    # ---------------------------------------------------------------- evaluation
    planner = DSGCQLPlanner(net)
    eval_rng = np.random.default_rng(args.seed + 12345)
    ratios, ratios_nn = [], []
    for e in range(args.eval_episodes):
        mdp = random_mdp(FULL, eval_rng, 20)
        opt_ttl = oracle_solution(mdp, time_limit_s=1.0).ttl_m
        ratios.append(run_episode(mdp, planner)["ttl_m"] / opt_ttl)
        ratios_nn.append(run_episode(mdp, NearestPlanner())["ttl_m"] / opt_ttl)
    log(f"eval full N=20 greedy-Q ratio_to_oracle={np.mean(ratios):.4f} nearest={np.mean(ratios_nn):.4f}")
    meta = {"train_args": {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(args).items()},
            "updates_done": u, "transitions": len(a_idx),
            "eval_full_n20_ratio": float(np.mean(ratios)), "wall_s": time.time() - t_start}
    save_checkpoint(net, args.out, meta)
    log(f"saved {args.out}")
    return meta


def main(argv: list[str]) -> int:
    import tyro

    args = tyro.cli(TrainArgs, args=argv, prog="mopor planner train")
    if args.backend == "ray":
        try:
            import ray  # noqa: F401 - only to say how to install it before any work starts
        except ImportError:
            from .distributed import RAY_INSTALL_HINT

            print(f"mopor planner train: {RAY_INSTALL_HINT}", file=sys.stderr)
            return 2
    meta = train(args)
    print(json.dumps({k: v for k, v in meta.items() if k != "train_args"}))
    return 0
