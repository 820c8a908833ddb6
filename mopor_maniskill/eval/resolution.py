"""Collision resolution of the objects the agent knows (Algorithm 1, lines 7-10; docs/design.md,
Evaluation): their footprints on the receptacles, the surfaces a CEM buffer may use, and which
spots the agent can reach from the floor it drives on."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from mopor_maniskill.core.collision import CollisionResolution, ObjectFootprint
from mopor_maniskill.core.receptacle_grid import ReceptacleGrid
from mopor_maniskill.core.world_model import WorldModel
from mopor_maniskill.perception.current import surfaces_of
from mopor_maniskill.policies.collision import resolve_collisions
from mopor_maniskill.skills.primitives import SkillContext
from mopor_maniskill.skills.scene import REACH_M, support_of

__all__ = ["KnownCollisions"]


class KnownCollisions:
    """Resolves swaps and blocked goals among the objects of a world model, for one episode."""

    def __init__(self, ctx: SkillContext, seed: int):
        self.ctx = ctx
        self.seed = int(seed)
        self._floor: cKDTree | None = None

    def footprints(self, wm: WorldModel, skip: set[str]) -> list[ObjectFootprint]:
        """The footprint of every object with a known current box, but those in ``skip``."""
        spec, out = self.ctx.spec, []
        for o in wm.objects:
            if o.current is None or o.object_id in skip:
                continue
            g = spec.object(o.object_id).goal
            if o.status == "done":
                cur = (g.receptacle_id, g.surface_id)
            else:
                cur = support_of(self.ctx.env, o.object_id, position=o.current.centroid, z_tol_m=0.08) or ("floor", None)
            out.append(ObjectFootprint(o.object_id, o.current.box, o.goal.box, cur[0], g.receptacle_id,
                                       cur[1], g.surface_id))
        return out

    def reachable(self, centres: np.ndarray) -> np.ndarray:
        """Whether each point is within reach of the drivable floor (the largest free component)."""
        if self._floor is None:
            geo = self.ctx.geodesics
            rows, cols = np.nonzero(geo.labels == geo.main_component)
            self._floor = cKDTree(self.ctx.grid.cell_to_world(np.stack([rows, cols], axis=1)))
        d, _ = self._floor.query(np.asarray(centres, dtype=float).reshape(-1, 3)[:, :2])
        return d <= REACH_M - 0.3

    def resolve(self, wm: WorldModel, skip: set[str], obstacles=()) -> CollisionResolution | None:
        """Swaps, blocked goals and CEM buffers; goals of objects not yet seen, and the boxes of
        ``obstacles`` (objects the goal state never showed), are kept clear."""
        fps = self.footprints(wm, skip)
        if not fps:
            return None
        grid = ReceptacleGrid.from_surfaces(surfaces_of(self.ctx.spec))
        keep = [o.goal.box for o in wm.objects if o.current is None] + list(obstacles)
        return resolve_collisions(fps, grid, reachable=self.reachable, keep_clear=keep, seed=self.seed)
