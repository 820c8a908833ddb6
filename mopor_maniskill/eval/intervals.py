"""Paired bootstrap intervals for the differences the paper's Table-1 claims rest on.

A claim compares two methods on the same episodes of one split (rows paired on ``(split, seed,
episode_index)``); the interval resamples those episodes with replacement, both methods' rows
together, and takes the 2.5 and 97.5 percentiles of the statistic (docs/design.md, "Metrics").
The statistics are the summary's own aggregates, so the point estimate equals the difference of
the two ``summary.md`` cells when both methods ran the same episodes:

- ``ttl_diff``: mean TTL of ``a`` minus that of ``b`` over the episodes both solved;
- ``ttl_ratio``: mean TTL of ``a`` over that of ``b`` on those episodes (ratio of paired means);
- ``eod_diff``: pooled EOD of ``a`` minus that of ``b`` over every paired episode (unseen objects
  summed over search attempts summed; a resample where either method made no attempt is left out);
- ``srn_diff``: mean SRN of ``a`` minus that of ``b`` over every paired episode.

The resampling is seeded, so a summary written twice is the same text.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from .rows import EpisodeRow

__all__ = ["CLAIMS", "Claim", "PairedInterval", "mean_interval", "paired_interval", "table1_intervals"]


@dataclass(frozen=True)
class Claim:
    """One comparison of Table 1: ``statistic`` of method ``a`` against method ``b``, and the
    direction the paper reports (``expect`` ``"<"``: the statistic below ``null``; ``">"``: above;
    ``">="``: not below)."""

    statistic: str
    a: str
    b: str
    expect: str

    @property
    def null(self) -> float:
        """The value of no difference: 1 for a ratio, 0 otherwise."""
        return 1.0 if self.statistic == "ttl_ratio" else 0.0

    @property
    def label(self) -> str:
        what = {"ttl_diff": "TTL", "ttl_ratio": "TTL", "eod_diff": "EOD", "srn_diff": "SRN"}[self.statistic]
        op = "/" if self.statistic == "ttl_ratio" else "-"
        return f"{what} {self.a} {op} {self.b}"


CLAIMS: tuple[Claim, ...] = (
    Claim("ttl_diff", "ours", "ours-hp", "<"),
    Claim("eod_diff", "ours", "ours-rs", ">"),
    Claim("srn_diff", "ours-gt", "ours", ">="),
    Claim("ttl_ratio", "ours", "oracle", ">"),
)
"""The differences the paper's claims rest on: the learned planner travels less than the heuristic
one, the UODM search finds objects with fewer attempts than random search, ground-truth perception
scores at least the perceived one, and no method beats the oracle's route."""


@dataclass(frozen=True)
class PairedInterval:
    """A claim's estimate and paired bootstrap interval on one split. ``n`` counts the episodes
    the statistic is over (both solved, for the TTL statistics); NaN bounds when there are none."""

    split: str
    claim: Claim
    estimate: float
    low: float
    high: float
    n: int
    level: float

    @property
    def excludes_null(self) -> bool:
        """Whether the interval lies wholly on one side of no difference."""
        return math.isfinite(self.low) and math.isfinite(self.high) and (
            self.low > self.claim.null or self.high < self.claim.null)

    @property
    def holds(self) -> bool:
        """Whether the point estimate is on the side the paper reports (a tie holds only for ``">="``)."""
        if not math.isfinite(self.estimate):
            return False
        e, null = self.estimate, self.claim.null
        return {"<": e < null, ">": e > null, ">=": e >= null}[self.claim.expect]


