"""Simulator-side geometry the skills need: boxes, supports, joint states, stand points.

These read the env (``env.unwrapped``: scene builder, receptacle links, joint positions); they
are the skill layer's ground truth, used by the scripted tidy and by gt-mode perception.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from mopor_maniskill.core.agent_model import AGENT_RADIUS_M, BASE_TOP_M, REACH_M
from mopor_maniskill.core.boxes import Box3D, BoxArray, boxes_overlap_matrix, points_in_footprints
from mopor_maniskill.core.episode import EpisodeSpec, Pose2D, ReceptacleSpec
from mopor_maniskill.core.furniture import build_furniture
from mopor_maniskill.core.navgrid import Footprint
from mopor_maniskill.core.receptacle_catalog import receptacle_category
from mopor_maniskill.core.stand_points import (  # the stand rule is agent geometry; kept importable here
    StandPointMetric,
    reach_is_clear,
    reach_stand_points,
    stand_candidates,
)

__all__ = [
    "HOLD_FORWARD_M",
    "OPEN_FRACTION",
    "REACH_M",
    "StandPointMetric",
    "any_joint_open",
    "clear_of_swing",
    "enclosure_joints",
    "gt_boxes",
    "is_enclosure_open",
    "movable_clearance",
    "object_box",
    "object_yaw",
    "occupant_at",
    "occupant_of",
    "open_door_clearance",
    "open_door_footprints",
    "open_stand_distance",
    "reach_is_clear",
    "reach_stand_points",
    "stand_candidates",
    "support_of",
    "swept_parts",
    "swing_clearance",
]

OPEN_FRACTION = 0.7
"""A joint counts as open at this fraction of its travel (and closed within ``1 - OPEN_FRACTION``
of its lower limit). The env's joint drives settle 5-20% short of their targets."""
HOLD_FORWARD_M = 0.35
"""The carried object rides this far in front of the base centre (the URDF's hold_link)."""


def open_stand_distance(rec: ReceptacleSpec, holding: bool = False, clearance_m: float = 0.3) -> float:
    """How far in front of a receptacle to stand while its doors swing or drawers slide out, so
    the moving part clears the base (and the carried object when ``holding``)."""
    doors = [j for j in rec.joints if j.kind == "revolute"]
    reach = max([rec.size[0] / max(len(doors), 1)] if doors else [0.0])
    reach = max([reach] + [j.upper for j in rec.joints if j.kind == "prismatic"])
    return max(0.7, reach + clearance_m + (HOLD_FORWARD_M if holding else 0.0))


SWING_MARGIN_M = 0.05
"""Clearance kept between the base's footprint and a door's (or drawer's) swept region."""


@functools.lru_cache(maxsize=256)
def swept_parts(category: str, size: tuple[float, float, float]):
    """Per joint of a receptacle model: ('revolute', hinge xy, radius, closed-direction angle,
    turn sign, angle swept to the open fraction) or ('prismatic', x0, x1, front y, travel), in
    the receptacle's local frame (front faces -y)."""
    cat = receptacle_category(category)
    model = build_furniture(cat.kind, size, **cat.params)
    out = []
    for j in model.joints:
        parts = model.links[j.child]
        corners = [(p.center[0] + sx * p.half[0], p.center[1] + sy * p.half[1])
                   for p in parts for sx in (-1, 1) for sy in (-1, 1)]
        need = j.lower + min(1.0, OPEN_FRACTION + 0.1) * (j.upper - j.lower)
        if j.kind == "revolute":
            hx, hy = j.origin[0], j.origin[1]
            radius = max(math.hypot(x - hx, y - hy) for x, y in corners)
            door = parts[0]
            phi0 = math.atan2(door.center[1] - hy, door.center[0] - hx)
            # opening swings the free edge out of the front (toward -y)
            sign = -1.0 if math.cos(phi0) > 0 else 1.0
            out.append(("revolute", (hx, hy), radius, phi0, sign, need))
        else:
            xs = [x for x, _ in corners]
            front = min(y for _, y in corners)
            out.append(("prismatic", min(xs), max(xs), front, need))
    return tuple(out)


def _point_segment(px, py, ax, ay, bx, by) -> float:
    vx, vy = bx - ax, by - ay
    t = max(0.0, min(1.0, ((px - ax) * vx + (py - ay) * vy) / max(vx * vx + vy * vy, 1e-12)))
    return math.hypot(px - ax - t * vx, py - ay - t * vy)


