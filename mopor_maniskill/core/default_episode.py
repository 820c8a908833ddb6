"""A seeded default episode: an apartment with objects on receptacles, some of them shuffled.

This drives the env when no benchmark episode is given (``gym.make("MoPOR-Rearrange-v1")``).
Goal placements follow the catalog's tidy priors, shuffled objects its misplaced priors. The
benchmark generator (``mopor_maniskill.benchmark``) builds on the same pieces and additionally
constructs swaps / blocked goals on purpose and verifies visibility by rendering.
"""

from __future__ import annotations

import math

import numpy as np

from .agent_model import CAMERA_HEIGHT_M
from .episode import EpisodeSpec, EpisodeTags, ObjectSpec, Placement, Pose2D, ReceptacleSpec
from .layout import LayoutConfig, furnish, generate_layout
from .object_catalog import OBJECT_CATEGORIES, ObjectCategory
from .placement import SurfaceOccupancy, SurfaceSlot, footprint_rect, sample_placement

__all__ = ["collision_tags", "default_episode", "find_start_pose", "fov_visible", "slots_for_place"]

AGENT_RADIUS_M = 0.25
CAMERA_HFOV_RAD = math.radians(90)


def slots_for_place(place: str, receptacles: tuple[ReceptacleSpec, ...], rooms: dict[str, str],
                    enclosed: bool | None = None) -> list[SurfaceSlot]:
    """Surfaces of receptacles matching ``"room_type|receptacle_category"``.

    ``rooms`` maps room id -> room type. ``enclosed`` filters surfaces (None = any).
    """
    room_type, _, cat = place.partition("|")
    out = []
    for r in receptacles:
        if r.category == cat and rooms[r.room] == room_type:
            for s in r.surfaces:
                if not s.enclosed and s.z > CAMERA_HEIGHT_M - 0.15:
                    continue  # an open top above eye level: nothing on it could be seen
                if enclosed is None or s.enclosed == enclosed:
                    out.append(SurfaceSlot(r, s))
    return out


def _weighted_choice(rng, items, weights):
    w = np.asarray(weights, dtype=float)
    return items[int(rng.choice(len(items), p=w / w.sum()))]


def _place_from(prior, size, receptacles, rooms, occupancy, rng, exclude_receptacle=None):
    places = [p for p, _ in prior]
    weights = [w for _, w in prior]
    order = list(range(len(places)))
    # try places in weighted random order
    while order:
        k = _weighted_choice(rng, order, [weights[i] for i in order])
        order.remove(k)
        slots = [s for s in slots_for_place(places[k], receptacles, rooms) if s.receptacle.id != exclude_receptacle]
        rng.shuffle(slots)
        for slot in slots:
            pl = sample_placement(slot, size, occupancy, rng)
            if pl is not None:
                return slot, pl
    return None


def find_start_pose(spec_rooms, receptacles, rng, room_id: str | None = None, clearance: float = 0.5) -> Pose2D:
    """A random agent pose on free floor (``clearance`` from walls and furniture)."""
    rooms = [r for r in spec_rooms if room_id is None or r.id == room_id]
    rects = []
    for r in receptacles:
        c, s = abs(math.cos(r.pose.yaw)), abs(math.sin(r.pose.yaw))
        ex, ey = (c * r.size[0] + s * r.size[1]) / 2, (s * r.size[0] + c * r.size[1]) / 2
        rects.append((r.pose.x - ex, r.pose.y - ey, r.pose.x + ex, r.pose.y + ey))
    for _ in range(500):
        room = rooms[int(rng.integers(len(rooms)))]
        x = float(rng.uniform(room.x0 + clearance, room.x1 - clearance))
        y = float(rng.uniform(room.y0 + clearance, room.y1 - clearance))
        if all(x < a - clearance or x > c + clearance or y < b - clearance or y > d + clearance
               for a, b, c, d in rects):
            yaw = math.atan2(room.center[1] - y, room.center[0] - x)
            return Pose2D(round(x, 3), round(y, 3), round(yaw, 4))
    raise ValueError("no free start pose found in the layout")


def fov_visible(agent: Pose2D, point: tuple[float, float, float], same_room: bool,
                hfov: float = CAMERA_HFOV_RAD, max_range_m: float = 8.0) -> bool:
    """Coarse geometric visibility: same room, inside the horizontal FOV and range.

    The benchmark generator replaces this with a rendered check; here it only labels the
    default episode's objects.
    """
    if not same_room:
        return False
    dx, dy = point[0] - agent.x, point[1] - agent.y
    dist = math.hypot(dx, dy)
    if dist > max_range_m or dist < 0.3:
        return False
    ang = (math.atan2(dy, dx) - agent.yaw + math.pi) % (2 * math.pi) - math.pi
    return abs(ang) <= hfov / 2 * 0.9


