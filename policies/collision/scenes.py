"""Seeded synthetic receptacle maps with swaps, blocked goals and chains, for tests and benchmarks.

Not the benchmark generator (that writes EpisodeSpecs); a quick way to get many random
collision configurations without a simulator or a layout: receptacles with one to three
stacked surfaces scattered over a floor, objects with non-overlapping goal boxes, and current
boxes arranged so that ``n_swaps`` pairs sit on each other's goals, ``n_cycles`` triples sit on
each other's goals in a loop (a on b's, b on c's, c on a's) and ``n_blocked`` objects sit on the
goal of an object that is elsewhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mopor_maniskill.core.boxes import Box3D, BoxArray, boxes_overlap_matrix
from mopor_maniskill.core.collision import ObjectFootprint
from mopor_maniskill.core.receptacle_grid import DEFAULT_CELL_M, ReceptacleGrid, SurfaceRect

__all__ = ["SyntheticScene", "random_scene"]


class _NoRoom(RuntimeError):
    """One draw did not fit; random_scene redraws."""


@dataclass(frozen=True, eq=False)
class SyntheticScene:
    """A random collision configuration: the grid ``M^R`` and the objects' footprints."""

    grid: ReceptacleGrid
    objects: tuple[ObjectFootprint, ...]
    swap_pairs: tuple[tuple[str, str], ...]
    blocked: tuple[str, ...]
    cycles: tuple[tuple[str, str, str], ...] = ()


def _random_surfaces(rng: np.random.Generator, n_receptacles: int, floor_m: tuple[float, float]):
    rects, footprints = [], []
    tries = 0
    while len(footprints) < n_receptacles:
        tries += 1
        if tries > 200 * n_receptacles:
            raise _NoRoom(f"could not place {n_receptacles} receptacles on a {floor_m} m floor")
        w, d = rng.uniform(0.6, 1.8), rng.uniform(0.4, 0.9)
        yaw = rng.choice([0.0, math.pi / 2, math.pi, 3 * math.pi / 2]) + rng.uniform(-0.3, 0.3)
        x, y = rng.uniform(1.0, floor_m[0] - 1.0), rng.uniform(1.0, floor_m[1] - 1.0)
        fp = Box3D((x, y, 0.5), (w + 0.6, d + 0.6, 1.0), yaw)  # keep an aisle between pieces
        if (
            footprints
            and boxes_overlap_matrix(
                BoxArray.from_boxes([fp]), BoxArray.from_boxes(footprints)
            ).any()
        ):
            continue
        footprints.append(fp)
        rid = f"rec_{len(footprints) - 1:02d}"
        levels = int(rng.integers(1, 4))
        for lv in range(levels):
            rects.append(
                SurfaceRect(
                    rid, f"s{lv}", (x, y), yaw, (w / 2 - 0.02, d / 2 - 0.02), 0.35 + 0.4 * lv
                )
            )
    return rects


def random_scene(
    seed: int,
    n_objects: int = 40,
    n_swaps: int = 8,
    n_blocked: int = 6,
    n_receptacles: int = 16,
    floor_m: tuple[float, float] = (12.0, 10.0),
    cell_m: float = DEFAULT_CELL_M,
    n_cycles: int = 0,
) -> SyntheticScene:
    """A seeded random scene (see the module docstring). Raises ``RuntimeError`` if it cannot fit.

    Current boxes never interpenetrate and goal boxes never overlap (draws that break this are
    redrawn), so every scene is a consistent rearrangement problem.
    """
    need = 2 * n_swaps + 3 * n_cycles + 2 * n_blocked
    if need > n_objects:
        raise ValueError(
            f"{n_swaps} swaps, {n_cycles} 3-cycles and {n_blocked} blocked need {need} objects, "
            f"got {n_objects}"
        )
    for attempt in range(50):
        try:
            scene = _attempt(
                np.random.default_rng([seed, attempt]),
                seed,
                n_objects,
                n_swaps,
                n_blocked,
                n_receptacles,
                floor_m,
                cell_m,
                n_cycles,
            )
        except _NoRoom:
            continue
        cur = BoxArray.from_boxes([o.current for o in scene.objects])
        if not (boxes_overlap_matrix(cur, cur) & ~np.eye(len(cur), dtype=bool)).any():
            return scene
    raise RuntimeError(
        f"random_scene(seed={seed}): 50 draws failed (no room for the receptacles or objects, or "
        f"interpenetrating current boxes); use a larger floor or fewer objects"
    )


