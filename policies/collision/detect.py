"""All-pairs collision detection with the paper's two overlap conditions, vectorised.

For a pair (i, j) the paper checks (i) ``B_i ∩ (B_j at p_j)``: i's current box overlaps j's goal
box, and (ii) ``(B_i at p_i) ∩ B_j``: i's goal box overlaps j's current box. Neither: no
collision; exactly one: a blocked goal; both: a swap. With ``blocks[a, b]`` = "a's current box
overlaps b's goal box", condition (i) is ``blocks[i, j]`` and (ii) is ``blocks[j, i]``, so one
(N, N) overlap matrix between current and goal boxes answers every pair at once.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from mopor_maniskill.core.boxes import BoxArray, FootprintMode, boxes_overlap_matrix
from mopor_maniskill.core.collision import ObjectFootprint

__all__ = ["CollisionMatrix", "PairCase", "detect_collisions"]

PairCase = Literal["none", "blocked", "swap"]


@dataclass(frozen=True, eq=False)
class CollisionMatrix:
    """Pairwise relations between N objects (index order = input order).

    ``blocks[a, b]``: a's current box overlaps b's goal box (a != b), i.e. a blocks b's goal.
    ``goals_overlap[a, b]`` / ``currents_overlap[a, b]``: two goal / two current boxes overlap
    (symmetric, zero diagonal): the goal or current state itself is inconsistent.
    """

    ids: tuple[str, ...]
    misplaced: np.ndarray
    blocks: np.ndarray
    goals_overlap: np.ndarray
    currents_overlap: np.ndarray

    def index(self, object_id: str) -> int:
        try:
            return self.ids.index(object_id)
        except ValueError:
            raise KeyError(f"no object {object_id!r} among {len(self.ids)} detected") from None

    def pair_case(self, i: int | str, j: int | str) -> PairCase:
        """The paper's case for the pair: none, blocked (one condition) or swap (both)."""
        i = self.index(i) if isinstance(i, str) else i
        j = self.index(j) if isinstance(j, str) else j
        n = int(self.blocks[i, j]) + int(self.blocks[j, i])
        return ("none", "blocked", "swap")[n]

    def blockers_of(self, object_id: str) -> tuple[str, ...]:
        """Objects whose current box sits on this object's goal."""
        b = self.index(object_id)
        return tuple(self.ids[a] for a in np.flatnonzero(self.blocks[:, b]))

    def swap_pairs(self) -> tuple[tuple[str, str], ...]:
        i, j = np.nonzero(np.triu(self.blocks & self.blocks.T, 1))
        return tuple((self.ids[a], self.ids[b]) for a, b in zip(i, j))


def detect_collisions(
    objects: Sequence[ObjectFootprint], *, mode: FootprintMode = "obb", tol_m: float = 1e-3
) -> CollisionMatrix:
    """Overlap matrices for every pair of ``objects`` (see :class:`CollisionMatrix`)."""
    ids = tuple(o.object_id for o in objects)
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise ValueError(f"duplicate object ids in collision detection: {dup}")
    cur = BoxArray.from_boxes([o.current for o in objects])
    goal = BoxArray.from_boxes([o.goal for o in objects])
    n = len(ids)
    # one call over the stacked boxes: [current; goal] x [current; goal]
    both = BoxArray.concat([cur, goal]) if n else cur
    m = boxes_overlap_matrix(both, both, tol_m, mode) if n else np.zeros((0, 0), bool)
    eye = np.eye(n, dtype=bool)
    blocks = m[:n, n:] & ~eye
    currents = m[:n, :n] & ~eye
    goals = m[n:, n:] & ~eye
    misplaced = np.array([o.misplaced for o in objects], bool)
    return CollisionMatrix(ids, misplaced, blocks, goals, currents)