def collision_tags(objects: tuple[ObjectSpec, ...]) -> tuple[int, int]:
    """(n_swap_pairs, n_blocked) from footprint overlaps between current and goal placements.

    Object i is *blocked* by j when j's current footprint overlaps i's goal footprint on the
    same surface; a *swap* is i blocked by j and j blocked by i. Blocked counts objects that are
    blocked but not part of a swap.
    """
    def rect(p: Placement, o: ObjectSpec):
        return footprint_rect(p.position[0], p.position[1], p.yaw, o.size)

    def hit(a, b):
        return not (a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1])

    blocked_by: dict[str, set[str]] = {o.id: set() for o in objects}
    for i in objects:
        if not i.misplaced:
            continue
        gi = rect(i.goal, i)
        for j in objects:
            if j.id == i.id:
                continue
            same = (j.current.receptacle_id, j.current.surface_id) == (i.goal.receptacle_id, i.goal.surface_id)
            if same and hit(gi, rect(j.current, j)):
                blocked_by[i.id].add(j.id)
    swaps = {frozenset((a, b)) for a, bs in blocked_by.items() for b in bs if a in blocked_by.get(b, ())}
    in_swap = {x for s in swaps for x in s}
    n_blocked = sum(1 for a, bs in blocked_by.items() if bs and a not in in_swap)
    return len(swaps), n_blocked


def default_episode(seed: int = 0, n_rooms: int = 4, n_objects: int = 12, n_misplaced: int | None = None,
                    episode_id: str | None = None) -> EpisodeSpec:
    """A reproducible episode for the env's default: tidy goal state, some objects shuffled."""
    rng = np.random.default_rng(seed)
    cfg = LayoutConfig(n_rooms=n_rooms)
    layout = generate_layout(seed, cfg)
    receptacles = furnish(layout, seed, cfg)
    rooms = {r.id: r.type for r in layout.rooms}
    n_misplaced = n_objects // 2 if n_misplaced is None else n_misplaced
    names = sorted(OBJECT_CATEGORIES)
    goal_occ = SurfaceOccupancy()
    goals: list[tuple[ObjectCategory, tuple, Placement, object]] = []
    order = rng.permutation(len(names))
    for idx in order:
        if len(goals) >= n_objects:
            break
        cat = OBJECT_CATEGORIES[names[int(idx)]]
        size = tuple(round(float(v), 3) for v in rng.uniform(cat.size_min, cat.size_max))
        got = _place_from(cat.tidy, size, receptacles, rooms, goal_occ, rng)
        if got is None:
            continue
        slot, pl = got
        goal_occ.add(slot.key, len(goals), footprint_rect(pl.position[0], pl.position[1], pl.yaw, size))
        goals.append((cat, size, pl, slot))
    if len(goals) < n_objects:
        raise ValueError(f"only {len(goals)} of {n_objects} objects fit in the apartment (seed {seed})")
    # current state: everything at its goal, then move n_misplaced objects to misplaced places
    cur_occ = SurfaceOccupancy()
    for k, (cat, size, pl, slot) in enumerate(goals):
        cur_occ.add(slot.key, k, footprint_rect(pl.position[0], pl.position[1], pl.yaw, size))
    current = [pl for _, _, pl, _ in goals]
    moved = rng.choice(len(goals), size=min(n_misplaced, len(goals)), replace=False)
    for k in sorted(int(m) for m in moved):
        cat, size, pl, slot = goals[k]
        cur_occ.remove(slot.key, k)
        got = _place_from(cat.misplaced, size, receptacles, rooms, cur_occ, rng, exclude_receptacle=pl.receptacle_id)
        if got is None:
            cur_occ.add(slot.key, k, footprint_rect(pl.position[0], pl.position[1], pl.yaw, size))
            continue
        nslot, npl = got
        cur_occ.add(nslot.key, k, footprint_rect(npl.position[0], npl.position[1], npl.yaw, size))
        current[k] = npl
    start = find_start_pose(layout.rooms, receptacles, rng)
    start_room = layout.room_at(start.x, start.y)
    objects = []
    rec_by_id = {r.id: r for r in receptacles}
    counts: dict[str, int] = {}
    for (cat, size, goal, _), cur in zip(goals, current):
        k = counts.get(cat.name, 0)
        counts[cat.name] = k + 1
        rec = rec_by_id[cur.receptacle_id]
        enclosed = rec.surface(cur.surface_id).enclosed
        if enclosed:
            obs = "fo"
        else:
            obs = "visible" if fov_visible(start, cur.position, start_room is not None and rec.room == start_room.id) else "po"
        objects.append(ObjectSpec(f"{cat.name}_{k}", cat.name, size, cat.mass_kg, goal, cur, obs, enclosed))
    objects_t = tuple(objects)
    n_swap, n_blocked = collision_tags(objects_t)
    tags = EpisodeTags(len(objects_t), sum(o.observability == "visible" for o in objects_t),
                       sum(o.observability == "po" for o in objects_t),
                       sum(o.observability == "fo" for o in objects_t), n_swap, n_blocked)
    return EpisodeSpec(
        episode_id=episode_id or f"default-{seed:05d}", split="default", seed=int(seed), layout=layout,
        receptacles=receptacles, objects=objects_t, agent_start=start, tags=tags,
        generator={"name": "default_episode", "visibility": "geometric-fov"})
