"""``--shard i/n``: split a run's task list over n independent jobs (merged by :mod:`.merge`).

Shard ``i`` takes items ``i, i + n, i + 2n, ...`` of the list in the order given: deterministic
for a given list, balanced to within one item, and the n shards cover every item exactly once.
Round-robin (not contiguous blocks) so each shard gets a mix of splits and methods when the list
is sorted by split.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeVar

__all__ = ["parse_shard", "shard_items"]

T = TypeVar("T")


def _check(i: int, n: int, text: str) -> None:
    if n < 1:
        raise ValueError(f"shard {text!r}: the shard count n must be at least 1")
    if not 0 <= i < n:
        raise ValueError(f"shard {text!r}: the index i must satisfy 0 <= i < n (0-based), "
                         f"so {text!r} should be one of 0/{n} .. {n - 1}/{n}")


def parse_shard(text: str) -> tuple[int, int]:
    """``"i/n"`` -> ``(i, n)``, 0-based: ``"0/4"`` .. ``"3/4"``. Bad input is a ``ValueError``."""
    s = str(text).strip()
    parts = s.split("/")
    if len(parts) != 2:
        raise ValueError(f"shard {text!r}: expected 'i/n' (e.g. '0/4'), two integers 0 <= i < n")
    try:
        i, n = (int(p.strip()) for p in parts)
    except ValueError:
        raise ValueError(f"shard {text!r}: i and n must be integers, as in '0/4'") from None
    _check(i, n, s)
    return i, n


def shard_items(items: Sequence[T], i: int, n: int) -> list[T]:
    """The items of shard ``i`` of ``n``: ``items[i::n]``."""
    _check(i, n, f"{i}/{n}")
    return list(items)[i::n]