def swing_clearance(rec: ReceptacleSpec, xy) -> float:
    """Distance (m) from the world point ``xy`` to the region the receptacle's doors sweep (and its
    drawers slide through) on their way to :data:`OPEN_FRACTION` of their travel and a little
    beyond; ``inf`` for a receptacle without joints. A base centre closer than its radius to this
    region stops a door part way."""
    if not rec.articulated:
        return math.inf
    px, py = rec.pose.inverse_transform(float(xy[0]), float(xy[1]))
    best = math.inf
    for part in swept_parts(rec.category, tuple(float(v) for v in rec.size)):
        if part[0] == "revolute":
            _, (hx, hy), r, phi0, sign, need = part
            dx, dy = px - hx, py - hy
            turned = (sign * (math.atan2(dy, dx) - phi0)) % (2 * math.pi)
            if turned <= need:
                d = max(0.0, math.hypot(dx, dy) - r)
            else:
                ends = [(hx + r * math.cos(phi0 + sign * a), hy + r * math.sin(phi0 + sign * a)) for a in (0.0, need)]
                d = min(_point_segment(px, py, hx, hy, ex, ey) for ex, ey in ends)
        else:
            _, x0, x1, front, travel = part
            ddx = max(x0 - px, 0.0, px - x1)
            ddy = max(front - travel - py, 0.0, py - front)
            d = math.hypot(ddx, ddy)
        best = min(best, d)
    return best


def movable_clearance(env, margin_m: float = 0.05, open_min_fraction: float = 0.02):
    """A test ``clear(xy) -> bool``: whether a base centred at ``xy`` stays ``margin_m`` clear of
    every movable thing in the scene as it stands now, for kinematic navigation (the map the
    drive was planned on holds walls and furniture carcasses, not these). Movable things: each
    receptacle whose joints are not all closed (a door's whole disc around its hinge, a
    drawer's whole travel: conservative, near an open receptacle the base is driven under
    physics) and each object, not the held one, whose bottom lies below the base's top and
    whose centre is not over a receptacle's footprint (there the carcass, which is on the map,
    stands between it and the base)."""
    u = env.unwrapped
    spec = u.episode_spec
    reach = AGENT_RADIUS_M + margin_m
    discs, rects = [], []  # (x, y, r) world; (receptacle pose, x0, x1, y0, y1) local
    for rec in spec.receptacles:
        if not rec.articulated:
            continue
        q = u.receptacle_qpos(rec.id)
        if all(float(q[i]) <= j.lower + open_min_fraction * (j.upper - j.lower) for i, j in enumerate(rec.joints)):
            continue
        for part, j in zip(swept_parts(rec.category, tuple(float(v) for v in rec.size)), rec.joints):
            if part[0] == "revolute":
                _, (hx, hy), r, *_ = part
                wx, wy = rec.pose.transform(hx, hy)
                discs.append((wx, wy, r + reach))
            else:
                _, x0, x1, front, _need = part
                rects.append((rec.pose, x0 - reach, x1 + reach, front - j.upper - reach, front + reach))
    held = u.held_object
    for oid, p in u.object_positions().items():
        size = spec.object(oid).size
        if oid != held and float(p[2]) - size[2] / 2 < BASE_TOP_M and not _over_receptacle(spec, p):
            discs.append((float(p[0]), float(p[1]), math.hypot(size[0], size[1]) / 2 + reach))
    disc_arr = np.asarray(discs, dtype=float).reshape(-1, 3)

    def clear(xy) -> bool:
        x, y = float(xy[0]), float(xy[1])
        if len(disc_arr) and bool(((disc_arr[:, 0] - x) ** 2 + (disc_arr[:, 1] - y) ** 2 < disc_arr[:, 2] ** 2).any()):
            return False
        for pose, x0, x1, y0, y1 in rects:
            lx, ly = pose.inverse_transform(x, y)
            if x0 <= lx <= x1 and y0 <= ly <= y1:
                return False
        return True

    return clear


def _over_receptacle(spec: EpisodeSpec, p) -> bool:
    for rec in spec.receptacles:
        lx, ly = rec.pose.inverse_transform(float(p[0]), float(p[1]))
        if abs(lx) <= rec.size[0] / 2 and abs(ly) <= rec.size[1] / 2:
            return True
    return False


