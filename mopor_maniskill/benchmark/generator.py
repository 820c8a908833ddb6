"""MoPOR episode generator: verified partial observability, swaps and blocked goals.

For a split (:mod:`.splits`) and a seed the generator builds an apartment, a tidy goal state
(catalog ``tidy`` priors) and an untidy current state in which *every* object is misplaced
(``misplaced`` priors): exactly ``n_swap_pairs`` pairs sit on each other's goals, exactly
``n_blocked`` objects find their goal occupied by another misplaced object, and exactly
``n_visible`` / ``n_po`` / ``n_fo`` objects are visible in the agent's first view / out of view /
inside closed articulated receptacles. Visibility is decided by the two-sided geometric test of
:mod:`mopor_maniskill.core.visibility` (a sim test checks it against rendering); the tags
written are recomputed from the finished episode, never copied from the request.

Deterministic: the same (split, seed, index) gives the same bytes. An attempt that cannot meet
the counts is retried with the next attempt number (part of the recorded ``generator`` info).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field

import numpy as np

from ..core.agent_model import CAMERA_FOV_RAD, CAMERA_HEIGHT_M, REACH_M, camera_pose
from ..core.default_episode import collision_tags
from ..core.episode import EpisodeSpec, EpisodeTags, ObjectSpec, Placement, Pose2D, ReceptacleSpec
from ..core.layout import LayoutConfig, furnish, generate_layout
from ..core.navgrid import M2D, Geodesics
from ..core.object_catalog import OBJECT_CATEGORIES, ObjectCategory
from ..core.placement import SurfaceOccupancy, SurfaceSlot, footprint_rect, surface_rect
from ..core.status import ProblemCode
from ..core.visibility import (
    VisibilityConfig,
    _project,
    _rays_blocked,
    object_box,
    object_visibility,
    open_view_pixels,
    scene_boxes,
)
from .splits import SplitConfig, get_split

__all__ = ["GenerationError", "GeneratorConfig", "check_request", "episode_seed", "generate_episode"]

GENERATOR_VERSION = "mopor-gen/6"
EYE_LEVEL_MARGIN_M = 0.15
"""Open surfaces higher than the camera minus this are never used for placements."""
STAND_MARGIN_M = 0.25
"""Every object position needs reachable floor within ``REACH_M`` minus this."""
RETRY_PROBLEM_CODES = frozenset({ProblemCode.UNREACHABLE, ProblemCode.START_NOT_FREE})
"""Validation problems that drop an attempt (the next one is tried): whether the start and every
place can be reached is only known once the map is built from the finished placements."""


class GenerationError(ValueError):
    """A request the generator cannot satisfy (the message says which count and why)."""


@dataclass(frozen=True)
class GeneratorConfig:
    """Generator knobs (defaults are the benchmark's)."""

    max_attempts: int = 200
    """Attempts before giving up on one episode. An episode is the first attempt that succeeds,
    so raising this changes no episode that generated before. multi-20-po has a long tail: a
    few episodes need 60 to 90 attempts."""
    attempts_per_layout: int = 3
    """Object placements tried in one apartment (and start pose) before a fresh layout."""
    start_candidates: int = 24
    """Agent start poses scored per attempt."""
    gap_m: float = 0.03
    """Minimum gap between object footprints on a surface."""
    findable_px: float = 6.0
    """Behind doors an object (goal or current place) must show at least this many pixels
    (geometric estimate at the split's reference resolution, 1.5 x perception's ``min_pixels``)
    from a stand point in front of the open receptacle: no method could find or learn of it
    otherwise (small fruit at the back of a low fridge shelf)."""


def episode_seed(split: str, seed: int, index: int, attempt: int = 0) -> int:
    """Deterministic 31-bit seed of one generation attempt."""
    h = hashlib.sha256(f"{split}|{seed}|{index}|{attempt}".encode()).digest()
    return int.from_bytes(h[:4], "little") & 0x7FFFFFFF


def _weighted_order(cands, rng: np.random.Generator) -> list:
    """The slots of ``[(slot, weight)]`` in a random order drawn without replacement by weight."""
    if not cands:
        return []
    w = np.array([c[1] for c in cands], dtype=float)
    return [cands[int(k)][0] for k in rng.choice(len(cands), size=len(cands), replace=False, p=w / w.sum())]


def _kept_alike(a: ObjectCategory, b: ObjectCategory) -> bool:
    """Whether two categories share a tidy room type: swapped, each sits where the other is kept,
    which commonsense can then still guess (two kitchen things, not a banana in the bathroom)."""
    rooms = {p.partition("|")[0] for p, _ in a.tidy}
    return any(p.partition("|")[0] in rooms for p, _ in b.tidy)


def _rng(seed: int, tag: str) -> np.random.Generator:
    return np.random.default_rng(int.from_bytes(hashlib.sha256(f"{seed}|{tag}".encode()).digest()[:8], "little"))


def _fits(slot: SurfaceSlot, size, x, y) -> bool:
    sx0, sy0, sx1, sy1 = surface_rect(slot.receptacle, slot.surface)
    r = footprint_rect(x, y, slot.receptacle.pose.yaw, size)
    return r[0] >= sx0 - 1e-9 and r[1] >= sy0 - 1e-9 and r[2] <= sx1 + 1e-9 and r[3] <= sy1 + 1e-9 \
        and size[2] <= slot.surface.max_height


def _placement(slot: SurfaceSlot, size, x, y) -> Placement:
    return Placement(slot.receptacle.id, slot.surface.id,
                     (round(float(x), 4), round(float(y), 4), round(slot.surface.z + size[2] / 2, 4)),
                     round(float(slot.receptacle.pose.yaw), 6))


def _class_quota(split: SplitConfig) -> dict[str, int]:
    """How many objects of each observability class the split's episodes hold."""
    return {"visible": split.n_visible, "po": split.n_po, "fo": split.n_fo}


def _draw_size(cat: ObjectCategory, rng: np.random.Generator) -> tuple[float, float, float]:
    """An object size of ``cat`` (uniform in its size range, mm precision)."""
    return tuple(round(float(v), 3) for v in rng.uniform(cat.size_min, cat.size_max))


@dataclass
class _Draft:
    """One attempt's episode under construction; objects are numbered 0 .. n-1, the swap pairs
    first (objects 0 .. 2P-1). An observability class is "visible" (in the first view), "po"
    (out of view) or "fo" (inside a closed receptacle)."""

    start: Pose2D
    vis_points: dict[tuple[str, str], np.ndarray]
    """Per open surface, its points seen from ``start`` (see ``_Attempt._visible_points``)."""
    quota: dict[str, int]
    """Objects of each observability class still to place."""
    goal_occ: SurfaceOccupancy
    cur_occ: SurfaceOccupancy
    """What the goals and the current places take on each surface."""
    cats: list[ObjectCategory] = field(default_factory=list)
    sizes: list[tuple[float, float, float]] = field(default_factory=list)
    goals: dict[int, tuple[SurfaceSlot, Placement]] = field(default_factory=dict)
    current: dict[int, tuple[SurfaceSlot, Placement]] = field(default_factory=dict)
    want: dict[int, str] = field(default_factory=dict)
    """The observability class each placed object was placed for."""

    def take(self, kind: str) -> None:
        """Count one object of class ``kind`` against its quota (none left: no change)."""
        if self.quota[kind] > 0:
            self.quota[kind] -= 1

    def class_of(self, slot: SurfaceSlot) -> str:
        """The observability class of a place."""
        return "fo" if slot.surface.enclosed else ("visible" if slot.key in self.vis_points else "po")


# --------------------------------------------------------------------------- the generator
class _Attempt:
    """One generation attempt: the apartment of its layout seed (shared by
    ``GeneratorConfig.attempts_per_layout`` attempts), a start pose and the object placements."""

    def __init__(self, split: SplitConfig, seed: int, cfg: GeneratorConfig, layout_seed: int | None = None,
                 shared: dict | None = None):
        self.split = split
        self.seed = seed
        self.cfg = cfg
        self.rng = _rng(seed, "objects")
        self.layout_seed = seed if layout_seed is None else layout_seed
        self._shared = {} if shared is None else shared  # per-layout work reused across attempts
        lay_cfg = LayoutConfig(n_rooms=split.n_rooms)
        self.layout = generate_layout(self.layout_seed, lay_cfg)
        self.receptacles: tuple[ReceptacleSpec, ...] = furnish(self.layout, self.layout_seed, lay_cfg)
        self.room_type = {r.id: r.type for r in self.layout.rooms}
        # an open top at or above eye level (a fridge or wardrobe top) shows the camera only its
        # front edge: an object there could never be seen, in the goal state or the current one
        self.slots = [SurfaceSlot(r, s) for r in self.receptacles for s in r.surfaces
                      if s.enclosed or s.z <= CAMERA_HEIGHT_M - EYE_LEVEL_MARGIN_M]
        self.vis_cfg = VisibilityConfig(width=split.visibility_px, height=split.visibility_px)
        self.static = scene_boxes(self._stub_spec(()))
        self._static_opened: dict[str, np.ndarray] = {}

    def _stub_spec(self, objects, start=None) -> EpisodeSpec:
        return EpisodeSpec(
            episode_id="stub", split=self.split.name, seed=self.seed, layout=self.layout,
            receptacles=self.receptacles, objects=tuple(objects), agent_start=start or Pose2D(0, 0, 0),
            tags=EpisodeTags(len(objects), 0, 0, 0, 0, 0))

    # ---- start pose and the visibility of surfaces from it
    def choose_start(self) -> tuple[Pose2D, dict]:
        key = ("start", self.layout_seed)
        if key not in self._shared:
            self._shared[key] = self._choose_start()
        start, vis = self._shared[key]
        self._cam_pos = camera_pose(start)[0]
        return start, vis

    def _choose_start(self) -> tuple[Pose2D, dict]:
        from ..core.default_episode import find_start_pose
        rng = _rng(self.layout_seed, "start")
        best = None
        for _ in range(self.cfg.start_candidates):
            try:
                p = find_start_pose(self.layout.rooms, self.receptacles, rng, clearance=0.5)
            except ValueError:
                raise GenerationError("the layout has no free start pose") from None
            p = Pose2D(p.x, p.y, round(float(rng.uniform(-math.pi, math.pi)), 4))
            vis = self._visible_points(p)
            score = sum(len(v) for v in vis.values())
            if best is None or score > best[0]:
                best = (score, p, vis)
        if best is None or best[0] == 0:
            raise GenerationError("no start pose sees any receptacle surface")
        self._cam_pos = camera_pose(best[1])[0]
        return best[1], best[2]

    def _big_enough(self, pts: np.ndarray | None, size, z: float) -> np.ndarray | None:
        """The visible points at which an object of ``size`` would look large enough to count."""
        if pts is None or len(pts) == 0:
            return None
        f = (self.vis_cfg.height / 2) / math.tan(CAMERA_FOV_RAD / 2)
        extent = math.sqrt(size[0] * size[2] + size[1] * size[2]) / 1.4
        d = np.linalg.norm(np.c_[pts, np.full(len(pts), z)] - self._cam_pos, axis=1)
        # aim for the area threshold at a 60 % visible fraction: clear of the boundary
        need = math.sqrt(self.vis_cfg.min_pixels / 0.6)
        ok = f * extent / np.maximum(d, 1e-3) >= need
        return pts[ok] if ok.any() else None

    def _visible_points(self, pose: Pose2D) -> dict[tuple[str, str], np.ndarray]:
        """Per open (non-enclosed) surface, grid points (x, y) whose centre 5 cm up is visible."""
        cam_pos, cam_R = camera_pose(pose)
        keys, pts_all = [], []
        for slot in self.slots:
            if slot.surface.enclosed:
                continue
            pts = self._surface_grid[slot.key]
            if len(pts) == 0:
                continue
            _, _, _, ok = _project(pts, cam_pos, cam_R, self.vis_cfg, 4.0)
            if ok.any():
                keys.append(np.full(int(ok.sum()), len(pts_all)))
                pts_all.append((slot.key, pts[ok]))
        if not pts_all:
            return {}
        cand = np.concatenate([p for _, p in pts_all])
        owner = np.concatenate(keys)
        # only boxes in front of the camera can block
        rel = np.stack([self.static[:, :3], self.static[:, 3:]], 1) - cam_pos
        front = ((rel @ cam_R[:, 0]) > 0).any(axis=1)
        blocked = _rays_blocked(cam_pos, cand, self.static[front])
        out = {}
        for k, (key, _) in enumerate(pts_all):
            sel = (owner == k) & ~blocked
            if sel.any():
                out[key] = cand[sel][:, :2]
        return out

    @property
    def _surface_grid(self) -> dict[tuple[str, str], np.ndarray]:
        if not hasattr(self, "_grid_cache"):
            g = {}
            for slot in self.slots:
                x0, y0, x1, y1 = surface_rect(slot.receptacle, slot.surface)
                xs = np.arange(x0 + 0.04, x1 - 0.04 + 1e-9, 0.06)
                ys = np.arange(y0 + 0.04, y1 - 0.04 + 1e-9, 0.06)
                gx, gy = np.meshgrid(xs, ys)
                g[slot.key] = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, slot.surface.z + 0.05)], 1)
            self._grid_cache = g
        return self._grid_cache

    # ---- goals
    def _place_key(self, slot: SurfaceSlot) -> str:
        """``"room_type|receptacle_category"`` of a slot, the catalog's place key."""
        return f"{self.room_type[slot.receptacle.room]}|{slot.receptacle.category}"

    def _slots_for(self, places, enclosed=None):
        out = []
        for place, w in places:
            rt, _, cat = place.partition("|")
            for s in self.slots:
                if s.receptacle.category == cat and self.room_type[s.receptacle.room] == rt and (
                        enclosed is None or s.surface.enclosed == enclosed):
                    out.append((s, w))
        return out

    def _sample_on(self, slot, size, occ_list, rng, points=None, tries=25, findable_size=None):
        """A free (x, y) for ``size`` on ``slot`` (optionally among ``points``) or None; behind
        doors also findable for an object of ``findable_size`` (default ``size``)."""
        rec = slot.receptacle
        x0, y0, x1, y1 = surface_rect(rec, slot.surface)
        for _ in range(tries):
            if points is not None and len(points):
                x, y = points[int(rng.integers(len(points)))]
            else:
                x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
            if not _fits(slot, size, x, y):
                continue
            r = footprint_rect(x, y, rec.pose.yaw, size)
            if all(not occ.hits(slot.key, r) for occ in occ_list) and self._findable(slot, findable_size or size, x, y):
                return float(x), float(y)
        return None

    def _findable(self, slot: SurfaceSlot, size, x: float, y: float) -> bool:
        """Whether a look into the opened receptacle would see an object put there (places
        behind doors only: open tops are checked by the visibility labels, an opened drawer is
        looked into from above)."""
        sf = slot.surface
        if not (sf.enclosed and sf.link == "body"):
            return True
        px = open_view_pixels(slot.receptacle, (x, y, sf.z + size[2] / 2), size,
                              self._opened_boxes(slot.receptacle.id), cfg=self.vis_cfg)
        return px >= self.cfg.findable_px

    def _opened_boxes(self, rid: str) -> np.ndarray:
        """The furniture's boxes with ``rid`` opened (cached per receptacle)."""
        if rid not in self._static_opened:
            self._static_opened[rid] = scene_boxes(self._stub_spec(()), opened=rid)
        return self._static_opened[rid]

    # ---- the attempt, phase by phase
    def build(self) -> EpisodeSpec:
        """This attempt's episode; GenerationError when a phase cannot be met (the caller then
        tries the next attempt). The phases draw from one random stream in this order."""
        sp = self.split
        start, vis_points = self.choose_start()
        available = self._available_categories()
        pair_kinds = self._swap_pair_classes()
        d = _Draft(start, vis_points, _class_quota(sp),
                   SurfaceOccupancy(self.cfg.gap_m), SurfaceOccupancy(self.cfg.gap_m))
        self._draw_categories(d, available, pair_kinds)
        swap_pairs = [(2 * k, 2 * k + 1) for k in range(sp.n_swap_pairs)]
        rest = [int(i) for i in self.rng.permutation(range(2 * sp.n_swap_pairs, sp.n_objects))]
        blockers, victims = rest[: sp.n_blocked], rest[sp.n_blocked: 2 * sp.n_blocked]
        self._place_swap_pairs(d, swap_pairs, pair_kinds, available)
        self._place_victim_goals(d, victims, blockers)
        self._place_tidy_goals(d, available)
        self._place_blockers(d, blockers, victims, rest)
        self._place_by_class(d)
        self._settle_visibility(d, fixed={i for p in swap_pairs for i in p} | set(blockers))
        return self._final_spec(d)

    def _available_categories(self) -> list[ObjectCategory]:
        """The object categories with a tidy place in this apartment."""
        available = [c for c in OBJECT_CATEGORIES.values() if self._slots_for(c.tidy)]
        if not available:
            raise GenerationError("no object category has a tidy place in this apartment")
        return available

    def _swap_pair_classes(self) -> list[str]:
        """The observability class of each swap pair's two places, within the class quotas:
        about half the swap pairs in view (as in the paper's figure), the rest unseen."""
        sp = self.split
        pair_kinds = []
        budget = _class_quota(sp)
        for k in range(sp.n_swap_pairs):
            prefer_visible = k < min((sp.n_swap_pairs + 1) // 2, 5)
            unseen = max(("po", "fo"), key=lambda c: budget[c])
            kind = "visible" if (budget["visible"] >= 2 and (prefer_visible or budget[unseen] < 2)) else unseen
            if budget[kind] < 2:
                raise GenerationError(f"split {sp.name}: quotas leave no class for a swap pair")
            budget[kind] -= 2
            pair_kinds.append(kind)
        return pair_kinds

    def _kept_at_class(self, c: ObjectCategory, kind: str, vis_points) -> bool:
        """Whether category ``c`` has a tidy place of observability class ``kind``."""
        for slot, _ in self._slots_for(c.tidy, enclosed=(kind == "fo")):
            if kind == "visible" and slot.key in vis_points:
                return True
            if kind == "fo" or (kind == "po" and slot.key not in vis_points):
                return True
        return False

    def _draw_categories(self, d: _Draft, available, pair_kinds) -> None:
        """Categories and sizes of all objects: swap partners kept at a place of their pair's
        class (the second kept alike the first where one is), then the others, few repeats."""
        rng, cats = self.rng, d.cats
        for kind in pair_kinds:
            pool = [c for c in available if self._kept_at_class(c, kind, d.vis_points)]
            if not pool:
                raise GenerationError(f"no object category is tidily kept at a {kind} place")
            for k in range(2):
                # unused categories first; else, for a second partner, any but the first's
                fresh = [c for c in pool if c not in cats] or [c for c in pool if k == 0 or c != cats[-1]] or pool
                if k == 1:
                    fresh = [c for c in fresh if _kept_alike(c, cats[-1])] or fresh
                cats.append(fresh[int(rng.integers(len(fresh)))])
        order = list(rng.permutation(len(available)))
        k = 0
        while len(cats) < self.split.n_objects:
            c = available[int(order[k % len(order)])]
            k += 1
            if c in cats and k < len(order):
                continue
            cats.append(c)
        d.sizes.extend(_draw_size(c, rng) for c in cats)

    def _goal_at_class(self, d: _Draft, i: int, kind: str, partner_size=None):
        """Tidy goal for object i at a location of class ``kind`` (where a partner also fits)."""
        cat, size = d.cats[i], d.sizes[i]
        enclosed = kind == "fo"
        slots = self._slots_for(cat.tidy, enclosed=enclosed)
        self.rng.shuffle(slots)
        for slot, _w in slots:
            pts = None
            if kind == "visible":
                # both the object and its partner (which will stand here) must look big enough
                small = tuple(min(a, b) for a, b in zip(size, partner_size or size))
                pts = self._big_enough(d.vis_points.get(slot.key), small, slot.surface.z + small[2] / 2)
                if pts is None:
                    continue
            elif kind == "po" and slot.key in d.vis_points:
                continue
            big = tuple(max(a, b) for a, b in zip(size, partner_size or size))
            small = tuple(min(a, b) for a, b in zip(size, partner_size or size))
            xy = self._sample_on(slot, big, [d.goal_occ, d.cur_occ], self.rng, pts, findable_size=small)
            if xy is not None:
                return slot, _placement(slot, size, *xy)
        return None

    def _place_swap_pairs(self, d: _Draft, swap_pairs, pair_kinds, available) -> None:
        """Swap pairs: i's current place is j's goal and vice versa, both of one class (the
        pair's, else another with quota), redrawing the pair's categories when none fits."""
        rng, cats, sizes = self.rng, d.cats, d.sizes
        for (i, j), preferred in zip(swap_pairs, pair_kinds):
            kinds_to_try = [preferred] + [k for k in ("visible", "po", "fo") if k != preferred]
            for kind in kinds_to_try:
                if d.quota[kind] < 2:
                    continue
                pool = [c for c in available if self._kept_at_class(c, kind, d.vis_points)]
                if not pool:
                    continue
                gi = gj = None
                for _retry in range(12):
                    if cats[i] not in pool or cats[j] not in pool or _retry:
                        # draw a pair of categories kept at places of this class
                        for k in (i, j):
                            alike = [c for c in pool if _kept_alike(c, cats[i])] if k == j else []
                            pick = alike or pool
                            cats[k] = pick[int(rng.integers(len(pick)))]
                            sizes[k] = _draw_size(cats[k], rng)
                    gi = self._goal_at_class(d, i, kind, sizes[j])
                    gj = None
                    if gi is not None:
                        d.goal_occ.add(gi[0].key, i, footprint_rect(*gi[1].position[:2], gi[1].yaw, sizes[i]))
                        gj = self._goal_at_class(d, j, kind, sizes[i])
                        if gj is None or cats[i] == cats[j]:
                            # partners of one category would look tidy swapped: no agent that
                            # perceives categories could tell (two board games trading places)
                            gj = None
                            d.goal_occ.remove(gi[0].key, i)
                    if gj is not None:
                        break
                if gj is not None:
                    break
            else:
                raise GenerationError("no tidy place of the right class for a swap object")
            d.take(kind)
            d.take(kind)
            d.goal_occ.add(gj[0].key, j, footprint_rect(*gj[1].position[:2], gj[1].yaw, sizes[j]))
            d.goals[i], d.goals[j] = gi, gj
            d.current[i] = (gj[0], _placement(gj[0], sizes[i], *gj[1].position[:2]))
            d.current[j] = (gi[0], _placement(gi[0], sizes[j], *gi[1].position[:2]))
            for k in (i, j):
                s, p = d.current[k]
                d.cur_occ.add(s.key, k, footprint_rect(*p.position[:2], p.yaw, sizes[k]))
            d.want[i] = d.want[j] = kind

    def _place_victim_goals(self, d: _Draft, victims, blockers) -> None:
        """Victims of blocked goals get goals at a class the quotas still allow, with room for
        their blocker reserved until it is placed."""
        for v, b in zip(victims, blockers):
            for kind in ("visible", "po", "fo"):
                if d.quota[kind] <= 0:
                    continue
                g = self._goal_at_class(d, v, kind, d.sizes[b])
                if g is not None:
                    d.goals[v] = g
                    big = tuple(max(a, c) for a, c in zip(d.sizes[v], d.sizes[b]))
                    d.goal_occ.add(g[0].key, v, footprint_rect(*g[1].position[:2], g[1].yaw, big))
                    break

    def _place_tidy_goals(self, d: _Draft, available) -> None:
        """Goals of everybody else (tidy priors, any class); a category whose tidy places are
        full (large apartments repeat categories) is swapped for another one."""
        rng = self.rng
        for i in range(self.split.n_objects):
            if i in d.goals:
                continue
            for _redraw in range(8):
                cat, size = d.cats[i], d.sizes[i]
                slots = self._slots_for(cat.tidy)
                weights = np.array([w for _, w in slots], dtype=float)
                order = rng.permutation(len(slots)) if len(slots) else []
                order = sorted(order, key=lambda k: -weights[k] * rng.random())
                for k in order:
                    slot = slots[int(k)][0]
                    xy = self._sample_on(slot, size, [d.goal_occ], rng)
                    if xy is not None:
                        d.goals[i] = (slot, _placement(slot, size, *xy))
                        d.goal_occ.add(slot.key, i, footprint_rect(*xy, slot.receptacle.pose.yaw, size))
                        break
                if i in d.goals:
                    break
                d.cats[i] = available[int(rng.integers(len(available)))]
                d.sizes[i] = _draw_size(d.cats[i], rng)
            if i not in d.goals:
                raise GenerationError(f"no free tidy place for a {cat.name}")

    def _place_blockers(self, d: _Draft, blockers, victims, rest) -> None:
        """Blocked goals: blocker b sits on victim v's goal (a victim whose goal class has quota),
        preferring a goal where commonsense would leave the blocker first."""
        goals, sizes = d.goals, d.sizes
        victims_used: set[int] = set()
        paired = dict(zip(blockers, victims))
        for b in blockers:
            placed = False
            first = [paired[b]] if b in paired else []
            cands_v = [v for v in first + victims + rest if v != b and v not in victims_used]
            # a blocker sits where commonsense would leave it first (its misplaced or tidy places)
            plausible = {p for p, _ in d.cats[b].misplaced} | {p for p, _ in d.cats[b].tidy}
            cands_v.sort(key=lambda v: self._place_key(goals[v][0]) not in plausible)
            for v in cands_v:
                slot, gp = goals[v]
                kind = d.class_of(slot)
                if d.quota[kind] <= 0 or slot.receptacle.id == goals[b][1].receptacle_id:
                    continue
                x, y = gp.position[:2]
                if not (_fits(slot, sizes[b], x, y) and self._findable(slot, sizes[b], x, y)):
                    continue
                r = footprint_rect(x, y, slot.receptacle.pose.yaw, sizes[b])
                if d.cur_occ.hits(slot.key, r) or d.goal_occ.hits(slot.key, r, ignore=(v,)):
                    continue
                d.take(kind)
                d.goal_occ.add(slot.key, v, footprint_rect(x, y, slot.receptacle.pose.yaw, sizes[v]))
                d.current[b] = (slot, _placement(slot, sizes[b], x, y))
                d.cur_occ.add(slot.key, b, r)
                d.want[b] = kind
                victims_used.add(v)
                placed = True
                break
            if not placed:
                raise GenerationError(f"no goal a blocker can occupy within the class quotas {d.quota}")

    def _place_by_class(self, d: _Draft) -> None:
        """Everyone else: misplaced priors restricted to the class each is given. The largest
        non-bulky objects can be seen from afar: they take the visible slots; the smallest go
        inside closed receptacles; the rest (bulky ones included) are out of view."""
        sizes, quota = d.sizes, d.quota
        remaining = [i for i in range(self.split.n_objects) if i not in d.current]
        kinds = [k for k, q in quota.items() for _ in range(q)]
        if len(kinds) != len(remaining):
            raise GenerationError("internal: class quotas do not match the remaining objects")

        def extent(i):
            return sizes[i][0] * sizes[i][2] + sizes[i][1] * sizes[i][2]

        bulky = {i for i in remaining if sizes[i][0] * sizes[i][1] > 0.05}
        by_view = sorted(remaining, key=lambda i: (i in bulky, -extent(i)))
        vis_set = by_view[: quota["visible"]]
        rest_i = sorted((i for i in remaining if i not in vis_set),
                        key=lambda i: (sizes[i][0] * sizes[i][1], sizes[i][2]))  # smallest footprint first
        fo_set = rest_i[: quota["fo"]]
        po_set = rest_i[quota["fo"]:]
        remaining = vis_set + fo_set + po_set
        kinds = ["visible"] * len(vis_set) + ["fo"] * len(fo_set) + ["po"] * len(po_set)
        for i, kind in zip(remaining, kinds):
            if not self._place_current(d, i, kind):
                raise GenerationError(f"no {kind} place for a misplaced {d.cats[i].name}")
            d.want[i] = kind

    def _settle_visibility(self, d: _Draft, fixed: set[int]) -> None:
        """Verify every object's visibility against its class; re-place mismatching free objects
        (or the free objects hiding a ``fixed`` swap/blocked one) a few times."""
        n = self.split.n_objects
        for _round in range(6):
            spec = self._spec(d)
            vis = object_visibility(spec, "current", cfg=self.vis_cfg, static_boxes=self.static)
            bad = [i for i in range(n) if not self._agrees(d.want[i], vis[spec.objects[i].id].label)]
            if not bad:
                return
            bad_fixed = [i for i in bad if i in fixed]
            if bad_fixed:
                # a swap/blocked object is hidden by free objects in front of it: move those instead
                occluders = self._occluders(spec, [spec.objects[i] for i in bad_fixed], fixed, d.start)
                if not occluders:
                    raise GenerationError("a swap/blocked object's visibility does not match its class")
                bad = sorted({i for i in bad if i not in fixed} | occluders)
            for i in bad:
                s, _p = d.current.pop(i)
                d.cur_occ.remove(s.key, i)
                if not self._place_current(d, i, d.want[i]):
                    raise GenerationError(f"could not re-place a {d.want[i]} {d.cats[i].name}")
        raise GenerationError("visibility did not settle")

    def _final_spec(self, d: _Draft) -> EpisodeSpec:
        """The finished episode, its tags recomputed from the placements and checked."""
        sp = self.split
        final = self._spec(d)
        t = final.tags
        if (t.n_visible, t.n_po, t.n_fo, t.n_swap_pairs, t.n_blocked) != (
                sp.n_visible, sp.n_po, sp.n_fo, sp.n_swap_pairs, sp.n_blocked):
            raise GenerationError(f"counts came out {t}, not the split's")
        for o in final.objects:
            for phase in ("goal", "current"):
                if not self._findable_among(final, o, phase):
                    raise GenerationError(f"the {phase} place of {o.id} is hidden behind other objects")
        return final

    def _findable_among(self, spec: EpisodeSpec, o: ObjectSpec, phase: str) -> bool:
        """:meth:`_findable` with the other objects on the same receptacle (in ``phase``) as
        occluders: a place checked alone can end up behind objects placed after it (a cup at the
        back of a cabinet's bottom shelf behind two boxes), which no look into the opened
        receptacle shows."""
        pl = getattr(o, phase)
        rec = spec.receptacle(pl.receptacle_id)
        sf = rec.surface(pl.surface_id)
        if not (sf.enclosed and sf.link == "body"):
            return True
        others = [object_box(x, getattr(x, phase)) for x in spec.objects
                  if x.id != o.id and getattr(x, phase).receptacle_id == rec.id
                  and rec.surface(getattr(x, phase).surface_id).link == "body"]
        if not others:
            return True
        occ = np.concatenate([self._opened_boxes(rec.id), np.array(others).reshape(-1, 6)])
        return open_view_pixels(rec, pl.position, o.size, occ, cfg=self.vis_cfg) >= self.cfg.findable_px

    @staticmethod
    def _occluders(spec: EpisodeSpec, targets, fixed, start) -> set[int]:
        """Indices of free objects whose boxes cut the rays from the camera to ``targets``."""
        from ..core.visibility import _object_boxes, _sample_shape

        cam_pos, _ = camera_pose(start)
        out = set()
        for t in targets:
            pts = _sample_shape(t, t.current)
            for k, o in enumerate(spec.objects):
                if k in fixed or o.id == t.id:
                    continue
                box = _object_boxes(o, o.current, inner=False)[None]
                if _rays_blocked(cam_pos, pts, box).any():
                    out.add(k)
        return out

    @staticmethod
    def _agrees(kind: str, label: str) -> bool:
        return label == "visible" if kind == "visible" else label == "hidden"

    def _place_current(self, d: _Draft, i: int, kind: str) -> bool:
        """Put object i at a current place of class ``kind`` (not on its goal's receptacle):
        its misplaced priors first, then any place of the class; False when none is free."""
        cat, size = d.cats[i], d.sizes[i]
        vis_points = d.vis_points
        goal_receptacle = d.goals[i][1].receptacle_id
        enclosed = kind == "fo"
        cands = [(s, w) for s, w in self._slots_for(cat.misplaced, enclosed=enclosed)
                 if s.receptacle.id != goal_receptacle]
        if kind == "fo" and not cands:
            # nothing enclosed among its misplaced places: any closed receptacle of a room it is misplaced in
            rooms = {p.partition("|")[0] for p, _ in cat.misplaced}
            cands = [(s, 1.0) for s in self.slots if s.surface.enclosed and s.receptacle.id != goal_receptacle
                     and self.room_type[s.receptacle.room] in rooms]
        if kind == "fo" and not cands:
            cands = [(s, 1.0) for s in self.slots if s.surface.enclosed and s.receptacle.id != goal_receptacle]
        # misplaced-prior places of the right class first, then (weight 0.05) any place of the class
        if kind == "visible":
            pref = [(s, w) for s, w in cands if s.key in vis_points]
            other = [(s, 0.05) for s in self.slots if s.key in vis_points and s.receptacle.id != goal_receptacle]
        elif kind == "po":
            pref = [(s, w) for s, w in cands if s.key not in vis_points]
            other = [(s, 0.05) for s in self.slots if not s.surface.enclosed and s.key not in vis_points
                     and s.receptacle.id != goal_receptacle]
        else:
            pref, other = cands, []
        seen = {s.key for s, _ in pref}
        other = [(s, w) for s, w in other if s.key not in seen]
        if not pref and not other:
            return False
        # every commonsense place is tried before any other place: drawn together, the many
        # low-weight "anywhere" slots outweighed the few prior ones and half the unseen objects
        # ended up where no searcher could expect them
        rng = self.rng
        for slot in _weighted_order(pref, rng) + _weighted_order(other, rng):
            pts = None
            if kind == "visible":
                pts = self._big_enough(vis_points.get(slot.key), size, slot.surface.z + size[2] / 2)
                if pts is None:
                    continue
            for _ in range(2):
                xy = self._sample_on(slot, size, [d.cur_occ, d.goal_occ], rng, pts)
                if xy is None:
                    break
                d.current[i] = (slot, _placement(slot, size, *xy))
                d.cur_occ.add(slot.key, i, footprint_rect(*xy, slot.receptacle.pose.yaw, size))
                return True
        return False

    def _spec(self, d: _Draft) -> EpisodeSpec:
        """The draft as an episode (every object placed), tags computed from the placements."""
        cats = d.cats
        counts: dict[str, int] = {}
        objects = []
        for i in range(len(cats)):
            k = counts.get(cats[i].name, 0)
            counts[cats[i].name] = k + 1
            slot, cur = d.current[i]
            objects.append(ObjectSpec(f"{cats[i].name}_{k}", cats[i].name, d.sizes[i], cats[i].mass_kg,
                                      d.goals[i][1], cur, d.want[i], slot.surface.enclosed))
        objects_t = tuple(objects)
        n_swap, n_blocked = collision_tags(objects_t)
        tags = EpisodeTags(len(objects_t), sum(o.observability == "visible" for o in objects_t),
                           sum(o.observability == "po" for o in objects_t),
                           sum(o.observability == "fo" for o in objects_t), n_swap, n_blocked)
        return EpisodeSpec(
            episode_id="pending", split=self.split.name, seed=self.seed, layout=self.layout,
            receptacles=self.receptacles, objects=objects_t, agent_start=d.start, tags=tags,
            generator={"version": GENERATOR_VERSION, "visibility": f"geometric-two-sided@{self.split.visibility_px}px"})


def check_request(split: SplitConfig) -> None:
    """Fail early, with a message, for requests no apartment of the split can satisfy."""
    if 2 * split.n_swap_pairs > split.n_objects:
        raise GenerationError(f"{split.n_swap_pairs} swap pairs need {2 * split.n_swap_pairs} objects, "
                              f"the split has {split.n_objects}")
    if split.n_fo:
        lay = generate_layout(0, LayoutConfig(n_rooms=split.n_rooms))
        receptacles = furnish(lay, 0, LayoutConfig(n_rooms=split.n_rooms))
        area = sum(4 * s.hx * s.hy for r in receptacles for s in r.surfaces if s.enclosed)
        capacity = int(area / 0.02)  # a small object with its gaps covers about 0.02 m^2
        if split.n_fo > capacity:
            raise GenerationError(f"{split.n_fo} F.O. objects exceed the closed-receptacle capacity "
                                  f"(about {capacity}) of a {split.n_rooms}-room apartment")


def _check_reachable(spec: EpisodeSpec) -> None:
    """Every receptacle and every object position must be reachable from the agent start (the
    placements are sampled on surfaces, the map is only known once they are)."""
    from .validate import check_episode  # validate builds the nav map; it does not import us

    bad = [p.what for p in check_episode(spec, "attempt") if p.code in RETRY_PROBLEM_CODES]
    if bad:
        raise GenerationError(bad[0])
    # reachable also means within arm's reach: a free cell of the start's floor component close
    # enough to pick there (a toilet tank in a narrow bathroom can be 'reachable' but not reached)
    grid = M2D.from_episode(spec)
    geo = Geodesics(grid)
    comp = geo.approach((spec.agent_start.x, spec.agent_start.y)).component
    rows, cols = np.nonzero(geo.labels == comp)
    free = grid.cell_to_world(np.stack([rows, cols], axis=1))
    for o in spec.objects:
        for what, pl in (("current", o.current), ("goal", o.goal)):
            d = np.hypot(free[:, 0] - pl.position[0], free[:, 1] - pl.position[1])
            if not len(d) or d.min() > REACH_M - STAND_MARGIN_M:
                raise GenerationError(f"object {o.id} {what}: no floor within reach ({REACH_M - STAND_MARGIN_M:.2f} m)")


def generate_episode(split: str | SplitConfig, seed: int, index: int,
                     cfg: GeneratorConfig = GeneratorConfig()) -> EpisodeSpec:
    """Episode ``index`` of ``split`` for base ``seed`` (deterministic)."""
    sp = get_split(split) if isinstance(split, str) else split
    check_request(sp)
    errors = []
    shared: dict = {}
    for attempt in range(cfg.max_attempts):
        s = episode_seed(sp.name, seed, index, attempt)
        layout_seed = episode_seed(sp.name + "|layout", seed, index, attempt // cfg.attempts_per_layout)
        try:
            spec = _Attempt(sp, s, cfg, layout_seed=layout_seed, shared=shared).build()
            _check_reachable(spec)
        except GenerationError as exc:
            errors.append(str(exc))
            continue
        gen = dict(spec.generator, attempt=str(attempt), base_seed=str(seed), index=str(index))
        return EpisodeSpec(
            episode_id=f"{sp.name}-s{seed}-{index:04d}", split=sp.name, seed=s, layout=spec.layout,
            receptacles=spec.receptacles, objects=spec.objects, agent_start=spec.agent_start,
            tags=spec.tags, generator=gen)
    common = max(set(errors), key=errors.count) if errors else "unknown"
    raise GenerationError(f"split {sp.name}: episode {index} failed after {cfg.max_attempts} attempts; "
                          f"most common reason: {common}")
