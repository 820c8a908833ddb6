"""Goal-state exploration: visit every room and every receptacle, open what opens, look.

The agent spins at the centre of each room (``spin_headings`` views), then visits the
receptacles in greedy nearest-first order: it stands in front of each and looks; articulated
ones are opened one group at a time (all doors of a cabinet together, each drawer alone),
looked into (behind doors from the front and from each side) and closed, then their open top
is looked at from diagonally beyond the front corners. Coverage decides the rest: a
receptacle's fixed looks end once its surfaces are covered, and completion looks
(:mod:`.view_planning`) cover what they left. Every processed view feeds the context's
perceivers, whose memories then hold ``O`` and ``R``. Viewpoints come from the episode's rooms
and furniture poses (the map), not from the objects.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

from mopor_maniskill.core.agent_model import AGENT_RADIUS_M
from mopor_maniskill.core.status import SkillStatus
from mopor_maniskill.core.world_model import SkillResult

from . import motion
from .coverage import SurfaceCoverage
from .primitives import (
    SkillContext,
    ViewTracker,
    close_receptacle,
    doors_drawn_in,
    navigate,
    navigate_round_doors,
    open_receptacle,
)
from .scene import SWING_MARGIN_M, open_door_clearance, open_stand_distance, stand_candidates
from .view_planning import CoverageConfig, CoveragePlanner

__all__ = [
    "ExplorationReport",
    "explore",
    "joint_groups",
    "look_at_receptacle",
    "look_from_sides",
    "look_into",
    "side_stands",
    "stopped",
    "top_corner_stands",
]


@dataclass(frozen=True)
class ExplorationReport:
    """What an exploration did: skill results, metres, control steps, views, seconds."""

    results: tuple[SkillResult, ...]
    traversal_m: float
    sim_steps: int
    n_views: int
    seconds: float

    @property
    def n_failed(self) -> int:
        return sum(not r.success for r in self.results)


def joint_groups(rec) -> list[tuple[str, ...]]:
    """The joints of ``rec`` opened together: all its doors as one group, each drawer alone."""
    doors = tuple(j.name for j in rec.joints if j.kind == "revolute")
    drawers = [(j.name,) for j in rec.joints if j.kind == "prismatic"]
    return ([doors] if doors else []) + drawers


WIDE_M = 1.0
"""Receptacles wider than this are also looked at from stands level with each half: from one
end of a bathtub or a long counter a small object at the far end spans too few pixels."""


def stopped(results) -> bool:
    """Whether the last of ``results`` ended on its stop condition (see :func:`navigate`)."""
    return bool(results) and bool(results[-1].detail.get("stopped"))


def look_at_receptacle(ctx: SkillContext, rec, distances=(0.6, 0.35), sought=(), stop=None) -> list[SkillResult]:
    """Stand in front of an open-top receptacle at each distance and look; wide ones get a
    near look at each half as well (the first reachable side, front first). ``stop``: the looks
    end at the first view where it holds."""
    out = []
    for d in distances:
        out.append(navigate(ctx, rec.id, distance_m=d, sought=sought, stop=stop))
        if stopped(out):
            return out
    if rec.size[0] > WIDE_M:
        w = rec.size[0]
        for lx in (w / 4, -w / 4):
            pt = rec.pose.transform(lx, 0.0)
            for stand, face in stand_candidates(rec, pt, 0.45):
                app = ctx.geodesics.approach(stand, max_snap_m=0.3)
                if app.ok:
                    out.append(navigate(ctx, app.xy, face=face, sought=sought, stop=stop))
                    break
            if stopped(out):
                return out
    return out


FAR_LOOK_M = 1.3
"""Behind open doors a second, shallower look from this far: from a head-height camera the
shelf above hides the back of a lower shelf at close range (a cup deep on a cabinet's bottom
shelf is seen from 1.3 m, not from 0.75 m)."""


DRAWER_FAR_M = 0.75
"""An open drawer is also looked into from this far beyond its pulled-out front: from the near
stand (0.75 m before the closed front) a low drawer's contents lie at the bottom edge of the view
(a 5.7 cm cube in a TV stand's bottom drawer: 0 or 15 pixels with a few cm of difference in the
stand, 16 from 20 cm farther back)."""


SIDE_LOOK_M = 0.75
"""Behind open doors, looks from each side of the front as well, this far out, facing the
middle: from straight in front an object on a shelf can hide one behind it (a 6 cm peach
behind a juice bottle on a fridge's top shelf)."""


def side_stands(rec, qpos) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Stands level with each front corner of ``rec`` (or, where an open door stands there, a
    quarter width in, if that clears the door), ``SIDE_LOOK_M`` out, with its joints at
    ``qpos``: (stand, face) pairs; a side with no stand clear of the open door has none."""
    w, d = rec.size[0], rec.size[1]
    q = qpos
    need = AGENT_RADIUS_M + SWING_MARGIN_M
    out = []
    for side in (1.0, -1.0):
        for lx in (side * w / 2, side * w / 4):
            stand = rec.pose.transform(lx, -d / 2 - SIDE_LOOK_M)
            if open_door_clearance(rec, stand, q) >= need:
                out.append((stand, (rec.pose.x, rec.pose.y)))
                break
    return out


def _optional_looks(ctx: SkillContext, stands, sought=(), max_snap_m: float = 0.2, stop=None,
                    geodesics=None) -> list[SkillResult]:
    """Looks from ``(stand, face)`` pairs that are extras: an unreachable stand is skipped, and a
    stand the base does not quite reach counts as a look from where it stopped. ``geodesics``:
    plan on this map where it has a way to the stand (one with open doors drawn in), else on
    the context's."""
    out = []
    for stand, face in stands:
        geo = None  # the first of geodesics and the context's map that reaches the stand
        for g in [x for x in (geodesics, ctx.geodesics) if x is not None]:
            app = g.approach(stand, max_snap_m=max_snap_m)
            if app.ok and g.path(tuple(motion.base_pose(ctx.env)[:2]), app.xy).reachable:
                geo = g
                break
        if geo is not None:
            r = navigate(ctx, app.xy, face=face, sought=sought, stop=stop,
                         geodesics=None if geo is ctx.geodesics else geo)
            out.append(r if r.success else replace(r, skill="look", success=True, reason="", status=SkillStatus.OK))
            if stopped(out):
                break
    return out


def look_from_sides(ctx: SkillContext, rec, sought=(), stop=None) -> list[SkillResult]:
    """With the doors of ``rec`` open: a look from each side of its front (see :data:`SIDE_LOOK_M`),
    driven round the open doors (a path through a door's swing wedged the base between the door
    and the bed beside a wardrobe)."""
    return _optional_looks(ctx, side_stands(rec, ctx.env.unwrapped.receptacle_qpos(rec.id)), sought, stop=stop,
                           geodesics=doors_drawn_in(ctx, rec.id))


def look_into(ctx: SkillContext, rec, group: tuple[str, ...], sought=(), sides: bool = True,
              stop=None) -> list[SkillResult]:
    """With ``group`` of ``rec`` open: a close, steep look inside, then past an open drawer's front
    (:data:`DRAWER_FAR_M`), and behind doors a far one and (``sides``) one from each side. The
    far and side looks are optional: where no stand point is reachable it is reported as a look
    that saw what it saw on the way (its metres still count), not as a failed skill. ``stop``:
    the looks end at the first view where it holds."""
    out = [navigate(ctx, rec.id, distance_m=0.75, sought=sought, stop=stop)]
    if stopped(out):
        return out
    travel = max((j.upper for j in rec.joints if j.name in group and j.kind == "prismatic"), default=0.0)
    if travel > 0:
        far = navigate(ctx, rec.id, distance_m=DRAWER_FAR_M + travel, sought=sought, stop=stop)
        out.append(far if far.success else replace(far, skill="look", success=True, reason="", status=SkillStatus.OK))
        if stopped(out):
            return out
    if any(j.name in group and j.kind == "revolute" for j in rec.joints):
        # round the open doors: a drive through their swing pushes a door, and where the doors
        # and a bed leave no way out (a wardrobe's front) it wedged the base for the rest of the
        # exploration
        far = navigate(ctx, rec.id, distance_m=FAR_LOOK_M, sought=sought, stop=stop,
                       geodesics=doors_drawn_in(ctx, rec.id))
        out.append(far if far.success else replace(far, skill="look", success=True, reason="", status=SkillStatus.OK))
        if sides and not stopped(out):
            out.extend(look_from_sides(ctx, rec, sought, stop=stop))
    return out


TOP_DIAGONAL_M = 0.35
"""An articulated receptacle's open top is also looked at from beyond each front corner, this far
out sideways and forward (about 45 degrees off its front), doors closed: its own stands (to open
and look in) are straight in front, where a tall object hides a flat one behind it (a 4 cm
flashlight 22 cm behind a 20 cm cereal box on a cabinet is seen from these, not from the front
corners' line)."""


def top_corner_stands(rec) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """(stand, face) pairs diagonally beyond the front corners of ``rec`` (see
    :data:`TOP_DIAGONAL_M`), none when it has no open top surface."""
    if not any(not s.enclosed and s.z >= rec.size[2] - 0.05 for s in rec.surfaces):
        return []
    w, d = rec.size[0], rec.size[1]
    m = TOP_DIAGONAL_M
    return [(rec.pose.transform(lx, -d / 2 - m), (rec.pose.x, rec.pose.y)) for lx in (w / 2 + m, -w / 2 - m)]


DEFAULT_COVERAGE = CoverageConfig()
"""The completion looks :func:`explore` plans by default."""


def _drawer_surface(rec, surface) -> bool:
    return surface.joint is not None and any(j.name == surface.joint and j.kind == "prismatic" for j in rec.joints)


def _close_from_front(ctx: SkillContext, rec, group: tuple[str, ...], tries: int = 2) -> list[SkillResult]:
    """Back to the stand in front of ``rec`` and close ``group``. The way there is planned round
    the open door panels: driven through a panel, the base stopped against it inside the door's
    swing, and the door then stalled against the base, stood open and walled the base in (a
    sideboard of multi-40-fo seed 3232 episode 4: every later drive fell short, 12 objects
    unseen). Where the base stands inside the panels' drawn-in swing (no path out on that map)
    the drive goes on the plain map, as it did before. A close that stalls is tried once more
    from the stand."""
    out: list[SkillResult] = []
    for _ in range(tries):
        out.append(navigate_round_doors(ctx, rec.id, open_stand_distance(rec)))
        out.append(close_receptacle(ctx, rec.id, joint=group))
        if out[-1].status is not SkillStatus.JOINT_STALLED:
            break
    return out


def explore(ctx: SkillContext, spin_headings: int = 8, open_containers: bool = True,
            close_view_m: float = 0.35, coverage: CoverageConfig | None = DEFAULT_COVERAGE) -> ExplorationReport:
    """Explore the env's current scene (normally reset to the goal phase). ``coverage``: a
    receptacle's fixed looks end once its surfaces are covered (every spot seen at the pixels the
    smallest probe needs), and after them (and inside each opened door group) completion looks
    cover what they left unseen (:mod:`.view_planning`); None: every fixed look, nothing more."""
    t0 = time.perf_counter()
    views0 = ctx.n_views
    results: list[SkillResult] = []
    spec = ctx.spec
    kept_coverage = ctx.coverage
    planner = None
    if coverage is not None:
        ctx.coverage = SurfaceCoverage(ctx.env)
        planner = CoveragePlanner(ctx, ctx.coverage, coverage)

    def boxes():
        if not ctx.perceivers:
            return []
        memory = ctx.perceivers[0].memory
        rough = getattr(memory, "rough_boxes", None)  # both memories have them: cheap boxes while views come in
        return rough() if rough is not None else [e.box for e in memory.objects()]

    def complete(rec, surface_ids, geodesics=None):
        if planner is not None and surface_ids:
            results.extend(planner.looks(rec, surface_ids, boxes(), geodesics))

    def seen_all(rec, surface_ids):
        """The stop condition of a receptacle's fixed looks: all of its surfaces covered."""
        if planner is None or not surface_ids:
            return None
        return lambda: planner.covered(rec, surface_ids, boxes())

    try:
        for room in spec.layout.rooms:
            app = ctx.geodesics.approach(room.center)
            if not app.ok:
                results.append(SkillResult("navigate", False, f"room {room.id}: {app.reason}",
                                           status=SkillStatus.NAV_NO_PATH))
                continue
            results.append(navigate(ctx, app.xy))
            t = ViewTracker(ctx)
            yaw0 = motion.base_pose(ctx.env)[2]
            for k in range(spin_headings):
                motion.turn_to(ctx.env, yaw0 + 2 * math.pi * k / spin_headings, on_step=t.on_step,
                               kinematic=ctx.kinematic)
                t.view()
            results.append(t.result("look", True))
        todo = list(spec.receptacles)
        while todo:
            p = motion.base_pose(ctx.env)
            rec = min(todo, key=lambda r: math.hypot(r.pose.x - p[0], r.pose.y - p[1]))
            todo.remove(rec)
            open_tops = [s.id for s in rec.surfaces if not s.enclosed]
            if not rec.articulated:
                # a far and a near view: the near one looks over basin walls and into shelves
                results.extend(look_at_receptacle(ctx, rec, (0.6, close_view_m), stop=seen_all(rec, open_tops)))
                complete(rec, open_tops)
                continue
            nav = navigate(ctx, rec.id, distance_m=open_stand_distance(rec))
            results.append(nav)
            if not (nav.success and open_containers):
                continue
            inside = [s.id for s in rec.surfaces if s.enclosed and not _drawer_surface(rec, s)]
            for group in joint_groups(rec):
                results.append(open_receptacle(ctx, rec.id, joint=group))
                shown = [s.id for s in rec.surfaces if s.enclosed and s.joint in group]
                results.extend(look_into(ctx, rec, group, stop=seen_all(rec, shown)))
                if any(j.name in group and j.kind == "revolute" for j in rec.joints):
                    complete(rec, inside, doors_drawn_in(ctx, rec.id))
                results.extend(_close_from_front(ctx, rec, group))
            results.extend(_optional_looks(ctx, top_corner_stands(rec), max_snap_m=0.3, stop=seen_all(rec, open_tops)))
            complete(rec, open_tops)
    finally:
        ctx.coverage = kept_coverage
    return ExplorationReport(tuple(results), float(sum(r.traversal_m for r in results)),
                             int(sum(r.sim_steps for r in results)), ctx.n_views - views0,
                             time.perf_counter() - t0)
