"""Named benchmark splits: what each episode of a split must contain.

See docs/design.md, "Benchmark splits".
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["SPLITS", "SplitConfig", "get_split"]


@dataclass(frozen=True)
class SplitConfig:
    """Counts every episode of a split has (all objects start misplaced).

    ``n_visible + n_po + n_fo == n_objects``; ``n_swap_pairs`` pairs sit on each other's goals;
    ``n_blocked`` objects find their goal occupied by another misplaced object (not a swap).
    ``n_rooms`` rooms in the apartment; ``visibility_px`` the reference camera resolution at
    which "visible in the first view" is judged.
    """

    name: str
    n_objects: int
    n_visible: int
    n_po: int
    n_fo: int
    n_swap_pairs: int
    n_blocked: int
    n_rooms: int
    visibility_px: int = 128

    def __post_init__(self):
        if self.n_visible + self.n_po + self.n_fo != self.n_objects:
            raise ValueError(f"split {self.name}: visible + po + fo must equal n_objects")
        if 2 * self.n_swap_pairs + self.n_blocked > self.n_objects:
            raise ValueError(f"split {self.name}: {self.n_swap_pairs} swap pairs and {self.n_blocked} blocked "
                             f"goals need more than {self.n_objects} objects")


def _multi(n: int, kind: str) -> SplitConfig:
    visible = n * 6 // 10
    unseen = n - visible
    rooms = {10: 4, 20: 4, 30: 5, 40: 6}[n]
    # 18-24 objects in one first view need a finer camera to be told apart: judge at 256 px
    px = 128 if n <= 20 else 256
    return SplitConfig(f"multi-{n}-{kind}", n, visible, unseen if kind == "po" else 0,
                       unseen if kind == "fo" else 0, n // 5, max(1, n // 10), rooms, px)


SPLITS: dict[str, SplitConfig] = {s.name: s for s in [
    *(_multi(n, k) for n in (10, 20, 30, 40) for k in ("po", "fo")),
    SplitConfig("single-room-5", 5, 3, 2, 0, 1, 0, 1),
    SplitConfig("single-room-10", 10, 6, 4, 0, 2, 1, 1),
    SplitConfig("large-100", 100, 30, 50, 20, 20, 10, 10, visibility_px=256),
]}


def get_split(name: str) -> SplitConfig:
    """Look up a split; an unknown name lists the known ones."""
    try:
        return SPLITS[name]
    except KeyError:
        raise KeyError(f"unknown split {name!r}; known splits: {', '.join(SPLITS)}") from None
