"""Compare one evaluation run on the two asset tiers, from their ``episodes.csv`` files.

    .venv/bin/python benchmarks/tier_compare.py PRIMITIVE/episodes.csv REAL/episodes.csv

Rows are paired on (split, seed, episode_index, method). Prints a Markdown table, one line per
split and method: successes on each tier, the episodes both solved, mean TTL on each over those,
the real / primitive TTL ratio and the largest per-episode TTL difference, mean row wall time
on each and its ratio, and the real tier's failures by code. Then the asset-tier issue's checks
(docs/design.md, "Asset tiers"): ``ours`` success on real >= 0.95 and within one episode of the
primitive tier's (both over every split together), and every method's paired TTL within 5%. Row wall times are only
comparable when both runs had the same load (workers, other jobs); the issue's speed target is
measured by ``benchmarks/episode_speed.py``. Nothing is simulated.
"""

from __future__ import annotations

import argparse
import math
from collections import defaultdict

from mopor_maniskill.eval.results import read_rows
from mopor_maniskill.eval.summary import failure_counts, order_methods


def _mean(xs: list[float]) -> float:
    xs = [x for x in xs if math.isfinite(x)]
    return sum(xs) / len(xs) if xs else math.nan


def _f(x: float, d: int = 1) -> str:
    return "" if not math.isfinite(x) else f"{x:.{d}f}"


def compare(prim_rows, real_rows) -> list[dict]:
    """One record per (split, method) present on both tiers (see the module docstring)."""
    prim = {r.key: r for r in prim_rows}
    real = {r.key: r for r in real_rows}
    groups: dict[tuple[str, str], list[tuple]] = defaultdict(list)
    for k in prim.keys() & real.keys():
        groups[(prim[k].split, prim[k].method)].append(k)
    splits = list(dict.fromkeys(r.split for r in prim_rows))
    out = []
    for s in splits:
        for m in order_methods({mm for ss, mm in groups if ss == s}):
            keys = sorted(groups[(s, m)])
            both = [k for k in keys if prim[k].success and real[k].success]
            tp, tr = _mean([prim[k].ttl_m for k in both]), _mean([real[k].ttl_m for k in both])
            diffs = [abs(real[k].ttl_m / prim[k].ttl_m - 1.0) for k in both if prim[k].ttl_m > 0]
            wp, wr = _mean([prim[k].wall_s for k in keys]), _mean([real[k].wall_s for k in keys])
            out.append({
                "split": s, "method": m, "n": len(keys),
                "success_primitive": sum(prim[k].success for k in keys),
                "success_real": sum(real[k].success for k in keys),
                "both": len(both), "ttl_primitive": tp, "ttl_real": tr,
                "ttl_ratio": tr / tp if tp else math.nan,
                "max_ttl_diff": max(diffs) if diffs else math.nan,
                "wall_primitive": wp, "wall_real": wr, "wall_ratio": wr / wp if wp else math.nan,
                "failures_real": failure_counts(real[k] for k in keys),
            })
    return out


def checks(records: list[dict]) -> list[str]:
    """The asset-tier issue's success and TTL targets, one line each, ``yes`` / ``no``."""
    lines = []
    ours = [r for r in records if r["method"] == "ours"]
    if ours:
        n, sr, sp = sum(r["n"] for r in ours), sum(r["success_real"] for r in ours), sum(
            r["success_primitive"] for r in ours)
        lines.append(f"ours success on real >= 0.95: {'yes' if sr >= 0.95 * n else 'no'} ({sr}/{n} = {sr / n:.3f})")
        lines.append(f"ours real within one episode of primitive: {'yes' if abs(sr - sp) <= 1 else 'no'} "
                     f"({sr} real, {sp} primitive)")
    bad = [r for r in records if math.isfinite(r["ttl_ratio"]) and abs(r["ttl_ratio"] - 1.0) > 0.05]
    worst = max((abs(r["ttl_ratio"] - 1.0) for r in records if math.isfinite(r["ttl_ratio"])), default=math.nan)
    lines.append(f"every method's mean TTL on real within 5% of primitive (episodes both solved): "
                 f"{'yes' if not bad else 'no'} (largest {100 * worst:.1f}%"
                 + ("".join(f"; {r['split']} {r['method']} {r['ttl_ratio']:.3f}" for r in bad)) + ")")
    return lines


def markdown(records: list[dict]) -> list[str]:
    """The comparison as a Markdown table."""
    head = ["split", "method", "success primitive", "success real", "both solved", "mean TTL primitive (m)",
            "mean TTL real (m)", "real / primitive TTL", "largest per-episode TTL difference",
            "mean row wall primitive (s)", "mean row wall real (s)", "wall real / primitive", "real failures"]
    lines = ["| " + " | ".join(head) + " |", "|:---|:---|" + "---:|" * (len(head) - 3) + ":---|"]
    for r in records:
        lines.append("| " + " | ".join([
            r["split"], r["method"], f"{r['success_primitive']}/{r['n']}", f"{r['success_real']}/{r['n']}",
            str(r["both"]), _f(r["ttl_primitive"]), _f(r["ttl_real"]), _f(r["ttl_ratio"], 3),
            _f(100 * r["max_ttl_diff"]) + ("%" if math.isfinite(r["max_ttl_diff"]) else ""),
            _f(r["wall_primitive"]), _f(r["wall_real"]), _f(r["wall_ratio"], 2), r["failures_real"]]) + " |")
    return lines


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("primitive", help="episodes.csv of the primitive-tier run")
    ap.add_argument("real", help="episodes.csv of the real-tier run")
    a = ap.parse_args(argv)
    records = compare(read_rows(a.primitive), read_rows(a.real))
    if not records:
        raise SystemExit("no (split, seed, episode, method) appears in both files")
    print("\n".join(markdown(records)))
    print()
    print("\n".join(checks(records)))


if __name__ == "__main__":
    main()
