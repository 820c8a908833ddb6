"""What the agent may know of an episode: the view the task planner works from.

The :class:`~mopor_maniskill.core.episode.EpisodeSpec` is the truth: the env builds the scene
from it, the scorer and the oracle read it, and the skills (the robot's controllers, like
AI2-THOR's ``PickupObject``) use it to move, grasp and open. The agent side (the runner's
decisions, collision resolution, the searches, the beliefs, the planner's state) gets an
:class:`AgentEpisode` instead: the episode's id and split, the start pose, and the goal state the
exploration perceived (objects ``O``, receptacles ``R`` with their fitted footprints and resting
surfaces ``M^R``, the occupancy map ``M^2D``, where each goal object rested), plus category
knowledge (the catalogs). docs/design.md, "Agent side and skills".
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .boxes import Box3D
from .episode import Pose2D
from .navgrid import M2D
from .receptacle_grid import SurfaceRect
from .world_model import ObjectEntry, ReceptacleEntry

__all__ = ["MAPS", "AgentEpisode", "ReceptacleModel", "support_of_box"]

MAPS = ("privileged", "perceived")
"""Where the agent's maps come from: the episode spec (``privileged``) or its own sensors."""


@dataclass(frozen=True)
class ReceptacleModel:
    """One receptacle of ``R`` as the agent models it: footprint pose (centre on the floor, local
    +x along its width, front facing local -y), size ``(w, d, h)``, every resting surface in
    world coordinates (enclosed ones flagged), and per drawer surface its travel (m) out of the
    front."""

    receptacle_id: str
    category: str
    pose: Pose2D
    size: tuple[float, float, float]
    surfaces: tuple[SurfaceRect, ...]
    travel_m: Mapping[str, float] = field(default_factory=dict)

    @property
    def articulated(self) -> bool:
        """Whether it has doors or drawers (the skills reach into it from the front only): an
        enclosed surface or a drawer's travel."""
        return bool(self.travel_m) or any(s.enclosed for s in self.surfaces)

    def surface(self, surface_id: str) -> SurfaceRect:
        for s in self.surfaces:
            if s.surface_id == surface_id:
                return s
        raise KeyError(f"receptacle {self.receptacle_id} has no surface {surface_id!r}")

    def contains(self, xyz, margin_m: float = 0.05, front_m: float = 0.45) -> bool:
        """Whether a point lies on or in it (its footprint, plus a drawer's travel in front)."""
        lx, ly = self.pose.inverse_transform(float(xyz[0]), float(xyz[1]))
        w, d, h = self.size
        return (abs(lx) <= w / 2 + margin_m and -d / 2 - front_m <= ly <= d / 2 + margin_m
                and float(xyz[2]) <= h + 0.6)


def support_of_box(box: Box3D, receptacles: Sequence[ReceptacleModel], margin_m: float = 0.03,
                   z_tol_m: float = 0.08) -> tuple[str, str] | None:
    """(receptacle id, surface id) an object's box rests on: of the surfaces whose rectangle (a
    drawer's extended by its travel out of the front: an object seen in the open drawer) holds
    the box centre, the highest one at most ``z_tol_m`` above the box's bottom (a box fused from
    depth whose lower part was hidden, behind a bathtub's rim, seems to float: its support is
    still the nearest surface below it); None where none is (the floor, or nowhere the agent
    knows)."""
    x, y, z = box.center
    bottom = z - box.size[2] / 2
    best, best_z = None, -math.inf
    for rec in receptacles:
        if math.hypot(x - rec.pose.x, y - rec.pose.y) > math.hypot(*rec.size[:2]) + 0.6:
            continue
        for s in rec.surfaces:
            lx, ly = s.to_local(np.array([x, y]))
            hx, hy = s.half_extents
            out = rec.travel_m.get(s.surface_id, 0.0)
            if abs(lx) <= hx + margin_m and -hy - out - margin_m <= ly <= hy + margin_m \
                    and best_z < s.z <= bottom + z_tol_m:
                best, best_z = (rec.receptacle_id, s.surface_id), s.z
    return best


@dataclass(frozen=True, eq=False)
class AgentEpisode:
    """The episode as the agent knows it (see the module docstring).

    ``objects`` is ``O`` and ``receptacles`` is ``R`` (perception's entries); ``models`` the
    receptacles' footprints and surfaces (perceived: one fitted per entry of ``R``;
    privileged: the spec's); ``occupancy`` is ``M^2D``;
    ``goal_support`` maps each object of ``O`` to the (receptacle, surface) it rested on in the
    goal state (absent: on none the agent knows); ``room_centres`` a point per room the agent
    knows (room id -> xy); ``maps`` says where the maps came from (:data:`MAPS`).
    """

    episode_id: str
    split: str
    start: Pose2D
    objects: tuple[ObjectEntry, ...]
    receptacles: tuple[ReceptacleEntry, ...]
    models: tuple[ReceptacleModel, ...]
    occupancy: M2D
    goal_support: Mapping[str, tuple[str, str]]
    room_centres: Mapping[str, tuple[float, float]]
    maps: str = "perceived"
    walls: np.ndarray | None = None
    """Cells of ``occupancy`` that are walls (privileged maps: the layout's; perceived: where the
    views showed points above any furniture); None: not known."""

    def __post_init__(self):
        if self.maps not in MAPS:
            raise ValueError(f"AgentEpisode.maps must be one of {MAPS}, got {self.maps!r}")
        object.__setattr__(self, "_models", {m.receptacle_id: m for m in self.models})

    def model(self, receptacle_id: str) -> ReceptacleModel:
        try:
            return self._models[receptacle_id]  # type: ignore[attr-defined]
        except KeyError:
            raise KeyError(f"no receptacle {receptacle_id!r} in the agent's R") from None

    def surfaces(self, include_enclosed: bool = False) -> list[SurfaceRect]:
        """The resting rectangles of ``M^R`` (enclosed ones only on request)."""
        return [s for m in self.models for s in m.surfaces if include_enclosed or not s.enclosed]

    def support(self, box: Box3D) -> tuple[str, str] | None:
        """What a perceived object box rests on (:func:`support_of_box`)."""
        return support_of_box(box, self.models)

    def goal_receptacle(self, object_id: str) -> str | None:
        """The receptacle the object rested on in the goal state, as the agent saw it."""
        g = self.goal_support.get(object_id)
        return None if g is None else g[0]

    def contains(self, receptacle_id: str, xyz) -> bool:
        """Whether a point lies on or in a receptacle (False for one not in ``R``)."""
        m = self._models.get(receptacle_id)  # type: ignore[attr-defined]
        return m is not None and m.contains(xyz)
