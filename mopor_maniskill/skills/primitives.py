"""Scripted skills: navigate, open / close a receptacle, pick, place, look.

Every skill drives the env through its ``pd_base_pos`` controller (base motion, see
:mod:`mopor_maniskill.skills.motion`), the joint drives of articulated receptacles, or the
env's magic grasp (``attach`` / ``detach``), and returns a
:class:`~mopor_maniskill.core.world_model.SkillResult`. While the base moves, a view is
processed every ``render_every_m`` of travel and once at the end; what was seen is in the result.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Sequence

import numpy as np

from mopor_maniskill.core.episode import EpisodeSpec
from mopor_maniskill.core.navgrid import M2D, Geodesics
from mopor_maniskill.core.status import SkillStatus
from mopor_maniskill.core.world_model import SkillResult
from mopor_maniskill.perception import CameraFrame, PerceptionConfig, SceneMemory, detect
from mopor_maniskill.perception.detect import detected_ids
from mopor_maniskill.perception.floor_map import FloorEvidence
from mopor_maniskill.perception.tracks import LearnedMemory

from . import motion
from .grounding import PositionGrounder
from .motion import NAVIGATION_MODES
from .scene import (
    OPEN_FRACTION,
    REACH_M,
    any_joint_open,
    clear_of_swing,
    gt_boxes,
    is_enclosure_open,
    movable_clearance,
    occupant_at,
    open_door_footprints,
    reach_stand_points,
    stand_candidates,
    support_of,
)

__all__ = [
    "NAVIGATION_MODES",
    "Perceiver",
    "SkillContext",
    "SoughtInView",
    "ViewTracker",
    "close_receptacle",
    "doors_drawn_in",
    "free_point_near",
    "look",
    "navigate",
    "open_receptacle",
    "pick",
    "place",
    "receptacle_contains",
]


class Perceiver:
    """One perception pipeline fed by the skills: a config and the memory it fills; with
    ``floor``, the depth of every view also goes into that map's evidence (the agent's ``M^2D``,
    :mod:`mopor_maniskill.perception.floor_map`).

    In learned mode the memory is a :class:`~mopor_maniskill.perception.tracks.LearnedMemory`
    whose entries are grounded to simulator ids by position in ``env``
    (:class:`~mopor_maniskill.skills.grounding.PositionGrounder`, the one grounding step).
    """

    def __init__(self, config: PerceptionConfig, spec: EpisodeSpec, env=None, floor: FloorEvidence | None = None):
        self.config = config
        self.env = env
        self.floor = floor
        arts = {r.id for r in spec.receptacles if r.articulated}
        rooms = {r.id: r.type for r in spec.layout.rooms}
        if config.mode == "learned":
            if env is None:
                raise ValueError("learned perception needs the env to ground its entries (Perceiver(..., env))")
            self.memory = LearnedMemory(config, arts, rooms, grounder=PositionGrounder(env))
        else:
            self.memory = SceneMemory(config, arts, rooms)
        self.labels = sorted({o.category for o in spec.objects})
        self.rng = np.random.default_rng(config.seed)

    def reset_memory(self, spec: EpisodeSpec) -> None:
        self.__init__(self.config, spec, self.env, None if self.floor is None else FloorEvidence(self.floor.config))


class SkillContext:
    """State shared by the skills of one episode: env, navigation map, perception, trajectory.

    ``perceivers`` are fed every processed view (e.g. one gt and one rgbd pipeline at once);
    ``watch`` (gt, no noise) decides what a SkillResult reports as seen. Unless
    ``render_every_step``, the context switches the env's ``render_sensors_on_step`` off and
    renders a frame only for a view it processes (the same frames, several times faster).
    ``navigation``: one of :data:`NAVIGATION_MODES`; "kinematic" moves the base along its
    planned path without physics wherever nothing movable is near (:mod:`.motion`).
    """

    def __init__(self, env, grid: M2D | None = None, perceivers: Sequence[Perceiver] = (),
                 render_every_m: float = 0.5, record_trajectory: bool = False,
                 render_every_step: bool = False, navigation: str = "physical"):
        if navigation not in NAVIGATION_MODES:
            raise ValueError(f"navigation must be one of {NAVIGATION_MODES}, got {navigation!r}")
        self.navigation = navigation
        self.env = env
        if hasattr(env.unwrapped, "render_sensors_on_step"):
            env.unwrapped.render_sensors_on_step = bool(render_every_step)
        self.spec: EpisodeSpec = env.unwrapped.episode_spec
        self.grid = grid if grid is not None else M2D.from_episode(self.spec)
        self.geodesics = self.grid.geodesics
        self.perceivers = list(perceivers)
        self.watch = PerceptionConfig(mode="gt")
        self.render_every_m = float(render_every_m)
        self.record_trajectory = record_trajectory
        self.trajectory: list[tuple[float, float, float]] = []
        self.last_obs = None
        self.n_views = 0
        self.perception_s = 0.0
        """Seconds spent in :meth:`process` (perception of the views), summed."""
        self.coverage = None
        """A :class:`~mopor_maniskill.skills.coverage.SurfaceCoverage` fed every processed view
        (the runner sets one for the current state), or None."""
        self.view_listeners: list = []
        """Further consumers of every processed view (each has ``add_view(frame)``), e.g. a
        search strategy's explored-area map."""

    @property
    def kinematic(self) -> bool:
        """Whether the base moves kinematically where nothing movable is near."""
        return self.navigation == "kinematic"

    def clearance(self):
        """The ``clear`` test of a kinematic drive from the scene as it stands (None: physical)."""
        return movable_clearance(self.env) if self.kinematic else None

    # -------------------------------------------------------------- perception
    def process(self, obs) -> tuple[set[str], set[str]]:
        """Run perception on one observation (and feed the frame to :attr:`coverage`); returns
        (object ids, receptacle ids) seen."""
        t = time.perf_counter()
        try:
            frame = CameraFrame.from_obs(obs)
            table = self.env.unwrapped.segment_table
            # the simulator boxes only where a gt pipeline reads them; the watch needs only ids
            boxes = gt_boxes(self.env) if any(p.config.mode == "gt" for p in self.perceivers) else None
            self.n_views += 1
            for p in self.perceivers:
                p.memory.add(detect(frame, table, p.config, gt_boxes=boxes, labels=p.labels, rng=p.rng))
                if p.floor is not None:
                    p.floor.add(frame)
            seen = detected_ids(frame, table, self.watch.min_pixels)  # the watch: gt, no noise
            if self.coverage is not None:
                self.coverage.add_view(frame)
            for listener in self.view_listeners:
                listener.add_view(frame)
            return ({iid for kind, iid in seen if kind == "object"},
                    {iid for kind, iid in seen if kind == "receptacle"})
        finally:
            self.perception_s += time.perf_counter() - t

    @property
    def step_frames_current(self) -> bool:
        """Whether an observation ``env.step`` returns holds a frame rendered at that step."""
        return bool(getattr(self.env.unwrapped, "render_sensors_on_step", True))

    def current_obs(self):
        """An observation rendered in the current state (the last step's, when it rendered)."""
        if self.last_obs is None:
            if self.step_frames_current:
                self.last_obs = motion.hold(self.env, 1)
            else:  # the camera part only, where the env has it (perception reads no more)
                u = self.env.unwrapped
                self.last_obs = u.render_view() if hasattr(u, "render_view") else u.get_obs()
        return self.last_obs


