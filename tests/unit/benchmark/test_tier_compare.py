"""benchmarks/tier_compare.py pairs a run's two asset tiers as results/real-tier-seed4141 reports them."""

import dataclasses
from pathlib import Path

from mopor_maniskill.eval.results import read_rows

ROOT = Path(__file__).resolve().parents[3]
RUN = ROOT / "results" / "real-tier-seed4141"


def test_seed4141_pairs_as_its_readme_table_says(bench):
    mod = bench("tier_compare")
    records = mod.compare(read_rows(RUN / "primitive_episodes.csv"), read_rows(RUN / "real_episodes.csv"))
    by = {(r["split"], r["method"]): r for r in records}
    assert len(by) == 10
    ours_po = by[("multi-10-po", "ours")]
    assert (ours_po["success_primitive"], ours_po["success_real"], ours_po["both"]) == (10, 10, 10)
    assert round(ours_po["ttl_primitive"], 1) == 86.4 and round(ours_po["ttl_real"], 1) == 89.3
    assert round(by[("multi-10-fo", "ours")]["ttl_ratio"], 3) == 0.960
    assert by[("multi-10-po", "oracle")]["max_ttl_diff"] < 1e-6
    lines = mod.checks(records)
    assert "ours success on real >= 0.95: yes (20/20 = 1.000)" in lines
    assert lines[-1].startswith("every method's mean TTL on real within 5% of primitive (episodes both solved): yes")


def test_a_real_tier_failure_fails_the_success_check(bench):
    mod = bench("tier_compare")
    prim = read_rows(RUN / "primitive_episodes.csv")
    real = read_rows(RUN / "real_episodes.csv")
    real = [dataclasses.replace(r, success=False, error="[gave_up] not found") if r.method == "ours" and r.episode_index < 2
            else r for r in real]
    lines = mod.checks(mod.compare(prim, real))
    assert "ours success on real >= 0.95: no (16/20 = 0.800)" in lines
    assert "ours real within one episode of primitive: no (16 real, 20 primitive)" in lines