def open_door_clearance(rec: ReceptacleSpec, xy, qpos) -> float:
    """Distance (m) from the world point ``xy`` to the receptacle's door panels where they stand
    now (``qpos``: its joint positions, in ``rec.joints`` order); ``inf`` without doors. Unlike
    :func:`swing_clearance` this is the doors' present place, e.g. to stand beside an open door
    without being behind it."""
    px, py = rec.pose.inverse_transform(float(xy[0]), float(xy[1]))
    parts = swept_parts(rec.category, tuple(float(v) for v in rec.size))
    best = math.inf
    for part, q in zip(parts, qpos):
        if part[0] != "revolute":
            continue
        _, (hx, hy), r, phi0, sign, _need = part
        a = phi0 + sign * float(q)
        best = min(best, _point_segment(px, py, hx, hy, hx + r * math.cos(a), hy + r * math.sin(a)))
    return best


DOOR_PANEL_DEPTH_M = 0.06
"""Thickness given to an open door panel drawn into a navigation map (the panels are 4 cm)."""


def open_door_footprints(rec: ReceptacleSpec, qpos, min_fraction: float = 0.2) -> list[Footprint]:
    """The receptacle's door panels that stand open (past ``min_fraction`` of their travel) at
    joint positions ``qpos`` (``rec.joints`` order), as floor obstacles
    (:class:`~mopor_maniskill.core.navgrid.Footprint`, world frame) for a map to plan a drive
    with: a base driven into an open door pushes it (shut, from the outside)."""
    out = []
    parts = swept_parts(rec.category, tuple(float(v) for v in rec.size))
    for part, q, j in zip(parts, qpos, rec.joints):
        if part[0] != "revolute" or float(q) < j.lower + min_fraction * (j.upper - j.lower):
            continue
        _, (hx, hy), r, phi0, sign, _need = part
        a = phi0 + sign * float(q)
        mx, my = rec.pose.transform(hx + 0.5 * r * math.cos(a), hy + 0.5 * r * math.sin(a))
        out.append(Footprint(Pose2D(mx, my, rec.pose.yaw + a), r, DOOR_PANEL_DEPTH_M))
    return out


def clear_of_swing(rec: ReceptacleSpec, xy) -> bool:
    """Whether a base centred at ``xy`` stays out of the receptacle's door swing and drawer travel."""
    return swing_clearance(rec, xy) >= AGENT_RADIUS_M + SWING_MARGIN_M


def object_yaw(env, object_id: str) -> float:
    q = np.asarray(env.unwrapped.scene_builder.objects[object_id]._objs[0].pose.q, dtype=float)  # wxyz
    return float(2.0 * math.atan2(q[3], q[0]))


def object_box(env, object_id: str, position=None) -> Box3D:
    u = env.unwrapped
    p = u.object_positions()[object_id] if position is None else position
    return Box3D(tuple(float(v) for v in p), tuple(u.episode_spec.object(object_id).size), object_yaw(env, object_id))


PLACE_PENETRATION_M = 0.03
"""How far a released object may interpenetrate another one: more is an occupied spot, not a
graze (goal footprints keep 3 cm gaps, so a perceived goal a few cm off does not trip it)."""


def occupant_at(env, object_id: str, position, yaw: float,
                tol_m: float = PLACE_PENETRATION_M) -> str | None:
    """The other object (not the held one) occupying the spot where ``object_id`` would be
    released at ``position``/``yaw`` (simulator boxes, see :func:`occupant_of`), or None.
    Releasing an object into another one would let the physics shove the occupant aside, a swap
    solved without a buffer that no robot could do, or tip the released object over."""
    u = env.unwrapped
    others = {o: object_box(env, o) for o in u.object_positions() if o not in (object_id, u.held_object)}
    size = tuple(u.episode_spec.object(object_id).size)
    box = Box3D(tuple(float(v) for v in np.asarray(position, dtype=float).reshape(3)), size, float(yaw))
    return occupant_of(box, others, tol_m)