class SoughtInView(Exception):
    """Raised inside a skill's motion when its stop condition holds (caught by the skill)."""


class ViewTracker:
    """Collects what one skill call saw, processing a view every ``every_m`` of travel.

    ``stop``: asked after each processed view; once it returns True the tracker raises
    :class:`SoughtInView` from that view (a skill that takes a stop condition catches it and ends
    there: Algorithm 1, lines 18-19). ``travelled_m`` sums the base's motion over the steps seen.
    """

    def __init__(self, ctx: SkillContext, stop: Callable[[], bool] | None = None):
        self.ctx = ctx
        self.stop = stop
        self.stopped = False
        self.objects: set[str] = set()
        self.receptacles: set[str] = set()
        self.inside_seen: set[str] = set()  # receptacles seen while their inside was visible
        self.positions: dict[str, np.ndarray] = {}
        self._since = 0.0
        self._last = motion.base_pose(ctx.env)[:2]
        self.steps = 0
        self.travelled_m = 0.0

    def on_step(self, obs) -> None:
        # a step that did not render leaves the next view to render the current state
        self.ctx.last_obs = obs if self.ctx.step_frames_current else None
        self.steps += 1
        p = motion.base_pose(self.ctx.env)
        if self.ctx.record_trajectory:
            self.ctx.trajectory.append((float(p[0]), float(p[1]), float(p[2])))
        step = float(np.linalg.norm(p[:2] - self._last))
        self._since += step
        self.travelled_m += step
        self._last = p[:2]
        if self._since >= self.ctx.render_every_m:
            self._since = 0.0
            self.view()

    def view(self, obs=None) -> None:
        obs = self.ctx.current_obs() if obs is None else obs
        objs, recs = self.ctx.process(obs)
        self.objects |= objs
        self.receptacles |= recs
        self.inside_seen |= {r for r in recs if any_joint_open(self.ctx.env, r)}
        if objs:
            pos = self.ctx.env.unwrapped.object_positions()
            for o in objs:
                self.positions[o] = pos[o]
        if self.stop is not None and not self.stopped and self.stop():
            self.stopped = True
            raise SoughtInView()

    def result(self, skill: str, success: bool, reason: str = "", traversal_m: float = 0.0,
               sought: Iterable[str] = (), status: SkillStatus = SkillStatus.OK, **detail) -> SkillResult:
        """The :class:`SkillResult` of the call; a failure passes its ``status`` code. Seen empty:
        with a coverage, the receptacles seen in this call whose surfaces were in view enough for
        every unseen sought object (:class:`~mopor_maniskill.core.belief.BeliefConfig`
        ``seen_empty_fraction``) with no sought object on them; without one, those seen while a
        joint was open."""
        sought = set(sought)
        spec = self.ctx.spec
        cov = self.ctx.coverage
        if cov is not None:
            sizes = [spec.object(o).size for o in sought if o not in self.objects]
            looked = sorted(r for r in self.receptacles if sizes and all(
                cov.covered_fraction(r, z) >= cov.config.seen_empty_fraction for z in sizes))
        else:
            looked = sorted(self.inside_seen)
        empty = []
        for r in looked:
            rec = spec.receptacle(r)
            if not any(receptacle_contains(rec, self.positions[o]) for o in self.objects & sought):
                empty.append(r)
        if self.stopped:
            detail["stopped"] = True
        return SkillResult(skill, success, "" if success else (reason or "failed"), float(traversal_m),
                           int(self.steps), tuple(sorted(self.objects)), tuple(sorted(self.receptacles)),
                           tuple(empty), dict(detail), status)


