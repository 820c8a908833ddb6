"""benchmarks/table1_checks.py's search targets read a Table 1 run as the search issue states them."""

from pathlib import Path

from mopor_maniskill.eval.results import fill_oracle_ttl, read_rows

ROOT = Path(__file__).resolve().parents[3]


def test_the_search_targets_of_table1_seed53_are_the_issues_starting_figures(bench):
    rows = fill_oracle_ttl(read_rows(ROOT / "results" / "table1-seed53" / "episodes.csv"))
    lines = bench("table1_checks").search_checks(rows)
    assert "multi-10-po: TTL ours / oracle <= 1.25: no (1.42, paired over 20)" in lines
    assert "multi-10-fo: TTL ours / ours-rs <= 0.88: yes (0.83, paired over 20)" in lines
    assert any(line.startswith("multi-20-po: pooled EOD ours / ours-rs >= 1.5: no (1.26") for line in lines)
    assert "multi-20-po: ours success where the exploration saw every object >= 0.95: yes (19/20)" in lines


def test_the_paired_intervals_of_table1_seed53_say_which_gaps_are_clear(bench):
    rows = fill_oracle_ttl(read_rows(ROOT / "results" / "table1-seed53" / "episodes.csv"))
    lines = bench("table1_checks").interval_checks(rows)
    assert len(lines) == 12  # four claims on each of three splits
    assert lines[0].startswith("multi-10-po: paired 95% interval of TTL ours - ours-hp excludes 0: no (-5.503")
    assert lines[4].startswith("multi-10-fo: paired 95% interval of TTL ours - ours-hp excludes 0: yes (-13.660")
    assert any(line.startswith("multi-20-po: paired 95% interval of EOD ours - ours-rs excludes 0: no") for line in lines)
