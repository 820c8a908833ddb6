"""The behaviour data of ``mopor planner train``: ε-greedy episodes over random configurations
and generated benchmark episodes (:mod:`.episode_pool`), stored as off-policy transitions on the
DSG; and ε-greedy rollouts of the learned Q (:func:`collect_q_rollouts`) added beside them.

Collection is a pure function of (args, episode numbers): behaviour episode ``e`` draws
everything from its own generator :func:`episode_rng` ``(seed, e)``, so any split of the
episodes into chunks (:func:`episode_chunks`), run anywhere, merges (:func:`merge_transitions`,
in episode order) into the same data set. :func:`collect_chunk` is the unit of work wherever the
chunks run: in this process (:func:`collect_local`) or on Ray workers (:mod:`.distributed`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .baselines import HeuristicPlanner, NearestPlanner, RandomPlanner
from .behaviour import EpsilonGreedy, WindowHeldKarp
from .dsg import LENGTH_SCALE_M, NODE_FEATURES, DSGArrays, build_dsg
from .generator import TRAIN, random_mdp
from .mdp import RearrangementMDP
from .train_args import TrainArgs

Q_ROLLOUT_EPISODE_BASE = 1_000_000
"""Q-rollout episode ``e`` of round ``k`` draws from :func:`episode_rng` ``(seed, base * (k + 1) + e)``,
apart from every behaviour episode's generator."""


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
    source: list[str] = field(default_factory=list)
    """per transition, what generated it: 'expert' (the behaviour mix) or 'q' (a Q rollout)."""


def episode_rng(seed: int, episode: int) -> np.random.Generator:
    """The generator of behaviour episode ``episode`` of a run seeded ``seed``."""
    return np.random.default_rng([int(seed), int(episode)])


def episode_mdp(args: TrainArgs, rng: np.random.Generator, pool: Sequence[RearrangementMDP] = ()) -> RearrangementMDP:
    """The MDP of one training episode: with probability ``args.pool_frac`` (when ``pool`` is
    not empty) a generated benchmark episode of ``pool``, else a random configuration."""
    if pool and rng.random() < args.pool_frac:
        return pool[int(rng.integers(len(pool)))]
    return random_mdp(TRAIN, rng, int(rng.integers(args.min_objects, args.max_objects + 1)))


def record_episode(mdp: RearrangementMDP, policy, data: Transitions, source: str) -> None:
    """Roll ``policy`` (already reset) through ``mdp`` from reset and append its transitions."""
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
        data.source.append(source)
        terminal = done and mdp.success
        data.done.append(1.0 if terminal else 0.0)
        if terminal:
            data.next_state.append(-1)
        else:
            data.states.append(g2)
            data.next_state.append(len(data.states) - 1)
        g = g2


def collect_chunk(args: TrainArgs, episodes: Sequence[int], pool: Sequence[RearrangementMDP] = ()) -> Transitions:
    """Behaviour transitions of the given episode numbers (pure: depends on nothing else)."""
    data = Transitions()
    experts = [WindowHeldKarp(args.expert_window), NearestPlanner(), HeuristicPlanner(), RandomPlanner()]
    mix = np.array(args.behaviour_mix, dtype=np.float64)
    for ep in episodes:
        rng = episode_rng(args.seed, ep)
        mdp = episode_mdp(args, rng, pool)
        inner = experts[int(rng.choice(len(experts), p=mix / mix.sum()))]
        policy = EpsilonGreedy(inner, float(rng.uniform(*args.epsilon)), rng)
        policy.reset(int(rng.integers(1 << 30)))
        record_episode(mdp, policy, data, "expert")
    return data


def collect_q_rollouts(args: TrainArgs, planner, episodes: Sequence[int], round_: int,
                       pool: Sequence[RearrangementMDP] = ()) -> Transitions:
    """ε-greedy rollouts of ``planner`` (the learned Q, greedy) on fresh training MDPs: episode
    ``e`` of round ``round_`` with ε drawn from ``args.q_epsilon``. Where the learned Q goes
    wrong these transitions show what its choices cost, which the expert data never do."""
    data = Transitions()
    for ep in episodes:
        rng = episode_rng(args.seed, Q_ROLLOUT_EPISODE_BASE * (round_ + 1) + ep)
        mdp = episode_mdp(args, rng, pool)
        policy = EpsilonGreedy(planner, float(rng.uniform(*args.q_epsilon)), rng)
        policy.reset(int(rng.integers(1 << 30)))
        record_episode(mdp, policy, data, "q")
    return data


def feature_range(states: Sequence[DSGArrays]) -> dict:
    """Per node feature (``NODE_FEATURES``) the [min, max] over every node of ``states``, and the
    [min, max] of the edge distances: the training range a checkpoint records."""
    x = np.concatenate([g.x for g in states], 0)
    d = np.concatenate([np.concatenate([g.d_agent, g.carry, g.d_goal_src.ravel()]) for g in states])
    return {"node": {name: [float(x[:, k].min()), float(x[:, k].max())] for k, name in enumerate(NODE_FEATURES)},
            "edge_distance": [float(d.min()), float(d.max())] if d.size else [0.0, 0.0]}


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
        out.source.extend(c.source)
    return out


def episode_chunks(episodes: int, size: int) -> list[range]:
    """Episode numbers ``0 .. episodes-1`` in consecutive chunks of ``size`` (the last one shorter)."""
    size = max(1, int(size))
    return [range(a, min(a + size, episodes)) for a in range(0, episodes, size)]


def collect_local(args: TrainArgs, chunks: Sequence[Sequence[int]],
                  log: Callable[[str], None] = print, pool: Sequence[RearrangementMDP] = ()) -> list[Transitions]:
    """:func:`collect_chunk` of each chunk in this process, in chunk order; a progress line
    every 100 episodes and at the end."""
    parts, n = [], 0
    for c in chunks:
        parts.append(collect_chunk(args, c, pool))
        n_prev, n = n, n + len(c)
        if n // 100 > n_prev // 100 or n == args.episodes:
            log(f"collect episodes={n} transitions={sum(len(p.action) for p in parts)}")
    return parts