def receptacle_contains(rec, xyz, margin_m: float = 0.05, front_m: float = 0.45) -> bool:
    """Whether a point lies on or in a receptacle (its footprint, plus the drawer travel in front)."""
    lx, ly = rec.pose.inverse_transform(float(xyz[0]), float(xyz[1]))
    w, d, h = rec.size
    return (abs(lx) <= w / 2 + margin_m and -d / 2 - front_m <= ly <= d / 2 + margin_m
            and float(xyz[2]) <= h + 0.6)


def _face_yaw(pose, face_xy) -> float | None:
    dx, dy = face_xy[0] - pose[0], face_xy[1] - pose[1]
    return None if math.hypot(dx, dy) < 1e-3 else math.atan2(dy, dx)


# ------------------------------------------------------------------------------ skills
def look(ctx: SkillContext, sought: Iterable[str] = ()) -> SkillResult:
    """Process the current view (no motion)."""
    t = ViewTracker(ctx)
    t.view()
    return t.result("look", True, sought=sought)


def navigate(ctx: SkillContext, target, face=None, sought: Iterable[str] = (), max_steps: int = 6000,
             distance_m: float | None = None, geodesics: Geodesics | None = None,
             stop: Callable[[], bool] | None = None) -> SkillResult:
    """Drive along the geodesic path to ``target`` and turn to ``face``.

    ``target``: an ``(x, y)`` point, a receptacle id (stand ``distance_m`` in front of it) or an
    object id (stand beside its receptacle within reach). ``face``: a point to look at (default:
    the target receptacle or object). ``geodesics``: plan the drive on this map instead of the
    context's (e.g. one with open doors drawn in). Metres travelled are summed from the base
    poses; a base that stops short (snagged) re-plans once from where it is. ``stop``: asked after
    every processed view; once true the drive ends where it is, a success with
    ``detail["stopped"]`` (the sought object is in view: Algorithm 1, lines 18-19).
    """
    t = ViewTracker(ctx, stop=stop)
    try:
        return _navigate(ctx, t, target, face, sought, max_steps, distance_m, geodesics)
    except SoughtInView:
        motion.hold(ctx.env, 1, on_step=t.on_step)  # the base target stops where the base is
        return t.result("navigate", True, traversal_m=t.travelled_m, sought=sought)