def occupant_of(box: Box3D, others: dict[str, Box3D], tol_m: float = PLACE_PENETRATION_M) -> str | None:
    """The first of ``others`` that occupies ``box``: the two overlap in height and either
    interpenetrate by more than ``tol_m`` or one's centre lies in the other's footprint (a thin
    marker under a cereal box never penetrates 3 cm, yet topples it)."""
    if not others:
        return None
    ids = list(others)
    mine, theirs = BoxArray.from_boxes([box]), BoxArray.from_boxes([others[o] for o in ids])
    deep = boxes_overlap_matrix(mine, theirs, tol_m=tol_m)[0]
    touch = boxes_overlap_matrix(mine, theirs, tol_m=1e-3)[0]
    centred = points_in_footprints(theirs.center[:, :2], mine)[:, 0] | \
        points_in_footprints(mine.center[:, :2], theirs)[0]
    return next((o for o, d, t, c in zip(ids, deep, touch, centred) if d or (t and c)), None)


def gt_boxes(env) -> dict[str, Box3D]:
    """Simulator boxes of every object (now) and receptacle (closed carcass), by id."""
    u = env.unwrapped
    spec = u.episode_spec
    pos = u.object_positions()
    out = {oid: Box3D(tuple(float(v) for v in p), tuple(spec.object(oid).size), object_yaw(env, oid))
           for oid, p in pos.items()}
    for r in spec.receptacles:
        out[r.id] = Box3D((r.pose.x, r.pose.y, r.size[2] / 2), tuple(r.size), r.pose.yaw)
    return out


def _surface_T(env, rec: ReceptacleSpec, link: str) -> np.ndarray:
    ent = env.unwrapped.scene_builder.receptacles[rec.id]
    if rec.articulated and link != "body":
        return ent.links_map[link].pose.to_transformation_matrix()[0].cpu().numpy()
    c, s = math.cos(rec.pose.yaw), math.sin(rec.pose.yaw)
    return np.array([[c, -s, 0, rec.pose.x], [s, c, 0, rec.pose.y], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def support_of(env, object_id: str, position=None, margin_m: float = 0.03,
               z_tol_m: float = 0.04) -> tuple[str, str] | None:
    """(receptacle id, surface id) the object rests on now (or would rest on at ``position``)."""
    u = env.unwrapped
    spec = u.episode_spec
    p = np.asarray(u.object_positions()[object_id] if position is None else position, dtype=float)
    half_z = spec.object(object_id).size[2] / 2
    best, best_dz = None, z_tol_m
    for rec in spec.receptacles:
        if math.hypot(p[0] - rec.pose.x, p[1] - rec.pose.y) > math.hypot(*rec.size[:2]) + 0.6:
            continue
        for s in rec.surfaces:
            local = np.linalg.inv(_surface_T(env, rec, s.link)) @ np.array([p[0], p[1], p[2], 1.0])
            if abs(local[0] - s.cx) <= s.hx + margin_m and abs(local[1] - s.cy) <= s.hy + margin_m:
                dz = abs((local[2] - half_z) - s.z)  # object bottom vs resting plane, link frame
                if dz <= best_dz:
                    best, best_dz = (rec.id, s.id), dz
    return best


def enclosure_joints(spec: EpisodeSpec, receptacle_id: str, surface_id: str) -> tuple[str, ...]:
    """Joints that must be open to reach a surface: every door of a cabinet, or one drawer."""
    rec = spec.receptacle(receptacle_id)
    s = rec.surface(surface_id)
    if not s.enclosed or s.joint is None:
        return ()
    if rec.joint(s.joint).kind == "revolute":
        return tuple(j.name for j in rec.joints if j.kind == "revolute")
    return (s.joint,)


def is_enclosure_open(env, receptacle_id: str, surface_id: str, qpos=None) -> bool:
    """Whether every joint that must be open to reach the surface is (``qpos``: the receptacle's
    joint positions now, when the caller has read them already)."""
    u = env.unwrapped
    rec = u.episode_spec.receptacle(receptacle_id)
    names = enclosure_joints(u.episode_spec, receptacle_id, surface_id)
    if not names:
        return True
    q = u.receptacle_qpos(receptacle_id) if qpos is None else qpos
    idx = {j.name: i for i, j in enumerate(rec.joints)}
    return all(q[idx[n]] >= rec.joint(n).lower + OPEN_FRACTION * (rec.joint(n).upper - rec.joint(n).lower)
               for n in names)


def any_joint_open(env, receptacle_id: str, fraction: float = 0.5) -> bool:
    rec = env.unwrapped.episode_spec.receptacle(receptacle_id)
    if not rec.articulated:
        return True
    q = env.unwrapped.receptacle_qpos(receptacle_id)
    return any(q[i] >= j.lower + fraction * (j.upper - j.lower) for i, j in enumerate(rec.joints))


