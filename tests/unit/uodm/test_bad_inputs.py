"""Bad inputs to ``mopor uodm``: labels UODM has no grounds to score are flagged, output paths
are checked before any work, and a file that is not a checkpoint says so plainly.

No transformer is loaded: the encoder's ``_encode`` is a deterministic stand-in (the scores are
meaningless, the CLI's behaviour around them is what is tested).
"""

from __future__ import annotations

import csv
import zlib

import numpy as np
import pytest
from mopor_maniskill.policies.uodm import cli as uodm_cli
from mopor_maniskill.policies.uodm.encoder import TextEncoder
from mopor_maniskill.policies.uodm.model import (
    SHIPPED_WEIGHTS,
    UODM,
    UODMCheckpointError,
    read_checkpoint,
)
from mopor_maniskill.policies.uodm.vocabulary import Vocabulary, read_sidecar, unknown_labels

from mopor_maniskill.cli import main as mopor


@pytest.fixture
def no_model(monkeypatch):
    def encode(self, texts):
        return np.stack([np.random.default_rng(zlib.crc32(t.encode())).standard_normal(self.dim)
                         .astype(np.float32) for t in texts])

    monkeypatch.setattr(TextEncoder, "_encode", encode)


def pairs_file(tmp_path, rows):
    path = tmp_path / "pairs.csv"
    path.write_text("object,room,receptacle\n" + "".join(f"{o},{r},{c}\n" for o, r, c in rows))
    return path


def score(tmp_path, rows, *extra):
    out = tmp_path / "scored.csv"
    rc = mopor(["uodm", "score", "--pairs", str(pairs_file(tmp_path, rows)), "--out", str(out),
                "--no-disk-cache", *extra])
    return rc, out


def warning_lines(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if "warning" in ln]


def test_unknown_labels_are_named_in_one_warning_line(tmp_path, no_model, capsys):
    rows = [("mug", "kitchen", "sink"), ("mug", "moon_base", "sink"), ("zorblax", "kitchen", "warp_core")]
    rc, out = score(tmp_path, rows)
    assert rc == 0 and len(list(csv.DictReader(out.open()))) == 3  # still scored, all rows kept
    (line,) = warning_lines(capsys.readouterr().err)
    assert all(w in line for w in ("'moon_base'", "'zorblax'", "'warp_core'"))
    assert "'kitchen'" not in line and "'mug'" not in line and "'sink'" not in line


def test_known_labels_score_silently(tmp_path, no_model, capsys):
    # Housekeep train vocabulary, the project catalogs, aliases and synonyms, any spelling
    rows = [("antidepressant", "bathroom", "bottom_cabinet"), ("Alarm Clock", "bedroom", "nightstand"),
            ("cereal_box", "office", "desk"), ("book", "tv_room", "couch"), ("apple", "Living_Room", "Coffee Table")]
    rc, _ = score(tmp_path, rows)
    assert rc == 0 and warning_lines(capsys.readouterr().err) == []


def test_shipped_weights_carry_their_training_vocabulary():
    _, _, _, info = read_checkpoint(SHIPPED_WEIGHTS)
    side = read_sidecar(SHIPPED_WEIGHTS)
    assert side is not None and len(side["objects"]) == info["train_objects"]
    model = UODM.load(SHIPPED_WEIGHTS, cache_dir=None)
    assert model.records_vocabulary


def test_unknown_labels_keys_on_the_scoring_alias_mapping():
    vocab = Vocabulary(objects=frozenset({"mug"}), rooms=frozenset({"home_office"}),
                       receptacles=frozenset({"chest"}))
    assert unknown_labels(vocab, ["Mug"], ["office"], ["nightstand"]) == {}  # office→home_office, nightstand→chest
    assert unknown_labels(vocab, ["mug", "cup"], ["office"], ["shelf"]) == {"object": ["cup"], "receptacle": ["shelf"]}


def test_score_unwritable_out_is_refused_before_scoring(tmp_path, monkeypatch, capsys):
    def refuse(*a, **k):
        raise AssertionError("the model was loaded: --out was not checked first")

    monkeypatch.setattr(uodm_cli, "_load", refuse)
    (tmp_path / "a_file").write_text("x")
    for out in (tmp_path, tmp_path / "a_file" / "scored.csv"):
        rc = mopor(["uodm", "score", "--pairs", str(pairs_file(tmp_path, [("mug", "kitchen", "sink")])),
                    "--out", str(out), "--no-disk-cache"])
        assert rc == 2 and "--out" in capsys.readouterr().err


def test_train_unwritable_out_is_refused_before_reading_data(tmp_path, monkeypatch, capsys):
    def refuse(*a, **k):
        raise AssertionError("the data were read: --out was not checked first")

    monkeypatch.setattr(uodm_cli, "read_amt", refuse)
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "uodm.pt").mkdir()  # a directory where the checkpoint goes
    for out in (tmp_path / "a_file", tmp_path / "a_file" / "sub", tmp_path / "out"):
        assert mopor(["uodm", "train", "--data", str(tmp_path / "amt.csv"), "--out", str(out)]) == 2
        assert "--out" in capsys.readouterr().err


def test_eval_k_below_one_is_refused(tmp_path, capsys):
    assert mopor(["uodm", "eval", "--data", str(tmp_path / "amt.csv"), "--k", "0"]) == 2
    assert "--k" in capsys.readouterr().err


@pytest.mark.parametrize("kind", ["text", "empty", "pickle", "planner checkpoint"])
def test_a_file_that_is_not_a_uodm_checkpoint_says_so_plainly(tmp_path, capsys, kind):
    import pickle

    from mopor_maniskill.policies.planner.checkpoint import DEFAULT_CHECKPOINT
    path = tmp_path / "weights.pt"
    if kind == "text":
        path.write_text("these are not weights\n")
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "pickle":
        path.write_bytes(pickle.dumps({"format": "mopor-uodm"}))
    else:
        path = DEFAULT_CHECKPOINT
    with pytest.raises(UODMCheckpointError) as e:
        read_checkpoint(path)
    assert "weights_only" not in str(e.value)  # torch's advice to load unsafely is never passed on
    rc, out = score(tmp_path, [("mug", "kitchen", "sink")], "--weights", str(path))
    err = capsys.readouterr().err
    assert rc == 1 and str(path) in err and "weights_only" not in err and "Traceback" not in err
    assert not out.exists()
