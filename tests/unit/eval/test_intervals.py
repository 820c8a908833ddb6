"""eval.intervals: the paired bootstrap intervals of Table 1's claims, on hand-built rows."""

import dataclasses
import math

import pytest

from mopor_maniskill.eval.intervals import (
    CLAIMS,
    Claim,
    mean_interval,
    paired_interval,
    table1_intervals,
)
from mopor_maniskill.eval.rows import EpisodeRow
from mopor_maniskill.eval.summary import summarize, write_summary_md

BASE = EpisodeRow(
    episode_id="e", split="multi-10-po", method="ours", seed=7, episode_index=0, n_objects=10,
    n_visible=6, n_po=4, n_fo=0, n_swap_pairs=2, success=True, n_steps=20, n_search_attempts=4,
    n_unseen_found=4, srn=0.5, eod=1.0, ttl_m=40.0, traversal_m=40.0, oracle_ttl_m=math.nan,
    exploration_m=0.0, perception_s=0.1, planning_s=0.2, skills_s=0.3, wall_s=1.0, error="",
    config_hash="abc123", git_sha="deadbeef")
TTL_HP = Claim("ttl_diff", "ours", "ours-hp", "<")


def row(**kw) -> EpisodeRow:
    return dataclasses.replace(BASE, **kw)


def test_a_constant_paired_gap_is_its_own_interval_and_excludes_zero():
    rows = [row(episode_index=i, ttl_m=50.0 + 3 * i) for i in range(12)]
    rows += [row(method="ours-hp", episode_index=i, ttl_m=60.0 + 3 * i) for i in range(12)]
    iv = paired_interval(rows, "multi-10-po", TTL_HP)
    assert (iv.estimate, iv.low, iv.high, iv.n) == pytest.approx((-10.0, -10.0, -10.0, 12))
    assert iv.excludes_null and iv.holds


def test_noise_around_no_difference_gives_an_interval_across_zero():
    gaps = [5.0, -5.0, 4.0, -4.0, 6.0, -6.0, 3.0, -3.0, 5.0, -5.0]
    rows = [row(episode_index=i, ttl_m=60.0 + g) for i, g in enumerate(gaps)]
    rows += [row(method="ours-hp", episode_index=i, ttl_m=60.0) for i in range(len(gaps))]
    iv = paired_interval(rows, "multi-10-po", TTL_HP)
    assert iv.estimate == pytest.approx(0.0)
    assert iv.low < 0.0 < iv.high
    assert not iv.excludes_null and not iv.holds


def test_ttl_pairs_only_the_episodes_both_solved_and_ignore_other_splits():
    rows = [row(episode_index=0, ttl_m=50.0), row(episode_index=1, ttl_m=10.0, success=False),
            row(method="ours-hp", episode_index=0, ttl_m=55.0), row(method="ours-hp", episode_index=1, ttl_m=90.0),
            row(method="ours-hp", episode_index=2, ttl_m=90.0),
            row(split="multi-10-fo", episode_index=0, ttl_m=500.0)]
    iv = paired_interval(rows, "multi-10-po", TTL_HP)
    assert iv.n == 1 and iv.estimate == pytest.approx(-5.0)


def test_estimates_equal_the_summary_cells_on_shared_episodes():
    rows = []
    for i in range(8):
        rows.append(row(episode_index=i, n_search_attempts=2 + i % 3, srn=0.4 + 0.05 * (i % 2), ttl_m=40.0 + i))
        rows.append(row(method="ours-rs", episode_index=i, n_search_attempts=5 + i % 4, srn=0.3, ttl_m=45.0 + i))
        rows.append(row(method="ours-gt", episode_index=i, n_search_attempts=2, srn=0.5, ttl_m=39.0 + i))
        rows.append(row(method="oracle", episode_index=i, n_search_attempts=0, srn=1.0, ttl_m=30.0 + i))
    rec = {r["method"]: r for r in summarize(rows)}
    by = {iv.claim.label: iv for iv in table1_intervals(rows)}
    assert set(by) == {"EOD ours - ours-rs", "SRN ours-gt - ours", "TTL ours / oracle"}  # no ours-hp rows
    assert by["EOD ours - ours-rs"].estimate == pytest.approx(rec["ours"]["eod"] - rec["ours-rs"]["eod"])
    assert by["SRN ours-gt - ours"].estimate == pytest.approx(rec["ours-gt"]["srn"] - rec["ours"]["srn"])
    assert by["TTL ours / oracle"].estimate == pytest.approx(rec["ours"]["ttl_m"] / rec["oracle"]["ttl_m"])
    for iv in by.values():
        assert iv.low <= iv.estimate <= iv.high


def test_eod_without_any_search_is_not_computable():
    rows = [row(episode_index=i, n_search_attempts=0) for i in range(3)]
    rows += [row(method="ours-rs", episode_index=i, n_search_attempts=2) for i in range(3)]
    iv = paired_interval(rows, "multi-10-po", CLAIMS[1])
    assert math.isnan(iv.estimate) and not iv.excludes_null and not iv.holds


def test_intervals_are_seeded_and_srn_ties_hold():
    rows = [row(episode_index=i, srn=0.1 * i) for i in range(10)]
    rows += [row(method="ours-gt", episode_index=i, srn=0.1 * i) for i in range(10)]
    a = paired_interval(rows, "multi-10-po", CLAIMS[2])
    assert a == paired_interval(rows, "multi-10-po", CLAIMS[2])
    assert a.estimate == pytest.approx(0.0) and a.holds and not a.excludes_null


def test_mean_interval_brackets_the_mean():
    lo, hi = mean_interval([1.0, 2.0, 3.0, 4.0, 10.0])
    assert lo < 4.0 < hi
    assert mean_interval([7.0]) == (7.0, 7.0)
    assert all(math.isnan(v) for v in mean_interval([]))


def test_summary_md_lists_the_intervals(tmp_path):
    rows = [row(episode_index=i, ttl_m=50.0 + i) for i in range(5)]
    rows += [row(method="ours-hp", episode_index=i, ttl_m=58.0 + i) for i in range(5)]
    text = write_summary_md(rows, tmp_path / "summary.md")
    assert "## Paired differences (95% bootstrap intervals)" in text
    assert "| multi-10-po | TTL ours - ours-hp | 5 | -8.000 | [-8.000, -8.000] | < 0 | yes | yes |" in text
