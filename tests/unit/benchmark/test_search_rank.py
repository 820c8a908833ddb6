"""benchmarks/search_rank.py: ranks count ties at their expected rank, a scorer that knows the
answer ranks it first, one that puts it last ranks it last, and the generator bound weighs the
receptacle that holds each object (the generator could only have drawn a weighted one)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from mopor_maniskill.benchmark.generator import generate_episode

_PATH = Path(__file__).resolve().parents[3] / "benchmarks" / "search_rank.py"
_spec = importlib.util.spec_from_file_location("search_rank", _PATH)
search_rank = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(search_rank)


def test_expected_rank_puts_higher_scores_first_and_ties_at_their_mean():
    assert search_rank.expected_rank([0.2, 0.9, 0.5], 1) == 1
    assert search_rank.expected_rank([0.2, 0.9, 0.5], 0) == 3
    assert search_rank.expected_rank([0.5, 0.5, 0.5, 0.1], 2) == 2  # ranks 1-3 tied
    assert search_rank.expected_rank([(1, 0.0), (0, 0.9), (1, 0.3)], 2) == 1  # tuples: first field first


@pytest.fixture(scope="module")
def episodes():
    return [generate_episode("multi-10-fo", 101, 0), generate_episode("multi-10-po", 101, 0)]


def _truth(spec):
    def score(label, cands):
        o = next(o for o in spec.objects if o.category == label and o.observability != "visible")
        return [1.0 if c.id == o.current.receptacle_id else 0.0 for c in cands]
    return score


def test_a_scorer_that_knows_ranks_first_and_its_opposite_last(episodes):
    for spec in episodes:
        know = _truth(spec)
        r = search_rank.ranks(spec, {"know": know, "anti": lambda lb, c, k=know: [-x for x in k(lb, c)]})
        assert r["know"] and all(x == 1 for x in r["know"])
        assert r["anti"] == [2 * x - 1 for x in r["random"]]  # last of the pool: (pool + 1) / 2 * 2 - 1
        assert "goals-first" not in r  # only with a scorer named prior


def test_the_generator_bound_weighs_the_receptacle_that_holds_each_object(episodes):
    for spec in episodes:
        for o in spec.objects:
            if o.observability == "visible":
                continue
            pool = [r for r in spec.receptacles if r.id != o.goal.receptacle_id or r.id == o.current.receptacle_id]
            if o.observability == "fo":
                pool = [r for r in pool if r.articulated]
            k = [r.id for r in pool].index(o.current.receptacle_id)
            if search_rank.on_a_goal(spec, o):
                assert search_rank.goal_weights(spec, o, pool)[k][1] > 0
            else:
                assert max(search_rank.generator_weights(spec, o, pool)[k]) > 0
        r = search_rank.ranks(spec, {"prior": _truth(spec)})
        assert all(1 <= g <= 2 * x - 1 for g, x in zip(r["generator"], r["random"]))
        # the truth as the prior: an object on another's goal is found first among the goals
        assert all(g == 1 for g, on in zip(r["goals-first"], r["on_goal"]) if on) and any(r["on_goal"])