def _stat(statistic: str, a: np.ndarray, b: np.ndarray, unseen: np.ndarray | None = None) -> np.ndarray:
    """The statistic per resample; ``a``, ``b`` (and ``unseen``) are (resamples, episodes) arrays."""
    if statistic == "ttl_diff" or statistic == "srn_diff":
        return a.mean(axis=1) - b.mean(axis=1)
    if statistic == "ttl_ratio":
        den = b.sum(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(den > 0, a.sum(axis=1) / den, np.nan)
    if statistic == "eod_diff":
        u, sa, sb = unseen.sum(axis=1), a.sum(axis=1), b.sum(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where((sa > 0) & (sb > 0), u / sa - u / sb, np.nan)
    raise ValueError(f"unknown statistic {statistic!r} (expected ttl_diff, ttl_ratio, eod_diff or srn_diff)")


def _percentiles(reps: np.ndarray, level: float) -> tuple[float, float]:
    reps = reps[np.isfinite(reps)]
    if reps.size == 0:
        return math.nan, math.nan
    tail = 50.0 * (1.0 - level)
    lo, hi = np.percentile(reps, [tail, 100.0 - tail])
    return float(lo), float(hi)


def paired_interval(rows: Iterable[EpisodeRow], split: str, claim: Claim, resamples: int = 2000,
                    level: float = 0.95, seed: int = 0) -> PairedInterval:
    """The claim's estimate and its paired bootstrap interval over the episodes of ``split`` that
    both methods ran (see the module docstring for each statistic)."""
    by: dict[tuple[str, int, int], dict[str, EpisodeRow]] = {}
    for r in rows:
        if r.split == split and r.method in (claim.a, claim.b):
            by.setdefault(r.key[:3], {}).setdefault(r.method, r)
    pairs = [(d[claim.a], d[claim.b]) for _, d in sorted(by.items()) if claim.a in d and claim.b in d]
    if claim.statistic in ("ttl_diff", "ttl_ratio"):
        pairs = [(x, y) for x, y in pairs if x.success and y.success and math.isfinite(x.ttl_m)
                 and math.isfinite(y.ttl_m)]
        a = np.array([x.ttl_m for x, _ in pairs], dtype=float)
        b = np.array([y.ttl_m for _, y in pairs], dtype=float)
    elif claim.statistic == "srn_diff":
        a = np.array([x.srn if math.isfinite(x.srn) else 0.0 for x, _ in pairs], dtype=float)
        b = np.array([y.srn if math.isfinite(y.srn) else 0.0 for _, y in pairs], dtype=float)
    else:
        a = np.array([x.n_search_attempts for x, _ in pairs], dtype=float)
        b = np.array([y.n_search_attempts for _, y in pairs], dtype=float)
    unseen = np.array([x.n_po + x.n_fo for x, _ in pairs], dtype=float)
    n = len(pairs)
    if n == 0:
        return PairedInterval(split, claim, math.nan, math.nan, math.nan, 0, level)
    est = float(_stat(claim.statistic, a[None], b[None], unseen[None])[0])
    idx = np.random.default_rng(seed).integers(0, n, size=(resamples, n))
    lo, hi = _percentiles(_stat(claim.statistic, a[idx], b[idx], unseen[idx]), level)
    return PairedInterval(split, claim, est, lo, hi, n, level)


def table1_intervals(rows: Iterable[EpisodeRow], splits: Sequence[str] | None = None,
                     claims: Sequence[Claim] = CLAIMS, **kw) -> list[PairedInterval]:
    """Every claim whose two methods both ran on a split, splits in ``splits`` order (default:
    as they first appear in ``rows``)."""
    rows = list(rows)
    have = {(r.split, r.method) for r in rows}
    splits = list(splits) if splits is not None else list(dict.fromkeys(r.split for r in rows))
    return [paired_interval(rows, s, c, **kw) for s in splits for c in claims
            if (s, c.a) in have and (s, c.b) in have]


def mean_interval(values: Sequence[float], resamples: int = 2000, level: float = 0.95,
                  seed: int = 0) -> tuple[float, float]:
    """Bootstrap percentile interval of a sample's mean (the value itself for one value; NaN for none)."""
    x = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
    if x.size == 0:
        return math.nan, math.nan
    if x.size == 1:
        return float(x[0]), float(x[0])
    idx = np.random.default_rng(seed).integers(0, x.size, size=(resamples, x.size))
    return _percentiles(x[idx].mean(axis=1), level)
