"""eval.summary and eval.merge: Table 1 numbers on hand-built rows, the plot, run.json, merging."""

import csv
import dataclasses
import json
import math
import re

import pytest

from mopor_maniskill.eval import summary as summary_mod
from mopor_maniskill.eval.merge import merge_runs
from mopor_maniskill.eval.results import ResultsWriter, fill_oracle_ttl, read_rows
from mopor_maniskill.eval.rows import EpisodeRow
from mopor_maniskill.eval.summary import (
    git_sha,
    order_methods,
    plot_ttl_vs_objects,
    summarize,
    write_run_json,
    write_summary_csv,
    write_summary_md,
)

NAN = math.nan


BASE = EpisodeRow(
    episode_id="e", split="multi-10-po", method="ours", seed=7, episode_index=0, n_objects=10,
    n_visible=6, n_po=4, n_fo=0, n_swap_pairs=2, success=True, n_steps=20, n_search_attempts=8,
    n_unseen_found=4, srn=0.5, eod=0.5, ttl_m=40.0, traversal_m=40.0, oracle_ttl_m=NAN,
    exploration_m=0.0, perception_s=0.1, planning_s=0.2, skills_s=0.3, wall_s=1.0, error="",
    config_hash="abc123", git_sha="deadbeef")


def make_row(**kw) -> EpisodeRow:
    return dataclasses.replace(BASE, **kw)


def hand_rows() -> list[EpisodeRow]:
    fo = {"split": "multi-10-fo", "n_po": 0, "n_fo": 4}
    return fill_oracle_ttl([
        make_row(episode_index=0),
        make_row(episode_index=1, n_steps=40, srn=0.25, n_search_attempts=4, eod=1.0, ttl_m=60.0),
        make_row(episode_index=2, success=False, srn=0.0, n_search_attempts=0, eod=NAN, ttl_m=NAN,
                 traversal_m=80.0, error="step limit"),
        make_row(method="oracle", episode_index=0, srn=1.0, n_search_attempts=0, eod=NAN, ttl_m=30.0),
        make_row(method="oracle", episode_index=1, srn=1.0, n_search_attempts=0, eod=NAN, ttl_m=30.0),
        make_row(method="oracle", episode_index=2, srn=1.0, n_search_attempts=0, eod=NAN, ttl_m=20.0),
        make_row(method="ours-ge", episode_index=0, success=False, srn=0.0, n_search_attempts=0, eod=NAN,
                 ttl_m=NAN, **fo),
        make_row(method="ours-ge", episode_index=1, success=False, srn=0.0, n_search_attempts=0, eod=NAN,
                 ttl_m=NAN, **fo),
        make_row(method="oracle", episode_index=0, srn=1.0, n_objects=10, ttl_m=25.0, eod=NAN,
                 n_search_attempts=0, **fo),
    ])


def test_summary_numbers():
    recs = {(r["split"], r["method"]): r for r in summarize(hand_rows())}
    ours = recs[("multi-10-po", "ours")]
    assert ours["episodes"] == 3 and ours["successes"] == 2 and ours["errors"] == 1
    assert ours["success_rate"] == pytest.approx(2 / 3)
    assert ours["srn"] == pytest.approx(0.25)  # (0.5 + 0.25 + 0) / 3, failures count
    # pooled: 3 x 4 unseen over 8 + 4 + 0 attempts; the episode that needed no search counts
    assert ours["eod"] == pytest.approx(1.0)
    # the mean over the episodes that searched leaves it out
    assert ours["eod_mean_searched"] == pytest.approx(0.75) and ours["eod_episodes"] == 2
    assert ours["ttl_m"] == pytest.approx(50.0) and ours["ttl_episodes"] == 2
    assert ours["paired_episodes"] == 2 and ours["oracle_ttl_m"] == pytest.approx(30.0)
    assert ours["ttl_over_oracle"] == pytest.approx(50 / 30)
    assert (ours["n_objects"], ours["n_visible"], ours["n_po"], ours["n_fo"]) == (10, 6, 4, 0)
    ge = recs[("multi-10-fo", "ours-ge")]
    assert ge["srn"] == 0.0 and math.isnan(ge["eod"]) and math.isnan(ge["ttl_m"]) and ge["eod_episodes"] == 0
    assert recs[("multi-10-po", "oracle")]["ttl_over_oracle"] == pytest.approx(1.0)
    # splits by (objects, F.O.), methods in the default order
    assert [(r["split"], r["method"]) for r in summarize(hand_rows())] == [
        ("multi-10-po", "ours"), ("multi-10-po", "oracle"), ("multi-10-fo", "ours-ge"),
        ("multi-10-fo", "oracle")]


def test_order_methods():
    assert order_methods(["zz", "oracle", "ours-gt", "ours", "aa"]) == ["ours", "ours-gt", "oracle", "aa", "zz"]
    assert order_methods(["ours", "oracle"], ["oracle"]) == ["oracle", "ours"]


