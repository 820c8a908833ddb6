"""Frontier exploration: Ours-GE as the paper defines it (docs/design.md, "Search strategies").

The paper's Ours-GE finds unseen objects by coverage exploration (frontier-based, as in Active
Neural SLAM) and never opens a receptacle. Here the agent keeps, on its own occupancy map (the
``M^2D`` of the episode as it knows it), the floor cells the current state's views have shown
(:class:`ExploredArea`): each view's depth is back-projected, and per image column the cells
along the floor from the camera out to the farthest point seen below :attr:`FrontierConfig.max_height_m`
(at most :attr:`FrontierConfig.range_m` away) count as seen. A *frontier* cell is a seen floor
cell next to an unseen one; frontier cells that touch form a frontier, and one of fewer than
:attr:`FrontierConfig.min_frontier_cells` cells is ignored. While objects are unseen, the next
step drives to the nearest frontier by geodesic distance (its nearest reachable cell) and looks
round there (:func:`~mopor_maniskill.skills.search.look_around`).
As the paper's Ours-GE, which "explicitly explores the entire apartment", the looks come before
any rearranging, while objects are unseen and a frontier is left; with
:attr:`FrontierConfig.interleave` whatever has come into view is rearranged before the next
frontier is chosen. Exploration ends when no frontier is left or after
:attr:`FrontierConfig.max_looks` looks. After a look the cells within
:attr:`FrontierConfig.done_radius_m` of its target count as seen, so a spot the base could not
show from where it stopped is not chosen again. A look is one step; it counts as many search
attempts (EOD's N_SV̄) as goals Active Neural SLAM's global policy would have issued over its
drive and its turns (the paper's count for its exploration baseline; see
:attr:`FrontierConfig.goal_every_steps`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from mopor_maniskill.core.planning import Search
from mopor_maniskill.perception.frames import CameraFrame, pixel_rays
from mopor_maniskill.skills.search import look_around

__all__ = ["ExploredArea", "FrontierConfig", "FrontierSearch"]


@dataclass(frozen=True)
class FrontierConfig:
    """How the frontier exploration sees and chooses."""

    range_m: float = 3.5
    """Depth farther than this (horizontally) does not count as seen."""
    max_height_m: float = 1.0
    """Only points below this height end a column's ray (above it a column may see over a tall
    cabinet to the wall behind, whose floor it does not show)."""
    column_stride: int = 2
    """Every this many image columns cast one ray."""
    row_stride: int = 2
    """Every this many image rows are read for a column's farthest point."""
    min_frontier_cells: int = 8
    """A frontier of fewer cells is ignored (at 5 cm cells: 40 cm of border)."""
    headings: int = 8
    """Views of the look round at a frontier."""
    max_looks: int = 80
    """Frontier looks per episode at most."""
    done_radius_m: float = 0.75
    """After a look at a frontier, its cells this close to the target count as seen."""
    interleave: bool = False
    """False (the paper's Ours-GE, which "explicitly explores the entire apartment"): while
    objects are unseen and a frontier is left, the next step is a frontier look, before any
    rearranging. True (a variant): what has come into view is rearranged before the next
    frontier is chosen."""
    forward_step_m: float = 0.25
    """The low-level forward step of the exploration policy the attempts are counted in
    (Active Neural SLAM, in Habitat: 0.25 m)."""
    turn_step_deg: float = 10.0
    """Its low-level turn (10 degrees)."""
    goal_every_steps: int = 25
    """Its global policy issues a new goal every this many low-level steps. The paper counts
    "each newly generated location or a set of navigational steps from the exploration policy"
    as a search attempt (EOD's N_SV̄): a look that drove d metres and turned a degrees counts
    ``max(1, ceil((d / forward_step_m + a / turn_step_deg) / goal_every_steps))``."""

    def __post_init__(self):
        for name in ("range_m", "max_height_m", "done_radius_m", "forward_step_m", "turn_step_deg"):
            if not getattr(self, name) > 0:
                raise ValueError(f"FrontierConfig.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("column_stride", "row_stride", "min_frontier_cells", "headings", "max_looks",
                     "goal_every_steps"):
            if getattr(self, name) < 1:
                raise ValueError(f"FrontierConfig.{name} must be >= 1, got {getattr(self, name)!r}")


