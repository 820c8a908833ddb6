"""A scripted tidy with ground-truth positions: the skills' end-to-end check.

Objects are restored in episode order. Before an object is carried to its goal, an object
sitting on that goal is moved to a buffer (a free spot on some open surface, clear of every
goal); containers are opened for the pick or the place and closed afterwards.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from mopor_maniskill.core.boxes import Box3D, BoxArray, boxes_overlap_matrix
from mopor_maniskill.core.status import SkillStatus
from mopor_maniskill.core.world_model import SkillResult

from .carry import CarryFailed, SkillRun, carry, find_buffer, stash
from .primitives import SkillContext
from .scene import object_box

__all__ = ["TidyReport", "restore_object", "scripted_tidy"]


@dataclass(frozen=True)
class TidyReport:
    """Outcome of one scripted tidy: every skill result, success, misplaced count, seconds."""

    results: tuple[SkillResult, ...]
    success: bool
    num_misplaced: int
    seconds: float
    traversal_m: float


def _misplaced(ctx: SkillContext, oid: str) -> bool:
    u = ctx.env.unwrapped
    return float(np.linalg.norm(u.object_positions()[oid] - u.goal_positions_now()[oid])) > 0.05


def _goal_blockers(ctx: SkillContext, oid: str) -> list[str]:
    spec = ctx.spec
    o = spec.object(oid)
    goal = Box3D(tuple(o.goal.position), tuple(o.size), o.goal.yaw)
    others = [x.id for x in spec.objects if x.id != oid and x.id != ctx.env.unwrapped.held_object]
    if not others:
        return []
    arr = BoxArray.from_boxes([object_box(ctx.env, x) for x in others])
    hit = boxes_overlap_matrix(BoxArray.from_boxes([goal]), arr, tol_m=0.005)[0]
    return [x for x, h in zip(others, hit) if h]


def restore_object(run: SkillRun, oid: str, depth: int = 0) -> None:
    ctx = run.ctx
    if not _misplaced(ctx, oid):
        return
    o = ctx.spec.object(oid)
    for b in _goal_blockers(ctx, oid):
        if depth > 3:
            raise CarryFailed(SkillResult("buffer", False, f"goal of {oid} still blocked after {depth} moves",
                                          status=SkillStatus.GOAL_BLOCKED))
        buf = find_buffer(ctx, b, o.goal.position[:2])
        if buf is None:
            raise CarryFailed(SkillResult("buffer", False, f"no free buffer for {b}", status=SkillStatus.NO_BUFFER))
        rid, sid, xyz = buf
        carry(run, b, (rid, sid), lambda xyz=xyz: xyz, 0.0)
    carry(run, oid, (o.goal.receptacle_id, o.goal.surface_id),
           lambda: ctx.env.unwrapped.goal_positions_now()[oid], o.goal.yaw)


def scripted_tidy(ctx: SkillContext, max_rounds: int = 2) -> TidyReport:
    """Tidy the current state of ``ctx.env`` (already reset to the current phase)."""
    t0 = time.perf_counter()
    run = SkillRun(ctx)
    for _ in range(max_rounds):
        todo = [o.id for o in ctx.spec.objects if _misplaced(ctx, o.id)]
        if not todo:
            break
        for oid in todo:
            try:
                restore_object(run, oid)
            except CarryFailed:
                u = ctx.env.unwrapped
                held = u.held_object
                if held is not None:  # put it down on a free surface near its goal to keep going
                    stash(run, held, ctx.spec.object(held).goal.position[:2])
                if u.held_object is not None:  # no spot, or the drive there failed: where it is
                    p = u.object_positions()[u.held_object]
                    u.detach(tuple(float(v) for v in p), 0.0)
    info = ctx.env.unwrapped.evaluate()
    return TidyReport(tuple(run.results), bool(info["success"][0]), int(info["num_misplaced"][0]),
                      time.perf_counter() - t0, float(sum(r.traversal_m for r in run.results)))
