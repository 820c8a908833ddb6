"""Carry one object to a target: the pick-place skill the evaluation and the scripted tidy use.

:func:`carry` opens what must be opened at the source and the destination, picks, drives to a
place stand, places and closes again; :func:`stash` puts an object that a failed carry left in
hand down on a free surface; :func:`find_buffer` finds such a surface. A :class:`SkillRun`
records every skill result of a sequence, and :class:`CarryFailed` carries the failing one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.spatial import cKDTree

from mopor_maniskill.core.boxes import Box3D, BoxArray, boxes_overlap_matrix
from mopor_maniskill.core.status import SkillStatus
from mopor_maniskill.core.world_model import SkillResult

from . import motion
from .primitives import (
    SkillContext,
    close_receptacle,
    doors_drawn_in,
    free_point_near,
    navigate,
    navigate_round_doors,
    open_receptacle,
    pick,
    place,
)
from .scene import (
    REACH_M,
    enclosure_joints,
    is_enclosure_open,
    object_box,
    open_door_footprints,
    open_stand_distance,
    stand_candidates,
    support_of,
)

__all__ = ["PLACE_STAND_M", "CarryFailed", "SkillRun", "approach_pick", "carry", "find_buffer", "navigate_to_place", "open_for", "stash"]


class CarryFailed(Exception):
    """A skill of a carry failed; ``result`` is that skill's :class:`SkillResult` (its ``status``
    says why)."""

    def __init__(self, result: SkillResult):
        super().__init__(f"{result.skill}: {result.reason}")
        self.result = result


class SkillRun:
    """The skill results of one sequence (a carry, a tidy), in order; :meth:`do` raises
    :class:`CarryFailed` on a failure, :meth:`do_soft` does not."""

    def __init__(self, ctx: SkillContext):
        self.ctx = ctx
        self.results: list[SkillResult] = []

    def do_soft(self, result: SkillResult) -> bool:
        """Record ``result`` and say whether it succeeded, without raising."""
        self.results.append(result)
        return result.success

    def do(self, result: SkillResult) -> SkillResult:
        self.results.append(result)
        if not result.success:
            raise CarryFailed(result)
        return result


def find_buffer(ctx: SkillContext, oid: str, near_xy, clearance_m: float = 0.03, step_m: float = 0.05,
                avoid: Sequence[Box3D] = ()):
    """A free resting position for ``oid`` on an open (non-enclosed) surface near ``near_xy``,
    clear of every object's current box, every goal and the boxes in ``avoid`` (e.g. buffers
    already promised to other objects), and within reach of the drivable floor;
    (receptacle id, surface id, xyz), or None."""
    spec = ctx.spec
    o = spec.object(oid)
    taken = [object_box(ctx.env, x.id) for x in spec.objects if x.id != oid]
    taken += [Box3D(tuple(x.goal.position), tuple(x.size), x.goal.yaw) for x in spec.objects]
    taken += list(avoid)
    taken_arr = BoxArray.from_boxes(taken)
    half = max(o.size[0], o.size[1]) / 2 + clearance_m
    cands = []
    for r in spec.receptacles:
        for s in r.surfaces:
            if s.enclosed or s.max_height < o.size[2] + 0.02 or s.hx < half or s.hy < half:
                continue
            xs = np.arange(s.cx - s.hx + half, s.cx + s.hx - half + 1e-9, step_m)
            ys = np.arange(s.cy - s.hy + half, s.cy + s.hy - half + 1e-9, step_m)
            for lx in xs:
                for ly in ys:
                    wx, wy = r.pose.transform(float(lx), float(ly))
                    cands.append((math.hypot(wx - near_xy[0], wy - near_xy[1]), r.id, s.id,
                                  (wx, wy, s.z + o.size[2] / 2), r.pose.yaw))
    cands.sort(key=lambda c: c[0])
    # only spots the agent can later reach from the floor it can drive on
    rows, cols = np.nonzero(ctx.geodesics.labels == ctx.geodesics.main_component)
    floor = cKDTree(ctx.grid.cell_to_world(np.stack([rows, cols], axis=1)))
    for _, rid, sid, xyz, yaw in cands[:4000]:
        if floor.query(xyz[:2])[0] > REACH_M - 0.3:
            continue
        box = Box3D(xyz, (2 * half, 2 * half, o.size[2]), 0.0)
        if not boxes_overlap_matrix(BoxArray.from_boxes([box]), taken_arr, tol_m=0.0)[0].any():
            return rid, sid, xyz
    return None


def open_for(run: SkillRun, rid: str, sid: str, sought) -> tuple[str, ...]:
    ctx = run.ctx
    joints = enclosure_joints(ctx.spec, rid, sid)
    if not joints or is_enclosure_open(ctx.env, rid, sid):
        return ()
    # doors swing and drawers slide out toward the agent: with an object in hand (carried in
    # front of the base) stand farther back so the moving part clears it
    holding = ctx.env.unwrapped.held_object is not None
    run.do(navigate(ctx, rid, sought=sought, distance_m=open_stand_distance(ctx.spec.receptacle(rid), holding)))
    run.do(open_receptacle(ctx, rid, joint=joints, sought=sought))
    return joints


def found_open(ctx: SkillContext, where: tuple[str, str]) -> tuple[str, ...]:
    """The joints of the enclosure ``where`` (receptacle, surface) when it stands open already
    (an earlier carry that failed could not shut it), else (). The carry closes these too: a door
    left open stays open through every later carry that finds it open, and it walls in the drives
    that come after (the base stuck against a fridge's door for four steps, multi-10-fo seed 6363
    episode 5, every method)."""
    joints = enclosure_joints(ctx.spec, *where)
    return tuple(joints) if joints and is_enclosure_open(ctx.env, *where) else ()


def approach_pick(ctx: SkillContext, oid: str, src: tuple[str, str] | None, sought) -> SkillResult:
    """Drive to where ``oid`` can be picked. Behind open doors the stand is chosen and the drive
    planned round the doors' swing, as for a place (:func:`navigate_to_place`): a base driven
    into an open door pushes it shut, and the pick behind it then fails (a fridge door shut
    three times in a row on the approach to an orange on a lower shelf, for every method)."""
    if src is not None and enclosure_joints(ctx.spec, *src) and open_door_footprints(
            ctx.spec.receptacle(src[0]), ctx.env.unwrapped.receptacle_qpos(src[0])):
        return navigate_to_place(ctx, src, np.asarray(ctx.env.unwrapped.object_positions()[oid], dtype=float))
    return navigate(ctx, oid, sought=sought)


def carry(run: SkillRun, oid: str, dst: tuple[str, str], target_fn, yaw: float) -> str:
    """Carry ``oid`` to ``dst``, opening what must be opened and closing it again.

    Raises ``CarryFailed`` when the object is not put down at the target (what the carry opened at
    the destination is closed again first, the object still in hand). Returns ``""``, or the
    reason the destination could not be closed again after a successful place: the object is
    at its target then, and the door is left open: a door that will not shut again does not undo
    a place that succeeded (tests/unit/skills/test_carry_close.py)."""
    ctx = run.ctx
    sought = (oid,)
    src = support_of(ctx.env, oid)
    opened = (open_for(run, *src, sought) or found_open(ctx, src)) if src is not None else ()
    run.do(approach_pick(ctx, oid, src, sought))
    if src is not None and not is_enclosure_open(ctx.env, *src):
        # the approach nudged the door (opened now or found open): open it again from a stand
        # clear of its swing (opening it from where the base stands now would stall it against
        # the base), then come back
        opened = open_for(run, *src, sought) or opened
        run.do(approach_pick(ctx, oid, src, sought))
    run.do(pick(ctx, oid))
    if opened:
        # back off so the closing door or drawer clears the carried object
        run.do(navigate_round_doors(ctx, src[0], open_stand_distance(ctx.spec.receptacle(src[0]), True), sought))
        run.do(close_receptacle(ctx, src[0], joint=opened))
    opened = open_for(run, *dst, sought) or found_open(ctx, dst)
    try:
        target = np.asarray(target_fn(), dtype=float)
        run.do(navigate_to_place(ctx, dst, target))
        if not is_enclosure_open(ctx.env, *dst):  # the approach nudged the door: as above
            opened = open_for(run, *dst, sought) or opened
            run.do(navigate_to_place(ctx, dst, np.asarray(target_fn(), dtype=float)))
        target = np.asarray(target_fn(), dtype=float)  # drawer goals move with the open drawer
        run.do(place(ctx, oid, target, yaw))
    except CarryFailed:
        if opened:
            # the carry fails (e.g. the target is taken by an object that was behind the door):
            # shut what it opened, still holding the object, before the failure is reported. A
            # door left open stays open through later carries, which find it open and so never
            # close it, and open doors block the drives that come after
            rec = ctx.spec.receptacle(dst[0])
            if run.do_soft(navigate_round_doors(ctx, dst[0], open_stand_distance(rec, True), sought)):
                run.do_soft(close_receptacle(ctx, dst[0], joint=opened))
        raise
    if opened:
        try:
            # step back out of the door's swing (the place stand is closer than the door is wide);
            # where the stand cannot be reached (an island or a wall behind it) the close is tried
            # from where the back-off stopped, since a door left open walls in the drives after it
            stand = open_stand_distance(ctx.spec.receptacle(dst[0]))
            run.do_soft(navigate_round_doors(ctx, dst[0], stand, sought))
            if not run.do_soft(close_receptacle(ctx, dst[0], joint=opened)):
                # the base still stood in the swing: back off further, staying within reach, and retry
                run.do(navigate_round_doors(ctx, dst[0], min(stand + 0.4, REACH_M - 0.1), sought))
                run.do(close_receptacle(ctx, dst[0], joint=opened))
        except CarryFailed as exc:
            return str(exc)
    return ""


def stash(run: SkillRun, oid: str, near_xy) -> np.ndarray | None:
    """Put the held ``oid`` down on a free open surface near ``near_xy`` (see
    :func:`find_buffer`) after a carry failed with it in hand; the resting position, or None when
    there is no such spot (still held), the drive fails (still held) or the place fails (held
    still when the spot was taken, released off the spot when it did not settle there).

    Dropped where it was instead, it fell to the floor in front of the receptacle it could not be
    put into, where the base stands to open that receptacle or to reach its neighbours, and
    blocked the drives there."""
    ctx = run.ctx
    fb = find_buffer(ctx, oid, near_xy)
    if fb is None:
        return None
    rid, sid, xyz = fb
    xyz = np.asarray(xyz, dtype=float)
    if not run.do_soft(navigate_to_place(ctx, (rid, sid), xyz)):
        return None
    if not run.do_soft(place(ctx, oid, xyz, 0.0)):
        return None
    return xyz


PLACE_STAND_M = (0.55, 0.7, 0.9)
"""Distances in front of an articulated receptacle tried for a place stand while a door of it
stands open (beside the door, or round it)."""


def navigate_to_place(ctx: SkillContext, dst: tuple[str, str], target) -> SkillResult:
    """Stand within reach of a place target on receptacle ``dst[0]`` (front only if articulated).

    While a door of it stands open the drive is planned on a map with the open doors drawn in,
    to the nearest stand in front (level with the target, beside the door or round it): a drive
    into an open door pushes it shut before the place. Without such a stand, the usual one is
    taken."""
    rec = ctx.spec.receptacle(dst[0])
    pose = motion.base_pose(ctx.env)
    here = (float(pose[0]), float(pose[1]))
    txy = (float(target[0]), float(target[1]))

    def nearest(geo, stands):
        best, best_d = None, math.inf
        for stand in stands:
            app = geo.approach(stand, max_snap_m=0.4)
            if not app.ok or math.hypot(app.xy[0] - txy[0], app.xy[1] - txy[1]) > REACH_M - 0.1:
                continue
            d = geo.distance(here, app.xy)
            if d < best_d:
                best, best_d = app.xy, d
        return best

    usual = [s for s, _ in stand_candidates(rec, txy, 0.7 if rec.articulated else 0.55, front_only=rec.articulated)]
    geo = doors_drawn_in(ctx, rec.id)
    if geo is not None:
        w, d = rec.size[0], rec.size[1]
        lateral = (-w / 2 - 0.4, -w / 2 - 0.2, -w / 4, 0.0, w / 4, w / 2 + 0.2, w / 2 + 0.4)
        around = [rec.pose.transform(lx, -d / 2 - dist) for dist in PLACE_STAND_M for lx in lateral]
        best = nearest(geo, usual + around)
        if best is not None:
            return navigate(ctx, best, face=txy, geodesics=geo)
    best = nearest(ctx.geodesics, usual)
    if best is None:
        near = free_point_near(ctx, txy)
        best = None if near is None else near[0]
    if best is None:
        return SkillResult("navigate", False, f"no reachable stand point to place on {dst[0]}",
                           status=SkillStatus.NAV_NO_PATH)
    return navigate(ctx, best, face=txy)
