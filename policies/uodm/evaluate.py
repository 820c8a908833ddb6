"""Evaluating UODM rankings on AMT rows: per object, all its room-receptacles are ranked."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .data import AMTRow, ranking_target, receptacle_phrase, words
from .encoder import TextEncoder
from .metrics import ndcg_at_k, top1_is_probable


@dataclass(frozen=True)
class RankingMetrics:
    """Mean metrics over objects: NDCG@k (relevance: the mean inverse rank unless a training run
    chose another ranking target), top-1-probable rate."""

    ndcg: float
    top1_probable: float
    n_objects: int
    k: int = 5


def group_by_object(rows: Sequence[AMTRow]) -> dict[str, np.ndarray]:
    """Row indices of each object, in first-seen order."""
    groups: dict[str, list[int]] = defaultdict(list)
    for i, r in enumerate(rows):
        groups[r.object].append(i)
    return {k: np.asarray(v) for k, v in groups.items()}


def ranking_metrics(rows: Sequence[AMTRow], scores: np.ndarray, k: int = 5,
                    target: str = "inverse_rank") -> RankingMetrics:
    """Metrics of ``scores`` (one per row) ranking each object's rows; NDCG's relevance is
    :func:`~.data.ranking_target` ``target`` (default: the mean inverse rank)."""
    scores = np.asarray(scores, dtype=np.float64)
    if scores.shape != (len(rows),):
        raise ValueError(f"need one score per row: {scores.shape} vs {len(rows)} rows")
    rel = np.array([ranking_target(r, target) for r in rows])
    prob = np.array([r.probable for r in rows])
    ndcgs, tops = [], []
    for idx in group_by_object(rows).values():
        v = ndcg_at_k(scores[idx], rel[idx], k)
        if not np.isnan(v):
            ndcgs.append(v)
        tops.append(top1_is_probable(scores[idx], prob[idx]))
    return RankingMetrics(float(np.mean(ndcgs)), float(np.mean(tops)), len(tops), k)


def random_metrics(
    rows: Sequence[AMTRow], k: int = 5, n_draws: int = 200, seed: int = 0, target: str = "inverse_rank"
) -> RankingMetrics:
    """Expected metrics of a uniformly random ranking (mean over ``n_draws`` seeded draws)."""
    rng = np.random.default_rng(seed)
    draws = [ranking_metrics(rows, rng.random(len(rows)), k, target) for _ in range(n_draws)]
    return RankingMetrics(
        float(np.mean([d.ndcg for d in draws])),
        float(np.mean([d.top1_probable for d in draws])),
        draws[0].n_objects,
        k,
    )


def zero_shot_scores(rows: Sequence[AMTRow], encoder: TextEncoder) -> np.ndarray:
    """Cosine similarity of the object label's embedding and the room-receptacle phrase's."""
    objs = [words(r.object) for r in rows]
    phrases = [receptacle_phrase(r.room, r.receptacle) for r in rows]
    uniq = sorted(set(objs) | set(phrases))
    emb = dict(zip(uniq, encoder.embed(uniq)))
    return np.array([float(emb[o] @ emb[p]) for o, p in zip(objs, phrases)])


def evaluate_all(
    rows: Sequence[AMTRow], model_scores: np.ndarray, encoder: TextEncoder, k: int = 5
) -> dict[str, RankingMetrics]:
    """The model beside a random ranking and the encoder's zero-shot cosine similarity."""
    return {
        "uodm": ranking_metrics(rows, model_scores, k),
        "random": random_metrics(rows, k),
        "zero_shot_cosine": ranking_metrics(rows, zero_shot_scores(rows, encoder), k),
    }


def format_table(results: dict[str, RankingMetrics], title: str) -> str:
    """A small text table of metrics per method."""
    k = next(iter(results.values())).k
    lines = [title, f"  {'method':<18} {'NDCG@' + str(k):>8} {'top1-probable':>14} {'objects':>8}"]
    for name, m in results.items():
        lines.append(f"  {name:<18} {m.ndcg:>8.4f} {m.top1_probable:>14.4f} {m.n_objects:>8d}")
    return "\n".join(lines)


def train_prior_scores(train_rows: Sequence[AMTRow], rows: Sequence[AMTRow]) -> np.ndarray:
    """An object-blind baseline: each room-receptacle's mean score over the training objects.

    The mean-inverse-rank score is computed within a room, so rooms with few receptacles score
    high for almost every object; this baseline shows how much of NDCG that alone explains.
    Room-receptacles absent from ``train_rows`` get the overall mean.
    """
    sums: dict[tuple[str, str], list[float]] = defaultdict(list)
    for r in train_rows:
        sums[(r.room, r.receptacle)].append(r.mean_inverse_rank_score)
    overall = float(np.mean([r.mean_inverse_rank_score for r in train_rows]))
    return np.array(
        [
            float(np.mean(sums[(r.room, r.receptacle)]))
            if (r.room, r.receptacle) in sums
            else overall
            for r in rows
        ]
    )
