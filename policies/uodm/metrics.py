"""Ranking metrics for UODM: NDCG@k with graded relevance and the top-1-probable rate."""

from __future__ import annotations

import numpy as np


def dcg_at_k(relevance_in_rank_order: np.ndarray, k: int) -> float:
    """Discounted cumulative gain of the first ``k`` items: Σ rel_i / log2(i + 1), i from 1."""
    rel = np.asarray(relevance_in_rank_order, dtype=np.float64)[:k]
    return float((rel / np.log2(np.arange(2, rel.size + 2))).sum())


def ndcg_at_k(scores: np.ndarray, relevance: np.ndarray, k: int = 5) -> float:
    """NDCG@k of the ranking by ``scores`` (descending) against graded ``relevance``.

    Ties in ``scores`` are broken by position (stable sort), so an all-equal score vector ranks
    items in input order. Returns NaN when every relevance is zero (the ideal DCG is 0).
    """
    scores = np.asarray(scores, dtype=np.float64)
    relevance = np.asarray(relevance, dtype=np.float64)
    if scores.shape != relevance.shape or scores.ndim != 1:
        raise ValueError(
            f"scores {scores.shape} and relevance {relevance.shape} must be equal 1-D shapes"
        )
    if k < 1:
        raise ValueError(f"k must be ≥ 1, got {k}")
    ideal = dcg_at_k(np.sort(relevance)[::-1], k)
    if ideal == 0.0:
        return float("nan")
    order = np.argsort(-scores, kind="stable")
    return dcg_at_k(relevance[order], k) / ideal


def top1_is_probable(scores: np.ndarray, probable: np.ndarray) -> bool:
    """Whether the highest-scoring item (first on ties) is a probable one."""
    return bool(np.asarray(probable)[int(np.argmax(np.asarray(scores)))])
