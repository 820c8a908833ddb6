"""Seeded random rearrangement configurations for training and testing the planner.

A floor of ``width_m x height_m`` (open, or a grid of rooms with doorways), receptacles scattered
over it (some enclosed: fridges, cabinets), objects whose goal and current placements are on
different receptacles. Optional: swap pairs (each sits on the other's goal), blocked goals (an
object sits on another's goal), unseen objects ('po' on open receptacles, 'fo' inside enclosed
ones) with a simulated UODM prediction: ``n_candidates`` receptacles (or, as at run time, every
receptacle, the object's own goal receptacle last), the true one at rank 0, 1, 2 ... with
probabilities ``true_rank_p`` or geometric (``true_rank_geometric_p``; at run time the shipped
UODM puts the true receptacle of a benchmark object at mean rank ~6 of ~20).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mopor_maniskill.core.planning import EuclideanMetric

from .layouts import room_grid
from .mdp import MDPRewards, RearrangementMDP


@dataclass(frozen=True)
class RandomConfig:
    """Distribution of random planning problems."""

    n_objects: tuple[int, int] = (5, 50)
    """(min, max) number of misplaced objects, inclusive."""
    width_m: tuple[float, float] = (15.0, 25.0)
    """(min, max) floor width in metres."""
    height_m: tuple[float, float] = (10.0, 18.0)
    """(min, max) floor depth in metres."""
    layout_p: float = 0.5
    """probability of a grid of rooms with doorways instead of an open floor."""
    swap_pair_frac: float = 0.0
    """swap pairs per object (0.2: 2 pairs for 10 objects, as the benchmark splits)."""
    blocked_frac: float = 0.0
    """blocked goals per object."""
    unseen_frac: float = 0.0
    """fraction of all objects that start unseen (taken from the non-swap, non-blocker ones)."""
    fo_frac: float = 0.5
    """fraction of the unseen objects that are inside enclosed receptacles."""
    receptacles_per_object: float = 0.6
    """receptacles per object (at least ``min_receptacles``)."""
    min_receptacles: int = 8
    """fewest receptacles in a configuration."""
    enclosed_frac: float = 0.3
    """fraction of receptacles that are enclosed (articulated, closed)."""
    n_candidates: int | None = 3
    """receptacles in the simulated UODM prediction of an unseen object (None: every receptacle,
    the object's goal receptacle last, as the run-time searchers list them)."""
    true_rank_p: tuple[float, ...] = (0.6, 0.25, 0.15)
    """probability that the true receptacle is at rank 0, 1, ... of the prediction."""
    true_rank_geometric_p: float | None = None
    """if set, the true receptacle's rank is geometric instead: P(rank = k) ∝ p (1 - p)^k
    (cut at the list's length); ``true_rank_p`` is then unused."""
    view_radius_m: float = 3.0
    """the MDP's visibility radius."""
    rewards: MDPRewards = field(default_factory=MDPRewards)
    """the MDP's reward weights."""


FULL = RandomConfig(layout_p=0.0)
"""The benchmark's fully observed setting: open floor, every object visible, no swaps."""

RUN_TIME_RANK_P = 0.18
"""Geometric rank parameter of the simulated prediction: mean rank ~5.6 (1-based) over a full
list, near the shipped UODM's 6.05 / 6.67 on multi-10-po / multi-20-po
(``benchmarks/search_rank.py``)."""

PARTIAL = RandomConfig(swap_pair_frac=0.2, blocked_frac=0.1, unseen_frac=0.4, layout_p=0.0,
                       n_candidates=None, true_rank_geometric_p=RUN_TIME_RANK_P)
"""Unseen objects (40% of all), swap pairs (N/5) and blocked goals (N/10), as the benchmark
splits; candidate lists of every receptacle, as at run time."""

TRAIN = RandomConfig(swap_pair_frac=0.1, blocked_frac=0.05, unseen_frac=0.2, layout_p=0.4,
                     n_candidates=None, true_rank_geometric_p=RUN_TIME_RANK_P)
"""The training mix: all of the above at lower rates, open floors and rooms with doorways,
run-time candidate lists."""

TRAIN_V1 = RandomConfig(swap_pair_frac=0.1, blocked_frac=0.05, unseen_frac=0.2, layout_p=0.4)
"""The training mix of the first shipped weights: 3-item candidate lists, true one first w.p. 0.6."""


def _prediction(cfg: RandomConfig, rng: np.random.Generator, n_rec: int, true: int, goal: int) -> list[int]:
    """A simulated UODM ranking of the receptacles for an object on ``true`` (see RandomConfig)."""
    if cfg.n_candidates is None:
        others = [int(x) for x in rng.permutation(n_rec) if int(x) not in (true, goal)]
        slots = len(others) + 1 if goal == true else len(others)  # the true one never after the goal
        if goal != true:
            others.append(goal)  # the run-time searchers offer the object's own goal receptacle last
    else:
        k = min(cfg.n_candidates, n_rec)
        others = [int(x) for x in rng.permutation(n_rec) if int(x) != true][: k - 1]
        slots = k
    if cfg.true_rank_geometric_p is not None:
        q = cfg.true_rank_geometric_p
        p = q * (1.0 - q) ** np.arange(slots)
    else:
        p = np.array(cfg.true_rank_p[:slots], dtype=np.float64)
    rank = int(rng.choice(len(p), p=p / p.sum()))
    return others[:rank] + [true] + others[rank:]


def random_mdp(cfg: RandomConfig, rng: np.random.Generator, n_objects: int | None = None) -> RearrangementMDP:
    """Draw one problem from ``cfg`` (``n_objects`` overrides the configured range)."""
    n = int(n_objects if n_objects is not None else rng.integers(cfg.n_objects[0], cfg.n_objects[1] + 1))
    w = float(rng.uniform(*cfg.width_m))
    h = float(rng.uniform(*cfg.height_m))
    if rng.random() < cfg.layout_p:
        cols, rows = int(rng.integers(2, 4)), int(rng.integers(1, 3))
        metric = room_grid(w, h, cols, rows, rng)
        room_fn = metric.room_of
    else:
        metric, room_fn = EuclideanMetric(), None
    n_rec = max(cfg.min_receptacles, round(cfg.receptacles_per_object * n))
    rec_pos = np.stack([rng.uniform(0.5, w - 0.5, n_rec), rng.uniform(0.5, h - 0.5, n_rec)], 1)
    enclosed = rng.random(n_rec) < cfg.enclosed_frac
    enclosed[0] = True
    enclosed[1] = False

    def spot(r: int) -> np.ndarray:
        return rec_pos[r] + rng.uniform(-0.6, 0.6, 2)

    # goals: distinct spots on random receptacles, at least 0.8 m apart
    goal_rec = np.empty(n, dtype=np.int64)
    goals = np.empty((n, 2))
    for i in range(n):
        for _ in range(200):
            r = int(rng.integers(n_rec))
            g = spot(r)
            if i == 0 or np.min(np.hypot(*(goals[:i] - g).T)) >= 0.8:
                break
        goal_rec[i], goals[i] = r, g
    # current: another receptacle, a spot clear of every goal
    cur_rec = np.empty(n, dtype=np.int64)
    cur = np.empty((n, 2))
    for i in range(n):
        for _ in range(200):
            r = int(rng.integers(n_rec))
            if r == goal_rec[i] and n_rec > 1:
                continue
            c = spot(r)
            if np.min(np.hypot(*(goals - c).T)) >= 0.8 and (i == 0 or np.min(np.hypot(*(cur[:i] - c).T)) >= 0.3):
                break
        cur_rec[i], cur[i] = r, c
    order = rng.permutation(n)
    n_pairs = min(round(cfg.swap_pair_frac * n), n // 2)
    pairs = [(int(order[2 * k]), int(order[2 * k + 1])) for k in range(n_pairs)]
    for a, b in pairs:
        cur[a], cur_rec[a] = goals[b], goal_rec[b]
        cur[b], cur_rec[b] = goals[a], goal_rec[a]
    rest = [int(x) for x in order[2 * n_pairs:]]
    n_blocked = min(round(cfg.blocked_frac * n), len(rest) // 2)
    blockers = set()
    for k in range(n_blocked):
        blocker, victim = rest[2 * k], rest[2 * k + 1]
        cur[blocker], cur_rec[blocker] = goals[victim], goal_rec[victim]
        blockers.add(blocker)
    swap_members = {x for p in pairs for x in p}
    free = [i for i in rest if i not in blockers and i not in swap_members]
    n_unseen = min(round(cfg.unseen_frac * n), len(free))
    unseen = [int(x) for x in rng.permutation(free)[:n_unseen]]
    observability = ["visible"] * n
    candidates: dict[int, list[int]] = {}
    open_recs = np.flatnonzero(~enclosed)
    closed_recs = np.flatnonzero(enclosed)
    for i in unseen:
        fo = rng.random() < cfg.fo_frac
        pool = [int(x) for x in (closed_recs if fo else open_recs) if int(x) != goal_rec[i]]
        if not pool:
            continue
        observability[i] = "fo" if fo else "po"
        r = int(rng.choice(pool))
        cur_rec[i] = r
        cur[i] = spot(r)
        candidates[i] = _prediction(cfg, rng, n_rec, r, int(goal_rec[i]))
    agent = (float(rng.uniform(0.5, w - 0.5)), float(rng.uniform(0.5, h - 0.5)))
    return RearrangementMDP(
        positions=cur, goals=goals, agent_start=agent, metric=metric,
        labels=[f"category{int(x)}" for x in rng.integers(0, 40, n)], observability=observability,
        receptacle_ids=[f"rec{r}" for r in range(n_rec)], receptacle_positions=rec_pos,
        receptacle_enclosed=enclosed, current_receptacle=cur_rec, candidates=candidates,
        room_fn=room_fn, view_radius_m=cfg.view_radius_m, rewards=cfg.rewards,
    )
