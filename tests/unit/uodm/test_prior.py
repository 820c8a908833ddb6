"""The object-blind receptacle prior: each pair's mean over the training objects, a file that
round-trips, the ranking calls UODM offers, and a documented fallback (or an error) for pairs
without data."""

from __future__ import annotations

import json

import numpy as np
import pytest
from mopor_maniskill.policies.uodm.data import AMTRow, ranking_target
from mopor_maniskill.policies.uodm.model import ReceptacleCandidate
from mopor_maniskill.policies.uodm.prior import (
    SHIPPED_PRIOR,
    PriorLabelError,
    ReceptaclePrior,
    build_prior,
)


def _row(obj, room, rec, score, n_mis=0, split="train"):
    return AMTRow(obj, room, rec, 10 - n_mis, n_mis, 0, score, "probable", split)


ROWS = [
    _row("apple", "kitchen", "fridge", 0.9, n_mis=2),
    _row("cup", "kitchen", "fridge", 0.3, n_mis=6),
    _row("apple", "kitchen", "counter", 0.5),
    _row("cup", "kitchen", "counter", 0.9),
    _row("apple", "bedroom", "chest", 0.1),
    _row("cup", "bedroom", "chest", 0.2),
    _row("zebra", "kitchen", "fridge", 0.0, split="val"),
]


def test_a_pair_scores_its_mean_over_the_training_objects_whatever_the_object():
    prior = build_prior(ROWS)  # the val row is left out
    assert prior.n_objects == 2
    assert prior.pairs[("kitchen", "fridge")] == pytest.approx(0.6)
    s = prior.score_pairs(["apple", "anything"], ["kitchen", "kitchen"], ["fridge", "fridge"])
    assert s == pytest.approx([0.6, 0.6])
    mis = ReceptaclePrior.from_rows([r for r in ROWS if r.object_split == "train"], target="misplaced")
    assert mis.pairs[("kitchen", "fridge")] == pytest.approx(0.4)


def test_ranking_calls_match_uodms_and_aliases_map_onto_housekeep_names():
    prior = build_prior(ROWS)
    cands = [ReceptacleCandidate("bedroom", "nightstand", "b/n"), ReceptacleCandidate("kitchen", "fridge", "k/f"),
             ReceptacleCandidate("kitchen", "kitchen_island", "k/i")]
    ranked = prior.rank_receptacles("banana", cands)
    assert [rid for rid, _ in ranked] == ["k/i", "k/f", "b/n"]  # island is read as counter: 0.7
    assert ranked[2][1] == pytest.approx(0.15)  # nightstand is read as Housekeep's chest
    m = prior.score_matrix(["a", "b"], cands)
    assert m.shape == (2, 3) and np.allclose(m[0], m[1])


def test_a_pair_without_data_falls_back_or_is_an_error_when_strict():
    prior = build_prior(ROWS)
    # receptacle known in another room: its mean over rooms; room known: the room's mean; else overall
    assert prior.score("bedroom", "fridge") == pytest.approx(0.6)
    assert prior.score("bedroom", "zorb") == pytest.approx(0.15)
    assert prior.score("moon_base", "zorb") == pytest.approx(np.mean([0.6, 0.7, 0.15]))
    assert not prior.has_data("bedroom", "fridge") and prior.has_data("Kitchen", "Fridge")
    strict = ReceptaclePrior(prior.pairs, strict=True)
    with pytest.raises(PriorLabelError, match="no data for receptacle 'zorb' in room 'moon_base'"):
        strict.score_pairs(["cup"], ["moon_base"], ["zorb"])


def test_the_file_round_trips_and_a_bad_one_is_a_clear_error(tmp_path):
    prior = build_prior(ROWS)
    back = ReceptaclePrior.load(prior.save(tmp_path / "p.json"))
    assert back.pairs == prior.pairs and back.n_objects == 2
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "something-else"}))
    with pytest.raises(PriorLabelError, match="not a 'mopor-uodm-prior' file"):
        ReceptaclePrior.load(bad)
    with pytest.raises(PriorLabelError, match="mopor uodm prior"):
        ReceptaclePrior.load(tmp_path / "missing.json")


def test_the_shipped_prior_loads_without_the_data_and_covers_the_catalog():
    from mopor_maniskill.core.receptacle_catalog import ROOM_FURNISHING

    prior = ReceptaclePrior.load(SHIPPED_PRIOR)
    assert prior.n_objects == 110 and len(prior.pairs) == 128
    scores = [prior.score(room, rec) for room, recs in ROOM_FURNISHING.items() for rec in recs]
    assert all(0.0 < s < 1.0 for s in scores)


@pytest.mark.amt_data
def test_the_shipped_prior_is_the_command_output_on_the_train_objects(amt_rows, amt_csv, tmp_path):
    from mopor_maniskill.policies.uodm.cli import main

    assert main(["prior", "--data", str(amt_csv), "--out", str(tmp_path / "p.json")]) == 0
    assert (tmp_path / "p.json").read_text() == SHIPPED_PRIOR.read_text()
    train = [r for r in amt_rows if r.object_split == "train"]
    fridge = [ranking_target(r) for r in train if (r.room, r.receptacle) == ("kitchen", "fridge")]
    assert ReceptaclePrior.load().pairs[("kitchen", "fridge")] == pytest.approx(np.mean(fridge), abs=1e-6)