def _navigate(ctx, t, target, face, sought, max_steps, distance_m, geodesics) -> SkillResult:
    goal_xy, face_xy, why = _resolve_target(ctx, target, distance_m)
    if goal_xy is None:
        return t.result("navigate", False, why, sought=sought, status=SkillStatus.NAV_NO_PATH)
    if face is not None:
        face_xy = (float(face[0]), float(face[1]))
    geo = ctx.geodesics if geodesics is None else geodesics
    pose = motion.base_pose(ctx.env)
    if geodesics is None and isinstance(target, str) and target in {o.id for o in ctx.spec.objects}:
        # to an object behind an open door: round the door where there is a way (see doors_drawn_in)
        sup = support_of(ctx.env, target)
        around = doors_drawn_in(ctx, sup[0]) if sup is not None else None
        if around is not None and around.path((float(pose[0]), float(pose[1])), goal_xy).reachable:
            geo = around
    path = geo.path((float(pose[0]), float(pose[1])), goal_xy)
    if not path.reachable:
        return t.result("navigate", False, f"no path to {target!r}: {path.reason}", sought=sought,
                        status=SkillStatus.NAV_NO_PATH)
    travelled, res = 0.0, None
    for attempt in range(2):  # a base snagged on a corner or a door re-plans once from where it is
        budget = min(max_steps, int(3 * path.length_m / (motion_speed_m_step(ctx))) + 200)
        res = motion.drive_along(ctx.env, [tuple(w) for w in path.waypoints], on_step=t.on_step, max_steps=budget,
                                 clear=ctx.clearance())
        travelled += res.traversal_m
        if res.reached or attempt == 1:
            break
        pose = motion.base_pose(ctx.env)
        path = geo.path((float(pose[0]), float(pose[1])), goal_xy)
        if not path.reachable:
            break
    if face_xy is not None:
        yaw = _face_yaw(motion.base_pose(ctx.env), face_xy)
        if yaw is not None:
            motion.turn_to(ctx.env, yaw, on_step=t.on_step, kinematic=ctx.kinematic)
    t.view()
    if not res.reached:
        p = motion.base_pose(ctx.env)
        return t.result("navigate", False, f"stopped {np.linalg.norm(p[:2] - np.asarray(goal_xy)):.2f} m short of "
                        f"{target!r}", travelled, sought=sought, status=SkillStatus.NAV_SHORT,
                        path_length_m=float(path.length_m))
    return t.result("navigate", True, traversal_m=travelled, sought=sought, path_length_m=float(path.length_m))