def _attempt(
    rng, seed, n_objects, n_swaps, n_blocked, n_receptacles, floor_m, cell_m, n_cycles
) -> SyntheticScene:
    rects = _random_surfaces(rng, n_receptacles, floor_m)
    sizes = np.column_stack(
        [
            rng.uniform(0.06, 0.25, n_objects),
            rng.uniform(0.06, 0.25, n_objects),
            rng.uniform(0.05, 0.3, n_objects),
        ]
    )
    yaws = rng.uniform(-math.pi, math.pi, n_objects)

    def sample_spot(i: int, taken: list[Box3D]) -> tuple[Box3D, SurfaceRect]:
        for _ in range(500):
            s = rects[int(rng.integers(len(rects)))]
            lx = rng.uniform(-s.half_extents[0], s.half_extents[0])
            ly = rng.uniform(-s.half_extents[1], s.half_extents[1])
            rel = yaws[i] - s.yaw
            ex = abs(math.cos(rel)) * sizes[i, 0] / 2 + abs(math.sin(rel)) * sizes[i, 1] / 2
            ey = abs(math.sin(rel)) * sizes[i, 0] / 2 + abs(math.cos(rel)) * sizes[i, 1] / 2
            if abs(lx) + ex > s.half_extents[0] or abs(ly) + ey > s.half_extents[1]:
                continue
            wx, wy = s.to_world(np.array([lx, ly]))
            b = Box3D(
                (float(wx), float(wy), s.z + sizes[i, 2] / 2), tuple(sizes[i]), float(yaws[i])
            )
            if (
                taken
                and boxes_overlap_matrix(BoxArray.from_boxes([b]), BoxArray.from_boxes(taken)).any()
            ):
                continue
            return b, s
        raise _NoRoom(f"random_scene(seed={seed}): no free spot for object {i}")

    goals, goal_surf = [], []
    for i in range(n_objects):
        b, s = sample_spot(i, goals)
        goals.append(b)
        goal_surf.append(s)
    surf_of = {id(b): s for b, s in zip(goals, goal_surf)}

    def at_goal_of(i: int, j: int) -> Box3D:
        g = goals[j]
        return Box3D(
            (g.center[0], g.center[1], g.z_min + sizes[i, 2] / 2), tuple(sizes[i]), float(yaws[i])
        )

    order = rng.permutation(n_objects)
    cur: dict[int, tuple[Box3D, SurfaceRect]] = {}
    swaps, blocked = [], []
    for k in range(n_swaps):
        a, b = int(order[2 * k]), int(order[2 * k + 1])
        cur[a] = (at_goal_of(a, b), surf_of[id(goals[b])])
        cur[b] = (at_goal_of(b, a), surf_of[id(goals[a])])
        swaps.append((a, b))
    base = 2 * n_swaps
    cycles = []
    for k in range(n_cycles):
        a, b, c = (int(order[base + 3 * k + m]) for m in range(3))
        cur[a] = (at_goal_of(a, b), surf_of[id(goals[b])])
        cur[b] = (at_goal_of(b, c), surf_of[id(goals[c])])
        cur[c] = (at_goal_of(c, a), surf_of[id(goals[a])])
        cycles.append((a, b, c))
    base += 3 * n_cycles
    for k in range(n_blocked):
        a, b = int(order[base + 2 * k]), int(order[base + 2 * k + 1])  # a sits on b's goal
        cur[a] = (at_goal_of(a, b), surf_of[id(goals[b])])
        blocked.append(b)
    # every other object: at its goal (about half) or misplaced to a spot clear of all boxes so far
    for i in range(n_objects):
        if i in cur:
            continue
        if i in blocked or rng.random() < 0.5:
            taken = [c for c, _ in cur.values()] + [goals[j] for j in range(n_objects)]
            cur[i] = sample_spot(i, taken)
        else:
            cur[i] = (goals[i], goal_surf[i])
    objects = []
    for i in range(n_objects):
        cb, cs = cur[i]
        gs = goal_surf[i]
        objects.append(
            ObjectFootprint(
                f"obj_{i:02d}",
                cb,
                goals[i],
                cs.receptacle_id,
                gs.receptacle_id,
                cs.surface_id,
                gs.surface_id,
            )
        )
    grid = ReceptacleGrid.from_surfaces(rects, cell_m).with_occupancy([o.current for o in objects])
    name = [o.object_id for o in objects]
    return SyntheticScene(
        grid,
        tuple(objects),
        tuple((name[a], name[b]) for a, b in swaps),
        tuple(name[b] for b in blocked),
        tuple(tuple(name[m] for m in c) for c in cycles),
    )