class ExploredArea:
    """The floor cells of ``grid`` (an :class:`~mopor_maniskill.core.navgrid.grid.M2D`) that the
    views fed to :meth:`add_view` have shown (see the module docstring)."""

    def __init__(self, grid, config: FrontierConfig = FrontierConfig()):
        self.grid = grid
        self.config = config
        self.seen = np.zeros(grid.shape, dtype=bool)
        self.n_views = 0

    def add_view(self, frame: CameraFrame) -> None:
        cfg = self.config
        self.n_views += 1
        depth = np.asarray(frame.depth_m, dtype=np.float64)
        h, w = depth.shape
        rows = np.arange(0, h, cfg.row_stride)
        cols = np.arange(0, w, cfg.column_stride)
        d = depth[np.ix_(rows, cols)]
        rr, cc = np.meshgrid(rows.astype(float), cols.astype(float), indexing="ij")
        cam = pixel_rays(frame, rr, cc) * d[..., None]
        R, t = frame.extrinsic[:, :3], frame.extrinsic[:, 3]
        world = (cam - t) @ R  # as backproject_pixels
        c = np.asarray(frame.camera_position, dtype=np.float64)
        dx, dy = world[..., 0] - c[0], world[..., 1] - c[1]
        dist = np.hypot(dx, dy)
        ok = (d > 0) & (world[..., 2] < cfg.max_height_m)
        dist = np.where(ok, np.minimum(dist, cfg.range_m), -1.0)
        far = dist.max(axis=0)  # per column: the farthest point seen low enough
        k = dist.argmax(axis=0)
        keep = far > 0
        if not keep.any():
            return
        j = np.flatnonzero(keep)
        ang = np.unwrap(np.arctan2(dy[k[j], j], dx[k[j], j]))
        far = far[j]
        step = self.grid.resolution_m / 2
        if len(j) > 1:  # rays between neighbouring columns, as far as the nearer of the two: no gaps far out
            gap = np.abs(np.diff(ang))
            m = np.maximum(1, np.ceil(gap * np.maximum(far[:-1], far[1:]) / step)).astype(np.int64)
            m = np.where(np.diff(j) == 1, m, 1)  # not across a column without a point
            base = np.repeat(np.arange(len(j) - 1), m)
            frac = np.concatenate([np.arange(n) / n for n in m])
            ang = np.concatenate([ang[base] + frac * np.diff(ang)[base], ang[-1:]])
            far = np.concatenate([np.where(frac > 0, np.minimum(far[base], far[base + 1]), far[base]), far[-1:]])
        ux, uy = np.cos(ang), np.sin(ang)
        n = math.ceil(far.max() / step) + 1
        s = np.arange(n) * step
        s = np.where(s[None, :] <= far[:, None], s[None, :], far[:, None])  # clipped at each ray's end
        px, py = c[0] + ux[:, None] * s, c[1] + uy[:, None] * s
        rc = self.grid.world_to_cell(np.stack([px.ravel(), py.ravel()], axis=-1))
        inb = self.grid.in_bounds(rc)
        self.seen[rc[inb, 0], rc[inb, 1]] = True

    def frontiers(self) -> list[np.ndarray]:
        """Frontiers (each an (N, 2) array of cell (row, col)) of at least
        ``min_frontier_cells`` cells: seen floor cells with an unseen floor 4-neighbour."""
        floor = ~np.asarray(self.grid.occupied)
        unseen = floor & ~self.seen
        near_unseen = np.zeros_like(unseen)
        near_unseen[1:] |= unseen[:-1]
        near_unseen[:-1] |= unseen[1:]
        near_unseen[:, 1:] |= unseen[:, :-1]
        near_unseen[:, :-1] |= unseen[:, 1:]
        front = floor & self.seen & near_unseen
        lab, n = ndimage.label(front, structure=np.ones((3, 3), dtype=bool))
        if n == 0:
            return []
        sizes = np.bincount(lab.ravel())
        out = []
        order = np.argsort(lab.ravel(), kind="stable")
        bounds = np.searchsorted(lab.ravel()[order], np.arange(n + 2))
        for k in range(1, n + 1):
            if sizes[k] >= self.config.min_frontier_cells:
                idx = order[bounds[k]:bounds[k + 1]]
                out.append(np.stack(np.divmod(idx, lab.shape[1]), axis=-1))
        return out

    def mark_seen_near(self, xy, radius_m: float) -> None:
        """Count the cells within ``radius_m`` of ``xy`` as seen."""
        g = self.grid
        r = math.ceil(radius_m / g.resolution_m)
        rc = g.world_to_cell(np.asarray(xy, dtype=float))
        rr, cc = np.mgrid[-r:r + 1, -r:r + 1]
        disk = rr ** 2 + cc ** 2 <= r * r
        cells = np.stack([rc[0] + rr[disk], rc[1] + cc[disk]], axis=-1)
        cells = cells[g.in_bounds(cells)]
        self.seen[cells[:, 0], cells[:, 1]] = True