def motion_speed_m_step(ctx: SkillContext, speed_m_s: float = 1.0) -> float:
    """Metres the base target advances per control step at ``speed_m_s``."""
    return speed_m_s / ctx.env.unwrapped.control_freq


def doors_drawn_in(ctx: SkillContext, receptacle_id: str) -> Geodesics | None:
    """Geodesics on the episode's map with the receptacle's open door panels drawn in as
    obstacles, or None when none of its doors stands open: a base driven into an open door
    pushes it shut (from outside) and the pick or place behind it then fails."""
    rec = ctx.spec.receptacle(receptacle_id)
    if not rec.articulated:
        return None
    doors = open_door_footprints(rec, ctx.env.unwrapped.receptacle_qpos(rec.id))
    return ctx.grid.with_footprints(doors).geodesics if doors else None


def navigate_round_doors(ctx: SkillContext, receptacle_id: str, distance_m: float,
                         sought: Iterable[str] = ()) -> SkillResult:
    """Drive to the stand ``distance_m`` in front of a receptacle, round its open door panels
    (:func:`doors_drawn_in`); on the plain map where the base stands inside their drawn-in swing
    (no path out on that map) or none is open. Driven through a panel, the base stops against it
    inside the swing, and the door then stalls against it or walls it in."""
    drawn = doors_drawn_in(ctx, receptacle_id)
    nav = navigate(ctx, receptacle_id, sought=sought, distance_m=distance_m, geodesics=drawn)
    if drawn is not None and nav.status is SkillStatus.NAV_NO_PATH:
        nav = navigate(ctx, receptacle_id, sought=sought, distance_m=distance_m)
    return nav


def _resolve_target(ctx: SkillContext, target, distance_m: float | None = None):
    spec = ctx.spec
    if isinstance(target, str):
        rec_ids = {r.id for r in spec.receptacles}
        obj_ids = {o.id for o in spec.objects}
        if target in rec_ids:
            rec = spec.receptacle(target)
            dist = distance_m if distance_m is not None else (0.7 if rec.articulated else 0.6)
            cands = stand_candidates(rec, None, dist, front_only=rec.articulated)
            fallback = []
            if rec.articulated:
                # when the spot in front is taken (a table before a TV stand): beside the front,
                # then closer; tried only when no preferred stand point is reachable
                face = (rec.pose.x, rec.pose.y)
                w, d = rec.size[0], rec.size[1]
                fallback = [(rec.pose.transform(sx * (w / 2 + 0.1), -d / 2 - 0.8 * dist), face) for sx in (1, -1)]
                fallback += [(rec.pose.transform(0.0, -d / 2 - x), face) for x in (0.9, 0.75, 0.6) if x < dist]
                if distance_m is not None:  # a stand to open it from: also well to the side
                    fallback += [(rec.pose.transform(sx * (w / 2 + 0.35), -d / 2 - y), face)
                                 for y in (0.5, 0.25) for sx in (1, -1)]
            reach_xy = None
            # a stand to open it from keeps the base out of the doors' swing (a snapped front
            # stand can fall inside it, and the door then stops part way against the base); not
            # while a door is open: to look in or close it, a stand beside the front may lie
            # behind the open door itself
            swing = rec if rec.articulated and distance_m is not None and \
                not any_joint_open(ctx.env, rec.id, OPEN_FRACTION) else None
        elif target in obj_ids:
            p = ctx.env.unwrapped.object_positions()[target]
            sup = support_of(ctx.env, target)
            reach_xy = (float(p[0]), float(p[1]))
            if sup is None:
                # not on furniture (e.g. dropped on the floor): stop beside it, not on it (a base
                # driven onto it shoves it along and stops short, every time)
                near = free_point_near(ctx, reach_xy)
                return (near[0] if near is not None else reach_xy), reach_xy, ""
            # the stand rule the oracle's StandPointMetric plans with; the nearest one is taken below
            cands = [(s, reach_xy) for s in reach_stand_points(ctx.geodesics, spec.receptacle(sup[0]), reach_xy)]
            fallback = []
            swing = None
        else:
            return None, None, f"unknown navigation target {target!r} (not a receptacle or object id)"
        pose = motion.base_pose(ctx.env)
        best = None
        # when no candidate stands clear of the swing, the first reachable one is taken
        for clear in ((True, False) if swing is not None else (False,)):
            for group in (cands, *([c] for c in fallback)):
                best_len = math.inf
                for stand, face in group:
                    app = ctx.geodesics.approach(stand, max_snap_m=0.4)
                    if not app.ok:
                        continue
                    if reach_xy is not None and math.hypot(app.xy[0] - reach_xy[0], app.xy[1] - reach_xy[1]) > REACH_M - 0.1:
                        continue
                    if clear and not (clear_of_swing(swing, app.xy) and _near_point(swing, app.xy)):
                        continue
                    d = ctx.geodesics.distance((float(pose[0]), float(pose[1])), app.xy)
                    if math.isfinite(d) and d < best_len:
                        best, best_len = (app.xy, face), d
                if best is not None:
                    break
            if best is not None:
                break
        if best is None and reach_xy is not None:
            best = free_point_near(ctx, reach_xy)
        if best is None:
            return None, None, f"no reachable stand point for {target!r}"
        return best[0], best[1], ""
    xy = tuple(float(v) for v in np.asarray(target, dtype=float).reshape(-1)[:2])
    return xy, None, ""


