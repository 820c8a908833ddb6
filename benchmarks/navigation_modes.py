"""Kinematic against physical navigation on the same episodes: successes and TTL per episode.

    python benchmarks/navigation_modes.py PHYSICAL/episodes.csv KINEMATIC/episodes.csv [--tolerance 0.02]

Rows are matched on (split, seed, episode_index, method). Prints, per split and method, the
episodes compared, those whose success differs, and the largest relative TTL difference; and
every row whose success differs or whose TTL differs by more than ``--tolerance`` (a fraction).
Exit 0 when every shared row has the same success and TTL within the tolerance, 1 otherwise
(the rule for kinematic navigation to be the evaluation default, docs/design.md).
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import defaultdict

KEY = ("split", "seed", "episode_index", "method")


def _rows(path: str) -> dict[tuple, dict]:
    with open(path, newline="") as f:
        return {tuple(r[k] for k in KEY): r for r in csv.DictReader(f)}


def compare(phys: dict, kin: dict, tolerance: float) -> tuple[list[str], dict]:
    """(offending rows, per (split, method): [n, success differs, largest TTL difference, its key,
    the signed relative differences])."""
    bad, groups = [], defaultdict(lambda: [0, 0, 0.0, None, []])
    for key in sorted(set(phys) & set(kin), key=lambda k: (k[0], k[3], int(k[2]))):
        p, k = phys[key], kin[key]
        g = groups[(key[0], key[3])]
        g[0] += 1
        same = p["success"] == k["success"]
        if not same:
            g[1] += 1
        a, b = float(p["ttl_m"]), float(k["ttl_m"])
        signed = (b - a) / a if a > 0 else (0.0 if b == a else float("inf"))
        rel = abs(signed)
        if rel > g[2]:
            g[2], g[3] = rel, key
        g[4].append(signed)
        if not same or rel > tolerance:
            bad.append(f"  {key}: success {p['success']} -> {k['success']}, TTL {a:.2f} -> {b:.2f} m ({signed:+.1%}), "
                       f"steps {p['n_steps']} -> {k['n_steps']}, searches {p['n_search_attempts']} -> "
                       f"{k['n_search_attempts']}")
    return bad, dict(groups)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("physical")
    ap.add_argument("kinematic")
    ap.add_argument("--tolerance", type=float, default=0.02, help="largest relative TTL difference per episode")
    a = ap.parse_args()
    bad, groups = compare(_rows(a.physical), _rows(a.kinematic), a.tolerance)
    print("| split | method | episodes | success differs | TTL within tolerance | largest TTL difference (episode) "
          "| mean TTL difference |")
    print("|---|---|---:|---:|---:|---|---:|")
    for (split, method), (n, ds, worst, key, signed) in sorted(groups.items()):
        within = sum(abs(x) <= a.tolerance for x in signed)
        print(f"| {split} | {method} | {n} | {ds} | {within} | {worst:.2%} ({'-' if key is None else 'ep ' + key[2]}) "
              f"| {sum(signed) / len(signed):+.2%} |")
    if bad:
        print(f"{len(bad)} rows outside the rule (same success, TTL within {a.tolerance:.0%}):")
        print("\n".join(bad))
    return 1 if bad or not groups else 0


if __name__ == "__main__":
    sys.exit(main())