class FrontierSearch:
    """Ours-GE's search strategy: frontier exploration of the current state, interleaved with
    rearrangement, never opening a receptacle (see the module docstring). The world model knows
    only receptacles, so the next frontier's target stands in as the receptacle nearest to it,
    placed at the target."""

    full_knowledge = False

    def __init__(self, config: FrontierConfig = FrontierConfig()):
        self.config = config
        self.area: ExploredArea | None = None
        self.looks = 0
        self._target: tuple[float, float] | None = None
        self._target_views = -1  # the area's view count when the target was chosen

    # -------------------------------------------------------------- the explored area
    def start(self, episode) -> None:
        self.area = ExploredArea(episode.geodesics.grid, self.config)
        ctx = episode.ctx
        ctx.view_listeners.append(self.area)
        if ctx.last_obs is not None:  # the first view, taken before the strategy started
            self.area.add_view(CameraFrame.from_obs(ctx.last_obs))

    def target(self, episode) -> tuple[float, float] | None:
        """The point to drive to next: the nearest reachable cell of the nearest frontier (by
        geodesic distance from the base), or None when there is none (or the looks are spent)."""
        if self.area is None or self.looks >= self.config.max_looks:
            return None
        if self._target_views == self.area.n_views:
            return self._target
        self._target_views = self.area.n_views
        self._target = None
        fronts = self.area.frontiers()
        if fronts:
            field = episode.geodesics.distance_field(episode.pose()[:2])
            best = math.inf
            for cells in fronts:
                d = field[cells[:, 0], cells[:, 1]]
                k = int(np.argmin(d))
                if d[k] < best:
                    best = float(d[k])
                    self._target = tuple(float(v) for v in self.area.grid.cell_to_world(cells[k]))
        return self._target

    # -------------------------------------------------------------- the strategy protocol
    def exhausted(self, episode) -> bool:
        return self.target(episode) is None

    def _anchor(self, episode, xy) -> str:
        return min(episode.receptacles, key=lambda r: math.dist(xy, r.centroid[:2])).receptacle_id

    def candidates(self, episode, oid):
        xy = self.target(episode)
        if xy is None or not episode.receptacles:
            return ()
        return ((self._anchor(episode, xy), 0.0),)

    def receptacle_positions(self, episode, positions):
        xy = self.target(episode)
        if xy is not None and episode.receptacles:
            positions[self._anchor(episode, xy)] = xy
        return positions

    def exploration_step(self, episode, unseen: Sequence[str]):
        """A frontier look while objects are unseen (with ``interleave``: and none in view is left
        to move)."""
        if not unseen or self.exhausted(episode):
            return None
        if self.config.interleave and any(o.status == "visible" and o.object_id not in episode.abandoned
                                          for o in episode.wm.objects):
            return None  # rearrange what came into view first
        return Search(unseen[0], self._anchor(episode, self.target(episode)))

    def look(self, episode, action: Search):
        from .searchers import SearchLook

        xy = self.target(episode)
        self.looks += 1
        sought = tuple(o.object_id for o in episode.wm.unseen)
        results = look_around(episode.ctx, xy, sought, headings=self.config.headings)
        self.area.mark_seen_near(xy, self.config.done_radius_m)
        self._target_views = -1
        turned = 360.0 * (self.config.headings - 1) / self.config.headings  # the look round
        return SearchLook(results, f"frontier {xy[0]:.2f},{xy[1]:.2f}", None,
                          attempts=self.attempts(sum(r.traversal_m for r in results), turned))

    def attempts(self, driven_m: float, turned_deg: float) -> int:
        """The search attempts a look that drove ``driven_m`` metres and turned ``turned_deg``
        degrees counts (see :attr:`FrontierConfig.goal_every_steps`)."""
        cfg = self.config
        steps = driven_m / cfg.forward_step_m + turned_deg / cfg.turn_step_deg
        return max(1, math.ceil(steps / cfg.goal_every_steps - 1e-9))