def free_point_near(ctx: SkillContext, xy, min_m: float = 0.35):
    """Fallback stand point: the reachable free cell nearest to ``xy`` (at least ``min_m`` away)."""
    g = ctx.grid
    rows, cols = np.nonzero(ctx.geodesics.labels == ctx.geodesics.main_component)
    if len(rows) == 0:
        return None
    pts = g.cell_to_world(np.stack([rows, cols], axis=1))
    d = np.hypot(pts[:, 0] - xy[0], pts[:, 1] - xy[1])
    ok = (d >= min_m) & (d <= REACH_M - 0.15)
    if not ok.any():
        return None
    k = np.flatnonzero(ok)[np.argmin(d[ok])]
    return (float(pts[k, 0]), float(pts[k, 1])), (float(xy[0]), float(xy[1]))


def _drive_joints(ctx: SkillContext, t: ViewTracker, rid: str, names: Sequence[str], fraction: float,
                  max_steps: int = 150) -> tuple[bool, np.ndarray]:
    """Set the drive targets and step until the joints stop moving. Success: every joint past
    ``OPEN_FRACTION`` of its travel (opening) or within ``1 - OPEN_FRACTION`` of closed (closing);
    the joint drives stop short of their targets (contact and friction), hence the band."""
    u = ctx.env.unwrapped
    rec = ctx.spec.receptacle(rid)
    idx = [next(i for i, j in enumerate(rec.joints) if j.name == n) for n in names]
    for n in names:
        u.set_receptacle_open(rid, fraction, joint=n)
    lo = np.array([rec.joint(n).lower for n in names])
    span = np.array([rec.joint(n).upper - rec.joint(n).lower for n in names])
    target = motion.base_pose(ctx.env)
    prev = u.receptacle_qpos(rid)[idx]
    still = 0
    for k in range(max_steps):
        obs = motion.step_base(ctx.env, target)
        t.on_step(obs)
        q = u.receptacle_qpos(rid)[idx]
        still = still + 1 if np.all(np.abs(q - prev) <= 2e-3 * span) else 0
        prev = q
        if k >= 10 and still >= 3:
            break
    frac = (prev - lo) / span
    ok = bool(np.all(frac >= OPEN_FRACTION)) if fraction > 0.5 else bool(np.all(frac <= 1 - OPEN_FRACTION))
    return ok, frac


