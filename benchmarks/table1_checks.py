"""Check a Table 1 run against what the evaluation issue asks of it, from its ``episodes.csv``.

Per split: ``ours`` success >= 90 %; TTL ``ours`` < ``ours-hp`` (means over each method's own
successes, and paired over the episodes both and the oracle solved); EOD ``ours`` > ``ours-rs`` >
``ours-ge`` (the summary's pooled EOD, and the mean over the episodes that searched);
``ours-ge`` fails F.O. episodes; SRN ``ours-gt`` >= ``ours``. Over all splits: every TTL at or
above the oracle's on the same episode (pairs where both succeeded), with the pairs below it.
The search issue's targets, per split (:func:`search_checks`): TTL ``ours`` <= 1.25 x oracle and
<= 0.88 x ``ours-rs`` (paired means over the episodes both solved), pooled EOD ``ours`` >= 1.5 x
``ours-rs``, ``ours`` success >= 0.95 over the episodes whose goal-state exploration saw every
object (rows without the ``goal_missed`` code). The paper's claims with their paired bootstrap 95%
intervals (:func:`interval_checks`): TTL ``ours`` - ``ours-hp``, EOD ``ours`` - ``ours-rs``, SRN
``ours-gt`` - ``ours``, TTL ``ours`` / oracle, each with whether the interval excludes no difference.

    .venv/bin/python benchmarks/table1_checks.py results/table1-seed23/episodes.csv

Prints one line per check, ``yes`` / ``no`` with the numbers; nothing is simulated.
"""

from __future__ import annotations

import argparse
import math

from mopor_maniskill.eval.intervals import table1_intervals
from mopor_maniskill.eval.results import fill_oracle_ttl, read_rows
from mopor_maniskill.eval.summary import summarize


def _f(v: float) -> str:
    return "NC" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.2f}"


def _paired_ttl(rows, split: str, a: str, b: str) -> tuple[float, float, int]:
    """Mean TTL of methods ``a`` and ``b`` over the episodes of ``split`` both and the oracle solved."""
    by = {(r.method, r.episode_index): r for r in rows if r.split == split}
    idx = sorted({i for m, i in by if m == a})
    both = [i for i in idx if all((m, i) in by and by[(m, i)].success for m in (a, b, "oracle"))]
    if not both:
        return math.nan, math.nan, 0
    return (sum(by[(a, i)].ttl_m for i in both) / len(both), sum(by[(b, i)].ttl_m for i in both) / len(both),
            len(both))


def _paired_ratio(rows, split: str, a: str, b: str) -> tuple[float, int]:
    """Mean TTL of ``a`` over mean TTL of ``b`` on the episodes of ``split`` both solved."""
    by = {(r.method, r.episode_index): r for r in rows if r.split == split}
    both = sorted(i for m, i in by if m == a and by[(a, i)].success and (b, i) in by and by[(b, i)].success)
    if not both:
        return math.nan, 0
    return sum(by[(a, i)].ttl_m for i in both) / sum(by[(b, i)].ttl_m for i in both), len(both)


def search_checks(rows) -> list[str]:
    """The search issue's targets, per split (see the module docstring)."""
    rec = {(r["split"], r["method"]): r for r in summarize(rows)}
    out = []
    for s in dict.fromkeys(r.split for r in rows):
        for b, limit in (("oracle", 1.25), ("ours-rs", 0.88)):
            q, n = _paired_ratio(rows, s, "ours", b)
            out.append(f"{s}: TTL ours / {b} <= {limit}: {'yes' if q <= limit else 'no'} ({_f(q)}, paired over {n})")
        e = [rec[(s, m)]["eod"] if (s, m) in rec else math.nan for m in ("ours", "ours-rs")]
        q = e[0] / e[1] if e[1] and not math.isnan(e[1]) else math.nan
        out.append(f"{s}: pooled EOD ours / ours-rs >= 1.5: {'yes' if q >= 1.5 else 'no'} ({_f(q)}: "
                   f"{_f(e[0])} / {_f(e[1])})")
        seen_all = [r for r in rows if r.split == s and r.method == "ours" and "[goal_missed]" not in r.error]
        sr = sum(r.success for r in seen_all) / len(seen_all) if seen_all else math.nan
        out.append(f"{s}: ours success where the exploration saw every object >= 0.95: {'yes' if sr >= 0.95 else 'no'} "
                   f"({sum(r.success for r in seen_all)}/{len(seen_all)})")
    return out


