"""Training on a small subset: reproducible with a seed, and the train command writes a loadable model."""

import pytest
import torch
from mopor_maniskill.policies.uodm import UODM
from mopor_maniskill.policies.uodm.model import UODMConfig
from mopor_maniskill.policies.uodm.train import TrainConfig, train_uodm

from mopor_maniskill.cli import main as mopor

pytestmark = [pytest.mark.encoder, pytest.mark.amt_data]

SMALL = UODMConfig(filter_hidden=(32,), ranking_hidden=(32,))


def _train(rows, encoder, seed):
    cfg = TrainConfig(seed=seed, epochs=2, patience=2, max_train_objects=6, val_split="val")
    return train_uodm(rows, SMALL, cfg, encoder=encoder, log=None)


def _same(a, b):
    return all(torch.equal(x, y) for x, y in zip(a.state_dict().values(), b.state_dict().values()))


def test_same_seed_same_weights_other_seed_differs(amt_rows, encoder):
    a, b, c = (
        _train(amt_rows, encoder, 3),
        _train(amt_rows, encoder, 3),
        _train(amt_rows, encoder, 4),
    )
    assert _same(a.model.filter_net, b.model.filter_net) and _same(
        a.model.ranking_net, b.model.ranking_net
    )
    assert a.history == b.history
    assert not _same(a.model.filter_net, c.model.filter_net)
    assert a.model.train_info["train_objects"] == 6 and a.val.n_objects == 27


def test_train_command_writes_a_loadable_checkpoint(amt_csv, tmp_path, capsys):
    rc = mopor(
        [
            "uodm",
            "train",
            "--data",
            str(amt_csv),
            "--out",
            str(tmp_path),
            "--train.epochs",
            "1",
            "--train.max-train-objects",
            "4",
            "--model.filter-hidden",
            "16",
            "--model.ranking-hidden",
            "16",
        ]
    )
    assert rc == 0
    out = capsys.readouterr().out
    assert "val NDCG@5" in out and "27 val objects" in out
    model = UODM.load(tmp_path / "uodm.pt", cache_dir=None)
    assert model.config.filter_hidden == (16,) and model.train_info["seed"] == 0


def test_eval_rejects_unknown_split(amt_csv, tmp_path, capsys):
    rc = mopor(["uodm", "eval", "--data", str(amt_csv), "--split", "test", "--no-disk-cache"])
    assert rc == 1 and "no rows with object_split='test'" in capsys.readouterr().err


def test_misplaced_target_trains_the_ranking_network_on_misplaced_counts(amt_rows, encoder):
    base = _train(amt_rows, encoder, 3)
    cfg = TrainConfig(seed=3, epochs=2, patience=2, max_train_objects=6, score_target="misplaced")
    mis = train_uodm(amt_rows, SMALL, cfg, encoder=encoder, log=None)
    assert mis.model.train_info["train_config"]["score_target"] == "misplaced"
    # same seed, same filter targets: the filter network trains alike, the ranking network not
    assert [h["filter_ce"] for h in mis.history] == [h["filter_ce"] for h in base.history]
    assert [h["ranking_mse"] for h in mis.history] != [h["ranking_mse"] for h in base.history]


def test_an_unknown_score_target_is_refused_naming_the_known_ones():
    with pytest.raises(ValueError, match="misplaced_first"):
        TrainConfig(score_target="correct")
