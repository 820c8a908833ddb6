"""eval.results: episodes.csv writing, torn last records, resume keys, header checks, oracle TTL."""

import dataclasses
import math
import warnings

import pytest

from mopor_maniskill.eval.results import (
    ResultsWriter,
    fill_oracle_ttl,
    finished_keys,
    read_rows,
    rewrite,
)
from mopor_maniskill.eval.rows import COLUMNS, EpisodeRow

NAN = math.nan


BASE = EpisodeRow(
    episode_id="multi-10-po-0000", split="multi-10-po", method="ours", seed=7, episode_index=0, n_objects=10,
    n_visible=6, n_po=4, n_fo=0, n_swap_pairs=2, success=True, n_steps=20, n_search_attempts=8,
    n_unseen_found=4, srn=0.5, eod=0.5, ttl_m=37.25, traversal_m=37.25, oracle_ttl_m=NAN,
    exploration_m=3.0, perception_s=0.1, planning_s=0.2, skills_s=0.3, wall_s=1.0, error="",
    config_hash="abc123", git_sha="deadbeef")


def make_row(**kw) -> EpisodeRow:
    return dataclasses.replace(BASE, **kw)


def same(a: EpisodeRow, b: EpisodeRow) -> bool:
    da, db = a.to_dict(), b.to_dict()
    return all(da[k] == db[k] or (isinstance(da[k], float) and math.isnan(da[k]) and math.isnan(db[k]))
               for k in da)


ROWS = [
    make_row(),
    make_row(episode_index=1, method="oracle", srn=0.9, eod=NAN, n_search_attempts=0, ttl_m=30.0),
    make_row(episode_index=2, success=False, srn=0.0, ttl_m=NAN, traversal_m=12.5,
             error='RuntimeError: boom\n  at "step", 3,4\x0c\u2028end'),
]


def test_writer_round_trip_and_header_once(tmp_path):
    p = tmp_path / "out" / "episodes.csv"
    with ResultsWriter(p) as w:
        w.write(ROWS[0])
    with ResultsWriter(p) as w:  # reopening appends, no second header
        w.write_many(ROWS[1:])
    text = p.read_text()
    assert text.count("episode_id,split") == 1
    assert text.splitlines()[0] == ",".join(COLUMNS)
    back = read_rows(p)
    assert len(back) == 3 and all(same(a, b) for a, b in zip(back, ROWS))
    assert back[2].error == ROWS[2].error and math.isnan(back[1].eod)


def test_torn_last_line_is_skipped_and_cut_before_appending(tmp_path):
    p = tmp_path / "episodes.csv"
    with ResultsWriter(p) as w:
        w.write_many(ROWS[:2])
    full = p.read_bytes()
    with ResultsWriter(p) as w:
        w.write(ROWS[2])
    whole = p.read_bytes()
    # a kill anywhere inside the last record (in the multi-line error field too) loses only it
    for cut in range(len(full) + 1, len(whole)):
        p.write_bytes(whole[:cut])
        with pytest.warns(UserWarning, match="torn"):
            back = read_rows(p)
        assert len(back) == 2 and all(same(a, b) for a, b in zip(back, ROWS))
    p.write_bytes(whole[:len(full) + 40])
    with pytest.warns(UserWarning, match="torn"):
        w = ResultsWriter(p)
    w.write(ROWS[2])
    w.close()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        back = read_rows(p)
    assert len(back) == 3 and same(back[2], ROWS[2])


def test_torn_header_starts_over(tmp_path):
    p = tmp_path / "episodes.csv"
    p.write_text(",".join(COLUMNS)[:30])
    with pytest.warns(UserWarning):
        assert read_rows(p) == []
    with pytest.warns(UserWarning, match="torn"):
        w = ResultsWriter(p)
    w.write(ROWS[0])
    w.close()
    assert len(read_rows(p)) == 1 and p.read_text().count("episode_id") == 1


def test_finished_keys_for_resume(tmp_path):
    p = tmp_path / "episodes.csv"
    assert finished_keys(p) == set()
    with ResultsWriter(p) as w:
        w.write_many(ROWS)
    assert finished_keys(p) == {("multi-10-po", 7, 0, "ours"), ("multi-10-po", 7, 1, "oracle"),
                                ("multi-10-po", 7, 2, "ours")}


def test_header_mismatch_is_a_clear_error(tmp_path):
    p = tmp_path / "episodes.csv"
    p.write_text("episode_id,split,method,old_column\nx,y,z,1\n")
    with pytest.raises(ValueError, match="different header"):
        ResultsWriter(p)
    with pytest.raises(ValueError, match="different header"):
        read_rows(p)
    assert p.read_text().startswith("episode_id,split,method,old_column")  # untouched


def test_corrupt_middle_record_is_an_error(tmp_path):
    p = tmp_path / "episodes.csv"
    rewrite(p, ROWS)
    lines = p.read_text().split("\n")
    lines[1] = lines[1].rsplit(",", 3)[0]
    p.write_text("\n".join(lines))
    with pytest.raises(ValueError, match="line 2"):
        read_rows(p)


def test_rewrite_is_atomic_and_exact(tmp_path):
    p = tmp_path / "episodes.csv"
    rewrite(p, ROWS)
    rewrite(p, ROWS[:1])
    assert [r.key for r in read_rows(p)] == [ROWS[0].key]
    assert [f.name for f in tmp_path.iterdir()] == ["episodes.csv"]


def test_fill_oracle_ttl():
    rows = [make_row(episode_index=0, method="ours", ttl_m=40.0),
            make_row(episode_index=0, method="oracle", ttl_m=30.0),
            make_row(episode_index=1, method="ours", ttl_m=50.0),  # no oracle row: unchanged
            make_row(episode_index=2, method="oracle", success=False, ttl_m=NAN),
            make_row(episode_index=2, method="ours", ttl_m=20.0),
            make_row(split="multi-10-fo", episode_index=0, method="ours", ttl_m=10.0)]
    out = fill_oracle_ttl(rows)
    assert [r.oracle_ttl_m for r in out[:2]] == [30.0, 30.0]
    assert math.isnan(out[2].oracle_ttl_m) and math.isnan(out[4].oracle_ttl_m)
    assert math.isnan(out[5].oracle_ttl_m)  # another split's episode 0
    assert [r.key for r in out] == [r.key for r in rows]