def _joint_names(ctx: SkillContext, rid: str, joint):
    rec = ctx.spec.receptacle(rid)
    if not rec.articulated:
        return None, f"receptacle {rid} is not articulated"
    if joint is None:
        return [j.name for j in rec.joints], ""
    names = [joint] if isinstance(joint, str) else list(joint)
    bad = [n for n in names if n not in {j.name for j in rec.joints}]
    if bad:
        return None, f"receptacle {rid} has no joint {bad}"
    return names, ""


def _near_receptacle(ctx: SkillContext, rid: str) -> bool:
    p = motion.base_pose(ctx.env)
    return _near_point(ctx.spec.receptacle(rid), (float(p[0]), float(p[1])))


def _near_point(rec, xy) -> bool:
    """Whether ``xy`` is within reach of the receptacle's box (the open/close skills' rule)."""
    lx, ly = rec.pose.inverse_transform(float(xy[0]), float(xy[1]))
    dx = max(0.0, abs(lx) - rec.size[0] / 2)
    dy = max(0.0, abs(ly) - rec.size[1] / 2)
    return math.hypot(dx, dy) <= REACH_M


def _turn_away_from(ctx: SkillContext, t: ViewTracker, rid: str) -> None:
    """Turn the base in place to face away from receptacle ``rid``'s centre."""
    cx, cy = ctx.spec.receptacle(rid).pose.transform(0.0, 0.0)
    p = motion.base_pose(ctx.env)
    motion.turn_to(ctx.env, math.atan2(float(p[1]) - cy, float(p[0]) - cx), on_step=t.on_step,
                   kinematic=ctx.kinematic)


def open_receptacle(ctx: SkillContext, rid: str, joint=None, sought: Iterable[str] = ()) -> SkillResult:
    """Drive a receptacle's joints (all, or ``joint``: a name or names) to their open limit."""
    return _open_close(ctx, rid, joint, 1.0, "open", sought)


def close_receptacle(ctx: SkillContext, rid: str, joint=None, sought: Iterable[str] = ()) -> SkillResult:
    """Drive a receptacle's joints (all, or ``joint``) back to closed."""
    return _open_close(ctx, rid, joint, 0.0, "close", sought)


def _open_close(ctx, rid, joint, fraction, skill, sought):
    t = ViewTracker(ctx)
    names, why = _joint_names(ctx, rid, joint)
    if names is None:
        return t.result(skill, False, why, sought=sought, status=SkillStatus.NOT_ARTICULATED)
    if not _near_receptacle(ctx, rid):
        return t.result(skill, False, f"{rid} is out of reach ({REACH_M} m)", sought=sought,
                        status=SkillStatus.OUT_OF_REACH)
    if ctx.env.unwrapped.held_object is not None:
        # the carried object rides 0.35 m in front of the base at 0.9 m, the height of a cabinet's
        # top: facing the receptacle, it is in the swing of its doors (they stall against it)
        _turn_away_from(ctx, t, rid)
    ok, frac = _drive_joints(ctx, t, rid, names, fraction)
    t.view()
    if not ok:
        return t.result(skill, False, f"joints {names} of {rid} stopped at {np.round(frac, 2).tolist()} of "
                        f"their travel ({skill})", sought=sought, status=SkillStatus.JOINT_STALLED)
    return t.result(skill, True, sought=sought, joints=tuple(names), open_fraction=tuple(float(f) for f in frac))


