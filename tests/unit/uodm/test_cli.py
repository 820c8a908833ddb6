import csv

import pytest

from mopor_maniskill.cli import main as mopor


def _write(path, rows):
    path.write_text("\n".join(rows) + "\n")
    return path


@pytest.mark.encoder
def test_score_round_trip_keeps_rows_and_adds_scores(tmp_path, capsys):
    src = _write(
        tmp_path / "in.csv",
        [
            "id,object,room,receptacle",
            "1,frying_pan,kitchen,stove",
            "2,frying pan,bathroom,toilet",
            "3,Wine_Glass,dining_room,cabinet",
        ],
    )
    out = tmp_path / "out" / "scored.csv"
    assert mopor(["uodm", "score", "--pairs", str(src), "--out", str(out), "--no-disk-cache"]) == 0
    rows = list(csv.DictReader(out.open()))
    assert [r["id"] for r in rows] == ["1", "2", "3"]
    assert list(rows[0]) == [
        "id",
        "object",
        "room",
        "receptacle",
        "p_probable",
        "rank_score",
        "score",
    ]
    scores = [float(r["score"]) for r in rows]
    assert scores[0] > scores[1]  # a pan goes on the stove, not the toilet
    assert "wrote 3 scored pairs" in capsys.readouterr().out


def test_score_bad_pairs_file_names_the_row(tmp_path, capsys):
    src = _write(tmp_path / "in.csv", ["object,room,receptacle", "mug,kitchen,sink", "mug,,sink"])
    rc = mopor(
        ["uodm", "score", "--pairs", str(src), "--out", str(tmp_path / "o.csv"), "--no-disk-cache"]
    )
    assert rc == 1
    assert "row 3: field 'room' is empty" in capsys.readouterr().err
    assert not (tmp_path / "o.csv").exists()


def test_score_missing_checkpoint_names_path(tmp_path, capsys):
    src = _write(tmp_path / "in.csv", ["object,room,receptacle", "mug,kitchen,sink"])
    missing = tmp_path / "nowhere.pt"
    rc = mopor(
        [
            "uodm",
            "score",
            "--pairs",
            str(src),
            "--out",
            str(tmp_path / "o.csv"),
            "--weights",
            str(missing),
        ]
    )
    assert rc == 1 and str(missing) in capsys.readouterr().err


def test_usage_lists_subcommands(capsys):
    assert mopor(["uodm"]) == 0
    out = capsys.readouterr().out
    assert all(s in out for s in ("train", "score", "eval"))
    assert mopor(["uodm", "fly"]) == 2


@pytest.mark.encoder
@pytest.mark.amt_data
def test_eval_prints_model_beside_baselines(amt_csv, capsys):
    assert mopor(["uodm", "eval", "--data", str(amt_csv), "--split", "val", "--no-disk-cache"]) == 0
    out = capsys.readouterr().out
    table = {
        ln.split()[0]: ln.split()[1:]
        for ln in out.splitlines()
        if ln.startswith("  ")
        and ln.split()[0] in ("uodm", "random", "zero_shot_cosine", "train_prior")
    }
    assert set(table) == {"uodm", "random", "zero_shot_cosine", "train_prior"}
    ndcg = {k: float(v[0]) for k, v in table.items()}
    assert ndcg["uodm"] > ndcg["random"] + 0.2 and ndcg["uodm"] > ndcg["zero_shot_cosine"] + 0.2
    assert all(int(v[2]) == 27 for v in table.values())
