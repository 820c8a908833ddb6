"""The current state as perception sees it: ``O^V``, ``O^~V`` and the free-surface grid ``M^R``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.core.episode import EpisodeSpec
from mopor_maniskill.core.receptacle_grid import DEFAULT_CELL_M, ReceptacleGrid, SurfaceRect
from mopor_maniskill.core.world_model import ObjectEntry

__all__ = ["CurrentState", "current_state", "surfaces_of"]


@dataclass(frozen=True, eq=False)
class CurrentState:
    """``visible`` = O^V (goal objects seen now), ``unseen`` = O^~V (goal entries not seen),
    ``free_space`` = M^R (surfaces minus the footprints of the boxes seen on them)."""

    visible: tuple[ObjectEntry, ...]
    unseen: tuple[ObjectEntry, ...]
    free_space: ReceptacleGrid

    @property
    def unseen_labels(self) -> tuple[str, ...]:
        return tuple(o.label for o in self.unseen)


def surfaces_of(spec: EpisodeSpec, include_enclosed: bool = False) -> list[SurfaceRect]:
    """Resting rectangles of an episode's receptacles (the furniture geometry of the goal map)."""
    out = []
    for r in spec.receptacles:
        for s in r.surfaces:
            if s.enclosed and not include_enclosed:
                continue
            out.append(SurfaceRect(r.id, s.id, r.pose.transform(s.cx, s.cy), r.pose.yaw, (s.hx, s.hy), s.z,
                                   enclosed=s.enclosed))
    return out


def current_state(goal_objects: Sequence[ObjectEntry], seen: Sequence[ObjectEntry],
                  surfaces: Sequence[SurfaceRect], other_boxes: Sequence[Box3D] = (),
                  cell_m: float = DEFAULT_CELL_M) -> CurrentState:
    """Split the goal objects into seen / unseen and build ``M^R`` from what was seen.

    ``seen`` are current-state entries (ids of goal objects); ``other_boxes`` any further
    occupied boxes (e.g. clutter). Seen ids not in the goal state are an error.
    """
    goal_ids = {o.object_id for o in goal_objects}
    extra = sorted({e.object_id for e in seen} - goal_ids)
    if extra:
        raise ValueError(f"current_state: seen objects not in the goal state: {extra}")
    seen_ids = {e.object_id for e in seen}
    grid = ReceptacleGrid.from_surfaces(list(surfaces), cell_m)
    grid = grid.with_occupancy([e.box for e in seen] + list(other_boxes))
    return CurrentState(tuple(seen), tuple(o for o in goal_objects if o.object_id not in seen_ids), grid)