def pick(ctx: SkillContext, object_id: str, settle_steps: int = 3) -> SkillResult:
    """Magic grasp of ``object_id``: it must be within reach and its container open."""
    t = ViewTracker(ctx)
    u = ctx.env.unwrapped
    if object_id not in {o.id for o in ctx.spec.objects}:
        return t.result("pick", False, f"unknown object {object_id!r}", status=SkillStatus.UNKNOWN_OBJECT)
    if u.held_object is not None:
        return t.result("pick", False, f"already holding {u.held_object}", status=SkillStatus.HOLDING_OTHER)
    # a closed container is named first: it is what the caller has to fix, wherever it stands
    sup = support_of(ctx.env, object_id)
    if sup is not None and not is_enclosure_open(ctx.env, *sup):
        return t.result("pick", False, f"{object_id} is inside closed {sup[0]} ({sup[1]})",
                        status=SkillStatus.INSIDE_CLOSED)
    p = u.object_positions()[object_id]
    base = motion.base_pose(ctx.env)
    d = math.hypot(p[0] - base[0], p[1] - base[1])
    if d > REACH_M:
        return t.result("pick", False, f"{object_id} is {d:.2f} m away (reach {REACH_M} m)",
                        status=SkillStatus.OUT_OF_REACH)
    u.attach(object_id)
    motion.hold(ctx.env, settle_steps, on_step=t.on_step)
    return t.result("pick", True, support=sup)


def place(ctx: SkillContext, object_id: str, position, yaw: float = 0.0, tolerance_m: float = 0.05,
          settle_steps: int = 25, still_steps: int = 15) -> SkillResult:
    """Release the held ``object_id`` just above ``position`` (box centre); it must settle within
    ``tolerance_m`` of it and then stay put. A target another object occupies fails (nothing is
    released, the view of the occupant is processed): see
    :func:`~mopor_maniskill.skills.scene.occupant_at`."""
    t = ViewTracker(ctx)
    u = ctx.env.unwrapped
    if u.held_object != object_id:
        return t.result("place", False, f"not holding {object_id} (holding {u.held_object})",
                        status=SkillStatus.HOLDING_OTHER)
    target = np.asarray(position, dtype=float).reshape(3)
    base = motion.base_pose(ctx.env)
    d = math.hypot(target[0] - base[0], target[1] - base[1])
    if d > REACH_M:
        return t.result("place", False, f"target is {d:.2f} m away (reach {REACH_M} m)",
                        status=SkillStatus.OUT_OF_REACH)
    sup = support_of(ctx.env, object_id, position=target)
    if sup is not None and not is_enclosure_open(ctx.env, *sup):
        return t.result("place", False, f"target is inside closed {sup[0]} ({sup[1]})",
                        status=SkillStatus.INSIDE_CLOSED)
    blocker = occupant_at(ctx.env, object_id, target, yaw)
    if blocker is not None:
        # look at what is in the way before anything else moves (a door shut after the failed
        # place would hide an occupant that was behind it, and the same carry would be retried)
        t.view()
        return t.result("place", False, f"target is occupied by {blocker}", status=SkillStatus.TARGET_OCCUPIED,
                        occupant=blocker, at=tuple(float(v) for v in target))
    u.detach(tuple(float(v) for v in target + np.array([0, 0, 0.005])), float(yaw))
    motion.hold(ctx.env, settle_steps, on_step=t.on_step)
    p1 = u.object_positions()[object_id]
    motion.hold(ctx.env, still_steps, on_step=t.on_step)
    p2 = u.object_positions()[object_id]
    err = float(np.linalg.norm(p2 - target))
    drift = float(np.linalg.norm(p2 - p1))
    t.view()
    if err > tolerance_m:
        return t.result("place", False, f"{object_id} settled {err * 100:.1f} cm from the target",
                        status=SkillStatus.PLACE_OFF_TARGET, error_m=err)
    if drift > 0.01:
        return t.result("place", False, f"{object_id} still moving ({drift * 100:.1f} cm)",
                        status=SkillStatus.PLACE_OFF_TARGET, error_m=err)
    return t.result("place", True, error_m=err, support=sup)