def interval_checks(rows) -> list[str]:
    """Per split and claim of Table 1 (``eval.intervals.CLAIMS``): whether its paired bootstrap 95%
    interval excludes no difference, with the estimate, the interval and the episodes paired."""
    return [f"{iv.split}: paired 95% interval of {iv.claim.label} excludes {iv.claim.null:g}: "
            f"{'yes' if iv.excludes_null else 'no'} ({iv.estimate:.3f} [{iv.low:.3f}, {iv.high:.3f}], "
            f"{iv.n} episodes; paper {iv.claim.expect} {iv.claim.null:g}: {'holds' if iv.holds else 'does not hold'})"
            for iv in table1_intervals(rows)]


def checks(rows) -> list[str]:
    rows = fill_oracle_ttl(rows)
    rec = {(r["split"], r["method"]): r for r in summarize(rows)}
    splits = list(dict.fromkeys(r["split"] for r in summarize(rows)))
    out = []
    for s in splits:
        def g(m: str, k: str, s: str = s) -> float:
            return rec[(s, m)][k] if (s, m) in rec else math.nan

        sr = g("ours", "success_rate")
        out.append(f"{s}: ours success {_f(sr)} >= 0.90: {'yes' if sr >= 0.9 else 'no'} "
                   f"({rec[(s, 'ours')]['successes']}/{rec[(s, 'ours')]['episodes']})" if (s, "ours") in rec else
                   f"{s}: ours did not run")
        a, b = g("ours", "ttl_m"), g("ours-hp", "ttl_m")
        pa, pb, n = _paired_ttl(rows, s, "ours", "ours-hp")
        out.append(f"{s}: TTL ours < ours-hp: {'yes' if a < b else 'no'} ({_f(a)} vs {_f(b)}; paired over {n} "
                   f"episodes solved by both and the oracle: {_f(pa)} vs {_f(pb)})")
        e = [g(m, "eod") for m in ("ours", "ours-rs", "ours-ge")]
        em = [g(m, "eod_mean_searched") for m in ("ours", "ours-rs", "ours-ge")]
        out.append(f"{s}: EOD ours > ours-rs > ours-ge: {'yes' if e[0] > e[1] > e[2] else 'no'} "
                   f"(pooled {' / '.join(_f(v) for v in e)}; mean over searching episodes "
                   f"{' / '.join(_f(v) for v in em)})")
        if (s, "ours-ge") in rec and rec[(s, "ours-ge")]["n_fo"] not in (0, "0"):
            ge = rec[(s, "ours-ge")]
            out.append(f"{s}: ours-ge fails F.O. episodes: {ge['episodes'] - ge['successes']} of {ge['episodes']}")
        a, b = g("ours-gt", "srn"), g("ours", "srn")
        out.append(f"{s}: SRN ours-gt >= ours: {'yes' if a >= b else 'no'} ({_f(a)} vs {_f(b)})")
    pairs = [r for r in rows if r.method != "oracle" and r.success and math.isfinite(r.ttl_m)
             and math.isfinite(r.oracle_ttl_m)]
    below = sorted((r for r in pairs if r.ttl_m < r.oracle_ttl_m), key=lambda r: r.ttl_m - r.oracle_ttl_m)
    out.append(f"every TTL >= the oracle's: {'yes' if not below else 'no'} ({len(pairs) - len(below)} of {len(pairs)} "
               "paired successes)")
    out += [f"  below: {r.split} ep {r.episode_index} {r.method} {r.ttl_m:.1f} m vs oracle {r.oracle_ttl_m:.1f} m"
            for r in below]
    return out + interval_checks(rows) + search_checks(rows)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("episodes_csv")
    args = ap.parse_args(argv)
    print("\n".join(checks(read_rows(args.episodes_csv))))


if __name__ == "__main__":
    main()