def test_summary_csv_writes_nc(tmp_path):
    write_summary_csv(hand_rows(), tmp_path / "summary.csv")
    with open(tmp_path / "summary.csv") as f:
        recs = list(csv.DictReader(f))
    ge = next(r for r in recs if r["method"] == "ours-ge")
    assert ge["eod"] == "NC" and ge["ttl_m"] == "NC" and float(ge["srn"]) == 0.0
    ours = next(r for r in recs if r["method"] == "ours")
    assert float(ours["eod"]) == pytest.approx(1.0) and float(ours["eod_mean_searched"]) == pytest.approx(0.75)


def test_summary_md_has_table1_layout(tmp_path):
    text = write_summary_md(hand_rows(), tmp_path / "summary.md")
    assert (tmp_path / "summary.md").read_text() == text
    lines = text.splitlines()
    header = next(ln for ln in lines if ln.startswith("| Split | N |"))
    assert header.startswith("| Split | N | Visible | P.O. | F.O. | Swap | Ours SRN | Ours EOD | Ours TTL | "
                             "Ours-GE SRN | Ours-GE EOD | Ours-GE TTL | Oracle SRN |")
    po = next(ln for ln in lines if ln.startswith("| multi-10-po | 10 | 6 | 4 | 0 | 2 |"))
    cells = [c.strip() for c in po.strip("|").split("|")]
    assert cells[6:9] == ["0.25", "1.00", "50.00"]
    assert cells[9:12] == ["—", "—", "—"]  # ours-ge did not run on this split
    fo = next(ln for ln in lines if ln.startswith("| multi-10-fo |"))
    cells = [c.strip() for c in fo.strip("|").split("|")]
    assert cells[9:12] == ["0.00", "NC", "NC"]  # the paper's Ours-GE on F.O.
    assert lines.index(po) < lines.index(fo)


def test_plot_written(tmp_path):
    p = plot_ttl_vs_objects(hand_rows() + [make_row(n_objects=20, split="multi-20-po", ttl_m=90.0)],
                            tmp_path / "ttl.png")
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    empty = plot_ttl_vs_objects([make_row(success=False, ttl_m=NAN)], tmp_path / "none.png")
    assert empty.stat().st_size > 0


def test_run_json(tmp_path, monkeypatch):
    info = write_run_json(tmp_path / "run.json", {"camera": 128}, ["mopor", "eval"], started=0.0)
    back = json.loads((tmp_path / "run.json").read_text())
    assert back == info and back["config"] == {"camera": 128} and back["argv"] == ["mopor", "eval"]
    assert set(back["versions"]) == {"python", "torch", "numpy", "mani_skill", "sapien", "mopor_maniskill"}
    assert back["started"].startswith("1970-01-01") and back["ended"] and back["hostname"]
    assert re.fullmatch(r"[0-9a-f]{40}(-dirty)?|unknown", git_sha())
    assert write_run_json(tmp_path / "r2.json", {}, [], ended=False)["ended"] is None
    monkeypatch.setattr(summary_mod, "_REPO", tmp_path)
    assert git_sha() == "unknown"
    monkeypatch.setattr(summary_mod, "_version", lambda d: "not installed")
    assert summary_mod.versions()["torch"] == "not installed"


def _write(folder, rows):
    with ResultsWriter(folder / "episodes.csv") as w:
        w.write_many(rows)


def test_merge_keeps_identical_duplicates_and_fills_oracle(tmp_path):
    rows = hand_rows()
    a, b = tmp_path / "shard0", tmp_path / "shard1"
    _write(a, rows[:5])
    # the same key rerun elsewhere: other timings and SHA, same results -> kept once
    dup = [dataclasses.replace(rows[4], wall_s=9.0, git_sha="other", oracle_ttl_m=NAN)]
    _write(b, dup + rows[5:])
    out = tmp_path / "merged"
    merged = merge_runs([a, b], out)
    assert len(merged) == len(rows) and [r.key for r in merged] == [r.key for r in rows]
    assert [r.key for r in read_rows(out / "episodes.csv")] == [r.key for r in rows]
    ours0 = next(r for r in merged if r.method == "ours" and r.episode_index == 0)
    assert ours0.oracle_ttl_m == 30.0
    for name in ("summary.csv", "summary.md", "ttl_vs_objects.png", "run.json"):
        assert (out / name).stat().st_size > 0
    run = json.loads((out / "run.json").read_text())
    assert [d["path"] for d in run["merged_inputs"]] == [str(a), str(b)] and run["duplicates_dropped"] == 1
    assert "| multi-10-po |" in (out / "summary.md").read_text()


def test_merge_conflicting_duplicate_is_an_error(tmp_path):
    rows = hand_rows()
    a, b = tmp_path / "runA", tmp_path / "runB"
    _write(a, rows[:2])
    _write(b, [dataclasses.replace(rows[0], srn=0.4, n_steps=25)])
    with pytest.raises(ValueError) as e:
        merge_runs([a, b], tmp_path / "out")
    msg = str(e.value)
    assert "('multi-10-po', 7, 0, 'ours')" in msg and "runA" in msg and "runB" in msg and "srn" in msg
    assert not (tmp_path / "out" / "episodes.csv").exists()
