"""Compare the rows two evaluation runs share: identical behaviour, timings aside.

    python benchmarks/rows_identical.py BEFORE/episodes.csv AFTER/episodes.csv [--tolerance-ttl 0]

Rows are matched on (split, seed, episode_index, method). Every behaviour column must be equal
(success, steps, searches, unseen found, SRN, EOD, TTL, traversal, exploration metres, the
episode's tags); timing columns, ``config_hash``, ``git_sha`` and ``oracle_ttl_m`` (filled from
whichever oracle rows the run has) are ignored, and ``error`` is compared with its failure codes
(``[code]``) removed, so a run before the codes existed compares with one after. With
``--tolerance-ttl F`` the metre columns may differ by a fraction F per row (a changed navigation
mode); the largest difference is printed. Exit 0 when every shared row agrees, 1 otherwise.
"""

from __future__ import annotations

import argparse
import csv
import math
import re
import sys

KEY = ("split", "seed", "episode_index", "method")
EXACT = ("episode_id", "n_objects", "n_visible", "n_po", "n_fo", "n_swap_pairs", "success", "n_steps",
         "n_search_attempts", "n_unseen_found", "srn", "eod")
METRES = ("ttl_m", "traversal_m", "exploration_m")
_CODE = re.compile(r"\[[a-z_]+\] ?")


def _rows(path: str) -> dict[tuple, dict]:
    with open(path, newline="") as f:
        return {tuple(r[k] for k in KEY): r for r in csv.DictReader(f)}


def _num(s: str) -> float:
    return math.nan if s in ("", "nan", "NC") else float(s)


def compare(before: dict, after: dict, tolerance: float = 0.0) -> tuple[list[str], float, int]:
    """(differences, largest relative metre difference, rows compared)."""
    diffs, worst = [], 0.0
    shared = sorted(set(before) & set(after))
    for k in shared:
        b, a = before[k], after[k]
        for c in EXACT:
            if b[c] != a[c]:
                diffs.append(f"{k}: {c} {b[c]!r} -> {a[c]!r}")
        for c in METRES:
            x, y = _num(b[c]), _num(a[c])
            if math.isnan(x) and math.isnan(y):
                continue
            rel = abs(x - y) / max(abs(x), 1e-9) if not (math.isnan(x) or math.isnan(y)) else math.inf
            worst = max(worst, rel)
            if rel > tolerance:
                diffs.append(f"{k}: {c} {b[c]} -> {a[c]}")
        eb, ea = _CODE.sub("", b["error"]).strip(), _CODE.sub("", a["error"]).strip()
        if eb != ea:
            diffs.append(f"{k}: error {eb[:120]!r} -> {ea[:120]!r}")
    return diffs, worst, len(shared)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("before")
    p.add_argument("after")
    p.add_argument("--tolerance-ttl", type=float, default=0.0)
    args = p.parse_args(argv)
    before, after = _rows(args.before), _rows(args.after)
    diffs, worst, n = compare(before, after, args.tolerance_ttl)
    only = len(set(after) - set(before))
    print(f"rows compared: {n}; only in after: {only}; differing: {len({d.split(':')[0] for d in diffs})}; "
          f"largest relative metre difference: {worst:.3g}")
    for d in diffs:
        print("  " + d)
    if n == 0:
        print("no shared rows", file=sys.stderr)
        return 1
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
