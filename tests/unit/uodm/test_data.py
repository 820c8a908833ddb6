import pytest
from mopor_maniskill.policies.uodm.data import (
    AMTRow,
    UODMDataError,
    ranking_target,
    read_amt,
    read_pairs,
    receptacle_phrase,
    words,
)


def _write(tmp_path, text, name="pairs.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_pairs_file_reads_rows_and_keeps_extra_columns(tmp_path):
    p = _write(
        tmp_path, "object,room,receptacle,note\nfrying_pan,kitchen,stove,a\ntowel,bathroom,sink,b\n"
    )
    header, pairs, raw = read_pairs(p)
    assert header == ["object", "room", "receptacle", "note"]
    assert [(q.object, q.room, q.receptacle, q.row) for q in pairs] == [
        ("frying_pan", "kitchen", "stove", 2),
        ("towel", "bathroom", "sink", 3),
    ]
    assert raw[1]["note"] == "b"


def test_pairs_file_missing_column_is_named(tmp_path):
    p = _write(tmp_path, "object,room\nfrying_pan,kitchen\n")
    with pytest.raises(UODMDataError, match=r"missing column\(s\) receptacle"):
        read_pairs(p)


@pytest.mark.parametrize(
    "bad_row, field",
    [("towel,,sink", "room"), ("  ,bathroom,sink", "object"), ("towel,bathroom,___", "receptacle")],
)
def test_pairs_file_empty_label_names_row_and_field(tmp_path, bad_row, field):
    p = _write(tmp_path, f"object,room,receptacle\nfrying_pan,kitchen,stove\n{bad_row}\n")
    with pytest.raises(UODMDataError, match=rf"row 3: field '{field}' is empty"):
        read_pairs(p)


def test_pairs_file_short_row_and_missing_file(tmp_path):
    p = _write(tmp_path, "object,room,receptacle\nfrying_pan,kitchen\n")
    with pytest.raises(UODMDataError, match=r"row 2: field 'receptacle' is missing"):
        read_pairs(p)
    with pytest.raises(UODMDataError, match="file not found"):
        read_pairs(tmp_path / "nope.csv")
    with pytest.raises(UODMDataError, match="no data rows"):
        read_pairs(_write(tmp_path, "object,room,receptacle\n", "empty.csv"))


def test_amt_bad_label_and_score_name_row(tmp_path):
    head = "object,room,receptacle,n_correct,n_misplaced,n_implausible,mean_inverse_rank_score,label,object_split\n"
    ok = "towel,bathroom,sink,5,3,2,0.5,probable,train\n"
    with pytest.raises(UODMDataError, match=r"row 3: label 'maybe'"):
        read_amt(_write(tmp_path, head + ok + "towel,bathroom,toilet,5,3,2,0.5,maybe,train\n"))
    with pytest.raises(UODMDataError, match=r"row 2: mean_inverse_rank_score 1.5"):
        read_amt(_write(tmp_path, head + "towel,bathroom,sink,5,3,2,1.5,probable,train\n"))
    rows = read_amt(_write(tmp_path, head + ok))
    assert rows[0].probable and rows[0].mean_inverse_rank_score == 0.5


def test_label_words():
    assert words("bath_sheet") == "bath sheet"
    assert words("Living_Room") == "living room"
    assert receptacle_phrase("living_room", "coffee_table") == "coffee table in the living room"


def test_ranking_targets_order_misplaced_before_correct():
    put_away = AMTRow("mug", "kitchen", "top_cabinet", 8, 1, 1, 0.7, "probable", "train")
    left_out = AMTRow("mug", "kitchen", "counter", 1, 8, 1, 0.4, "probable", "train")
    assert ranking_target(put_away) == 0.7 and ranking_target(left_out) == 0.4
    assert ranking_target(left_out, "misplaced") == pytest.approx(0.8)
    assert ranking_target(put_away, "misplaced_first") == pytest.approx(0.5)
    assert ranking_target(left_out, "misplaced_first") == pytest.approx(0.85)
    with pytest.raises(ValueError, match="unknown ranking target"):
        ranking_target(left_out, "tidy")
