"""Collision resolution of the objects the agent knows (Algorithm 1, lines 7-10; docs/design.md,
Evaluation): their footprints on the receptacles, the surfaces a CEM buffer may use, and which
spots the agent can reach from the floor it drives on, all from the agent's own view of the
episode (:class:`~mopor_maniskill.core.agent_episode.AgentEpisode`)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.spatial import cKDTree

from mopor_maniskill.core.agent_episode import AgentEpisode
from mopor_maniskill.core.collision import CollisionResolution, ObjectFootprint
from mopor_maniskill.core.navgrid.raycast import segments_clear
from mopor_maniskill.core.receptacle_grid import ReceptacleGrid
from mopor_maniskill.core.world_model import ObjectEntry, WorldModel
from mopor_maniskill.policies.collision import resolve_collisions
from mopor_maniskill.skills.scene import REACH_M

__all__ = ["KnownCollisions", "SupportFn"]

SupportFn = Callable[[str, ObjectEntry], "tuple[str, str] | None"]
"""``support(object id, current entry) -> (receptacle id, surface id)`` it rests on, or None."""


class KnownCollisions:
    """Resolves swaps and blocked goals among the objects of a world model, for one episode.

    ``agent``: the episode as the agent knows it (surfaces of ``M^R``, goal supports, ``M^2D``);
    ``support``: what a current observation rests on (the agent's rule for its maps)."""

    def __init__(self, agent: AgentEpisode, seed: int, support: SupportFn):
        self.agent = agent
        self.seed = int(seed)
        self.support = support
        self._floor: cKDTree | None = None

    def footprints(self, wm: WorldModel, skip: set[str]) -> list[ObjectFootprint]:
        """The footprint of every object with a known current box, but those in ``skip``."""
        out = []
        for o in wm.objects:
            if o.current is None or o.object_id in skip:
                continue
            g = self.agent.goal_support.get(o.object_id, ("floor", None))
            if o.status == "done":
                cur = g
            else:
                cur = self.support(o.object_id, o.current) or ("floor", None)
            out.append(ObjectFootprint(o.object_id, o.current.box, o.goal.box, cur[0], g[0], cur[1], g[1]))
        return out

    def reachable(self, centres: np.ndarray) -> np.ndarray:
        """Whether each point is within reach of the drivable floor (the largest free component)."""
        if self._floor is None:
            grid = self.agent.occupancy
            geo = grid.geodesics
            rows, cols = np.nonzero(geo.labels == geo.main_component)
            self._floor = cKDTree(grid.cell_to_world(np.stack([rows, cols], axis=1)))
        d, _ = self._floor.query(np.asarray(centres, dtype=float).reshape(-1, 3)[:, :2])
        return d <= REACH_M - 0.3

    def same_side(self, target: np.ndarray, centres: np.ndarray) -> np.ndarray:
        """Whether the straight line from ``target`` to each buffer centre crosses no wall of the
        agent's map (``AgentEpisode.walls``; all true where the walls are not known): a buffer
        across a wall from the spot it should stay near is near in metres but not in metres
        walked (a stand against a wall with the next room's counter behind it)."""
        pts = np.asarray(centres, dtype=float).reshape(-1, 3)[:, :2]
        walls = self.agent.walls
        if walls is None:
            return np.ones(len(pts), dtype=bool)
        grid = self.agent.occupancy
        a = np.broadcast_to(grid.world_to_grid(np.asarray(target, dtype=float)[:2]), pts.shape)
        return segments_clear(walls, a, grid.world_to_grid(pts))

    def resolve(self, wm: WorldModel, skip: set[str], obstacles=()) -> CollisionResolution | None:
        """Swaps, blocked goals and CEM buffers; goals of objects not yet seen, and the boxes of
        ``obstacles`` (objects the goal state never showed), are kept clear."""
        fps = self.footprints(wm, skip)
        if not fps:
            return None
        grid = ReceptacleGrid.from_surfaces(self.agent.surfaces())
        keep = [o.goal.box for o in wm.objects if o.current is None] + list(obstacles)
        return resolve_collisions(fps, grid, reachable=self.reachable, same_side=self.same_side, keep_clear=keep,
                                  seed=self.seed)
