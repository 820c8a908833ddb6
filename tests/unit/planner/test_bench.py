"""`mopor planner bench` writes one row per method and N with the documented columns."""

import csv

from mopor_maniskill.policies.planner.bench import COLUMNS, BenchArgs, bench, write_csv
from mopor_maniskill.policies.planner.cli import main


def test_bench_rows_and_csv(tmp_path):
    args = BenchArgs(objects=(5, 7), episodes=2, seed=3, methods=("hp", "nearest", "random", "oracle"),
                     observability="partial")
    rows = bench(args, log=lambda s: None)
    assert {(r["method"], r["n_objects"]) for r in rows} >= {(m, n) for m in ("hp", "nearest", "random", "oracle") for n in (5, 7)}
    for r in rows:
        if r["method"] in ("hp", "nearest", "random"):
            assert r["success_rate"] == 1.0 and r["ratio_to_oracle_mean"] >= 0.98  # oracle fixes which swap member buffers
    p = write_csv(rows, tmp_path / "b.csv")
    with p.open() as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == COLUMNS
        assert len(list(reader)) == len(rows)


def test_cli_usage_and_unknown_subcommand(capsys):
    assert main([]) == 0 and "train" in capsys.readouterr().out
    assert main(["nope"]) == 2
