"""Resolve blocked goals, swaps and longer cycles into ``P^B`` and an order of moves.

Paper (Algorithm 1, lines 5-12): a blocked object is held static (``P^B`` = its current spot)
until its blocker leaves; both objects of a swap get a CEM buffer. Beyond the paper:

- chains (a blocks b blocks c) come out as precedence pairs (a, b), (b, c): a DAG the planner
  can follow, and held objects are released one by one as the planner re-resolves after moves;
- loops of three or more (a on b's goal, b on c's, c on a's) are broken with one buffer, given
  to the member whose best buffer scores highest; loops tangled together are broken greedily,
  one buffer at a time, until no loop is left;
- no valid buffer on ``M^R`` (CEM, then exhaustively) → a caller-provided floor grid → if that
  fails too, an :class:`Infeasibility` naming the objects and why, and the objects are held.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence

import numpy as np

from mopor_maniskill.core.boxes import Box3D, BoxArray
from mopor_maniskill.core.collision import (
    CollisionCase,
    CollisionResolution,
    Infeasibility,
    ObjectFootprint,
    ObjectResolution,
    ResolvedGoal,
)
from mopor_maniskill.core.receptacle_grid import ReceptacleGrid

from .buffer import BufferQuery, BufferResult, BufferSpace, Reachability, SameSide
from .config import DEFAULT_CEM, CEMConfig
from .detect import detect_collisions

__all__ = ["resolve_collisions", "strongly_connected"]


def strongly_connected(adj: np.ndarray) -> list[list[int]]:
    """Strongly connected components with two or more nodes of a boolean adjacency matrix,
    each sorted, listed by smallest member."""
    n = adj.shape[0]
    if n == 0:
        return []
    reach = adj | np.eye(n, dtype=bool)
    while True:
        nxt = (reach.astype(np.uint8) @ reach.astype(np.uint8)) > 0
        if (nxt == reach).all():
            break
        reach = nxt
    mutual = reach & reach.T
    seen, out = np.zeros(n, bool), []
    for i in range(n):
        if seen[i]:
            continue
        members = np.flatnonzero(mutual[i])
        seen[members] = True
        if len(members) >= 2:
            out.append([int(m) for m in members])
    return out


def resolve_collisions(
    objects: Sequence[ObjectFootprint],
    grid: ReceptacleGrid,
    *,
    reachable: Reachability | None = None,
    same_side: SameSide | None = None,
    floor: ReceptacleGrid | None = None,
    keep_clear: Sequence[Box3D] = (),
    config: CEMConfig = DEFAULT_CEM,
    seed: int = 0,
) -> CollisionResolution:
    """Detect every blocked goal, swap and cycle among ``objects`` and resolve them.

    Args:
        objects: the objects whose current boxes are known (the paper's ``O^V``), each with its
            goal box. Unseen objects are left out; re-resolve when they are found.
        grid: ``M^R``. Its ``static_free`` marks receptacle space free of untracked clutter; the
            cells under ``objects``' current boxes are recomputed here, so a stale ``free`` is fine.
        reachable: optional ``(K, 3) box centres -> (K,) bool``; buffers must pass it.
        same_side: optional ``(target, (K, 3) box centres) -> (K,) bool``; a buffer must pass it
            for the point it should stay near (e.g. no wall between them).
        floor: optional grid over floor areas the catalog allows, tried only when ``grid`` has no
            valid buffer for an object.
        keep_clear: further boxes no buffer may overlap, e.g. the goal boxes of objects not seen
            yet (their goals are known from the goal state, their current boxes are not).
        config: detection tolerance, footprint mode and CEM settings.
        seed: CEM seed; the same inputs and seed give the same buffers.

    Returns:
        A :class:`CollisionResolution`: per object its case, blockers, ``P^B``; the precedence
        DAG; swaps and cycles found; and the infeasible cases with reasons. Never raises on an
        unresolvable configuration (bad input, e.g. duplicate ids, does raise ``ValueError``).
    """
    t0 = time.perf_counter()
    objects = tuple(objects)
    n = len(objects)
    ids = tuple(o.object_id for o in objects)
    cm = detect_collisions(objects, mode=config.footprint_mode, tol_m=config.overlap_tol_m)
    mis = cm.misplaced
    infeasible: list[Infeasibility] = []

    for name, mat, reason in (
        ("goal boxes", cm.goals_overlap, "goals_overlap"),
        ("current boxes", cm.currents_overlap, "currents_overlap"),
    ):
        for a, b in zip(*np.nonzero(np.triu(mat, 1))):
            infeasible.append(
                Infeasibility(
                    (ids[a], ids[b]), reason, f"the {name} of {ids[a]} and {ids[b]} overlap"
                )
            )

    into_misplaced = cm.blocks & mis[None, :]  # a blocks b, and b still has to reach its goal
    static_blockers = into_misplaced & ~mis[:, None]  # ... but a is already at its own goal
    for b in np.flatnonzero(static_blockers.any(0)):
        who = [ids[a] for a in np.flatnonzero(static_blockers[:, b])]
        infeasible.append(
            Infeasibility(
                (ids[b], *who),
                "goal_blocked_by_static",
                f"the goal of {ids[b]} is under {', '.join(who)}, already at its own goal",
            )
        )
    graph = into_misplaced & mis[:, None]  # blocks among objects that will move

    # ------------------------------------------------------------------ buffer search set-up
    currents = BoxArray.from_boxes([o.current for o in objects])
    goals = BoxArray.from_boxes([o.goal for o in objects])
    grid_now = grid.with_occupancy(currents, config.rest_z_tol_m)
    space = BufferSpace(grid_now, config, reachable, same_side)
    floor_space = (
        BufferSpace(floor.with_occupancy(currents, config.rest_z_tol_m), config, reachable, same_side)
        if floor is not None
        else None
    )
    handed: list[Box3D] = []
    clear_boxes = BoxArray.from_boxes(list(keep_clear))

    def search(i: int, partner: int) -> BufferResult:
        others = np.arange(n) != i
        parts = [currents[others], goals, clear_boxes]
        if handed:
            parts.append(BoxArray.from_boxes(handed))
        obstacles = BoxArray.concat(parts)
        g = objects[partner].goal
        query = BufferQuery(objects[i].current, (g.center[0], g.center[1], g.z_min), obstacles)
        rng = np.random.default_rng([seed, i, partner])
        res = space.cem(query, rng)
        if not res.found and config.exhaustive_fallback:
            ex = space.exhaustive(query)
            res = ex if ex.found else dataclasses.replace(res, reason=ex.reason)
        if not res.found and floor_space is not None:
            fl = floor_space.cem(query, rng)
            if not fl.found:
                fl = floor_space.exhaustive(query)
            if fl.found:
                res = dataclasses.replace(fl, source="floor")
            else:
                res = dataclasses.replace(res, reason=f"{res.reason}; floor areas: {fl.reason}")
        return res

    buffered: dict[int, tuple[BufferResult, int]] = {}
    failed: dict[int, str] = {}

    def hand_out(i: int, res: BufferResult, partner: int) -> None:
        buffered[i] = (res, partner)
        handed.append(objects[i].current.moved_to(res.position, res.yaw))

    swap_pairs = [(int(a), int(b)) for a, b in zip(*np.nonzero(np.triu(graph & graph.T, 1)))]
    for a, b in swap_pairs:  # paper: both objects of a swap get a buffer
        for x, partner in ((a, b), (b, a)):
            if x in buffered or x in failed:
                continue
            res = search(x, partner)
            if res.found:
                hand_out(x, res, partner)
            else:
                failed[x] = res.reason

    cut = np.zeros_like(graph)  # edges inside loops given up as infeasible
    while True:
        live = graph & ~cut
        # edges into a buffered object constrain its later move from the buffer, not this one
        live[:, list(buffered)] = False
        loops = strongly_connected(live)
        if not loops:
            break
        for loop in loops:
            best: tuple[BufferResult, int, int] | None = None
            for x in loop:
                if x in failed:
                    continue
                partner = next(y for y in loop if live[x, y])
                res = search(x, partner)
                if not res.found:
                    failed[x] = res.reason
                elif best is None or res.objective > best[0].objective:
                    best = (res, x, partner)
            if best is not None:
                hand_out(best[1], best[0], best[2])
                break  # re-split the remaining loops with this buffer in place
            members = tuple(ids[x] for x in loop)
            why = "; ".join(f"{ids[x]}: {failed.get(x, 'not tried')}" for x in loop)
            infeasible.append(
                Infeasibility(
                    members,
                    "no_buffer",
                    f"no valid buffer for any object of the loop {members}: {why}",
                )
            )
            cut[np.ix_(loop, loop)] = True

    # ------------------------------------------------------------------ assemble
    loops_all = strongly_connected(graph)
    in_loop = np.zeros(n, bool)
    for loop in loops_all:
        in_loop[loop] = True
    mutual = graph & graph.T
    results = []
    for i, o in enumerate(objects):
        blocked_by = tuple(ids[a] for a in np.flatnonzero(cm.blocks[:, i]))
        blocks = tuple(ids[b] for b in np.flatnonzero(cm.blocks[i, :]))
        case: CollisionCase
        if not mis[i]:
            case = "none"
        elif mutual[i].any():
            case = "swap"
        elif in_loop[i]:
            case = "cycle"
        elif into_misplaced[:, i].any():
            case = "blocked"
        else:
            case = "none"
        extra = {}
        if i in buffered:
            res, partner = buffered[i]
            goal = ResolvedGoal(res.position, res.yaw, res.receptacle_id, res.surface_id, "buffer")
            extra = {
                "buffer_objective": res.objective,
                "buffer_source": res.source,
                "buffer_for": ids[partner],
            }
        elif mis[i] and into_misplaced[:, i].any():
            goal = ResolvedGoal(
                o.current.center,
                o.current.yaw,
                o.current_receptacle_id,
                o.current_surface_id,
                "hold",
            )
        else:
            goal = ResolvedGoal(
                o.goal.center, o.goal.yaw, o.goal_receptacle_id, o.goal_surface_id, "goal"
            )
        results.append(
            ObjectResolution(o.object_id, case, bool(mis[i]), blocked_by, blocks, goal, **extra)
        )

    prec_mask = graph & ~cut
    prec_mask[:, list(buffered)] = False
    precedence = tuple((ids[a], ids[b]) for a, b in zip(*np.nonzero(prec_mask)))
    swaps = tuple((ids[a], ids[b]) for a, b in swap_pairs)
    cycles = tuple(tuple(ids[x] for x in loop) for loop in loops_all if len(loop) > 2)
    return CollisionResolution(
        tuple(results),
        precedence,
        swaps,
        cycles,
        tuple(infeasible),
        elapsed_s=time.perf_counter() - t0,
    )
