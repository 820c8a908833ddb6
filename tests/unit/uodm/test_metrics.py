import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mopor_maniskill.policies.uodm.metrics import ndcg_at_k, top1_is_probable


def test_ndcg_hand_computed_case():
    # Ranking by score: items 0, 1, 2 with relevances 1.0, 0.0, 0.5.
    # DCG@2 = 1/log2(2) + 0/log2(3) = 1; ideal order 1.0, 0.5: IDCG@2 = 1 + 0.5/log2(3).
    got = ndcg_at_k(np.array([3.0, 2.0, 1.0]), np.array([1.0, 0.0, 0.5]), k=2)
    assert got == pytest.approx(1.0 / (1.0 + 0.5 / math.log2(3)))


def test_ndcg_graded_relevance_at_5():
    rel = np.array([0.2, 0.9, 0.0, 0.5, 0.3, 0.7, 0.1])
    scores = np.array([7, 6, 5, 4, 3, 2, 1], dtype=float)  # input order
    disc = 1 / np.log2(np.arange(2, 7))
    dcg = (rel[:5] * disc).sum()
    idcg = (np.sort(rel)[::-1][:5] * disc).sum()
    assert ndcg_at_k(scores, rel, 5) == pytest.approx(dcg / idcg)


def test_ndcg_perfect_and_reversed():
    rel = np.array([0.0, 0.1, 0.4, 0.8])
    assert ndcg_at_k(rel, rel, 5) == pytest.approx(1.0)
    assert ndcg_at_k(-rel, rel, 1) == 0.0


def test_ndcg_all_zero_relevance_is_nan_and_shapes_checked():
    assert math.isnan(ndcg_at_k(np.array([1.0, 2.0]), np.zeros(2), 5))
    with pytest.raises(ValueError):
        ndcg_at_k(np.zeros(3), np.zeros(2), 5)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-5, 5), st.floats(0, 1)), min_size=1, max_size=40),
    st.integers(1, 10),
)
def test_ndcg_in_unit_interval_and_ideal_order_is_one(items, k):
    scores = np.array([s for s, _ in items])
    rel = np.array([r for _, r in items])
    v = ndcg_at_k(scores, rel, k)
    if rel.max() == 0:
        assert math.isnan(v)
    else:
        assert -1e-12 <= v <= 1 + 1e-12
        assert ndcg_at_k(rel, rel, k) == pytest.approx(1.0)


def test_top1_is_probable():
    assert top1_is_probable(np.array([0.1, 0.9, 0.3]), np.array([False, True, False]))
    assert not top1_is_probable(np.array([0.1, 0.9, 0.3]), np.array([True, False, True]))
