"""Build a :class:`RearrangementMDP` from an EpisodeSpec (the benchmark's ground truth).

- Objects: current and goal box centres (x, y); ``observability`` from the spec ('po' objects
  are discovered when a receptacle holding them is seen, 'fo' ones only when it is searched).
  Which are done at the start is the episode's 3D rule (``misplaced``), so two objects that
  swap shelves of one cabinet, a few centimetres apart in the plane, are still to be moved.
- Receptacles: every receptacle of the spec at its floor position; enclosed when it has an
  enclosed surface. Rooms from the layout give the same-room visibility test.
- Collisions: an object occupies another's goal when it is within half the smaller footprint
  side of it (the MDP's per-object ``block_radius_m``); swap buffers come from the collision
  resolver (:func:`mopor_maniskill.policies.collision.resolve_collisions`, CEM on ``M^R``)
  when ``use_collision_resolver``; objects it gives none get one from ``buffer_fallback``
  (default: a ring buffer near the goal).
- Unseen objects' candidate receptacles: ``candidates`` (object id -> receptacle ids, most
  probable first; e.g. the UODM's ranking) or, by default, the true receptacle first and the
  rest by distance from it (a perfect predictor: the paper's ``ours-gt`` setting).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
from mopor_maniskill.policies.collision import resolve_collisions

from mopor_maniskill.core.collision import footprints_from_episode
from mopor_maniskill.core.planning import Metric, PlanningStateError, Point, as_metric
from mopor_maniskill.core.receptacle_grid import ReceptacleGrid

from .mdp import BufferProvider, MDPRewards, RearrangementMDP, RingBuffer


class PrecomputedBuffers:
    """Buffers decided beforehand (e.g. by CEM) by object index, else ``fallback``."""

    def __init__(self, buffers: Mapping[int, Point], fallback=None):
        self.buffers = dict(buffers)
        self.fallback = fallback or RingBuffer()

    def __call__(self, object_index: int, goal: np.ndarray, occupied: np.ndarray) -> Point:
        if object_index in self.buffers:
            return self.buffers[object_index]
        return self.fallback(object_index, goal, occupied)


def mdp_from_episode(spec, distance_fn: Metric | Callable[[Point, Point], float] | None = None, *,
                     candidates: Mapping[str, Sequence[str]] | None = None,
                     use_collision_resolver: bool = True, view_radius_m: float = 3.0,
                     rewards: MDPRewards | None = None, seed: int = 0,
                     buffers: Mapping[str, Point] | None = None,
                     buffer_fallback: BufferProvider | None = None) -> RearrangementMDP:
    """The planning MDP of ``spec`` with travel distances from ``distance_fn`` (a Metric, a
    ``(p, q) -> metres`` callable such as ``navgrid.GeodesicDistance``, or None: Euclidean).

    ``buffers`` (object id -> buffer xy), when given, are the buffers the executor will use
    (e.g. its own collision resolution); otherwise the CEM resolver runs on ``spec``. A swap
    member with neither gets its buffer from ``buffer_fallback`` (called with the object's
    index in ``spec.objects``, its goal xy and the occupied points), by default a
    :class:`RingBuffer`: pass the executor's own search so that the plan prices the buffer
    the skills will use."""
    metric = as_metric(distance_fn)
    recs = list(spec.receptacles)
    rec_ids = [r.id for r in recs]
    rec_index = {rid: k for k, rid in enumerate(rec_ids)}
    rec_pos = np.array([[r.pose.x, r.pose.y] for r in recs], dtype=np.float64).reshape(-1, 2)
    enclosed = [any(s.enclosed for s in r.surfaces) for r in recs]
    objs = list(spec.objects)
    pos = np.array([o.current.position[:2] for o in objs], dtype=np.float64).reshape(-1, 2)
    goals = np.array([o.goal.position[:2] for o in objs], dtype=np.float64).reshape(-1, 2)
    radius = [0.5 * min(o.size[0], o.size[1]) for o in objs]
    cur_rec = [rec_index[o.current.receptacle_id] for o in objs]
    cands: dict[int, list[int]] = {}
    for i, o in enumerate(objs):
        if o.observability == "visible":
            continue
        if candidates is not None:
            if o.id not in candidates:
                raise PlanningStateError(f"episode {spec.episode_id}: unseen object {o.id} has no candidates")
            bad = [r for r in candidates[o.id] if r not in rec_index]
            if bad:
                raise PlanningStateError(f"episode {spec.episode_id}: object {o.id} candidates name unknown receptacles {bad}")
            cands[i] = [rec_index[r] for r in candidates[o.id]]
        else:
            true = cur_rec[i]
            order = np.argsort(np.hypot(*(rec_pos - rec_pos[true]).T))
            cands[i] = [true] + [int(k) for k in order if int(k) != true]

    by_index: dict[int, Point] = {}
    if buffers is not None:
        index = {o.id: i for i, o in enumerate(objs)}
        unknown = sorted(set(buffers) - set(index))
        if unknown:
            raise PlanningStateError(f"episode {spec.episode_id}: buffers name unknown objects {unknown}")
        by_index = {index[oid]: (float(xy[0]), float(xy[1])) for oid, xy in buffers.items()}
    elif use_collision_resolver:
        res = resolve_collisions(footprints_from_episode(spec), ReceptacleGrid.from_episode(spec), seed=seed)
        for i, o in enumerate(objs):
            rg = res[o.id].resolved_goal
            if rg.kind == "buffer":
                by_index[i] = (float(rg.position[0]), float(rg.position[1]))

    def room_fn(points: np.ndarray) -> np.ndarray:
        out = []
        for x, y in np.asarray(points, dtype=np.float64).reshape(-1, 2):
            r = spec.layout.room_at(float(x), float(y))
            out.append(r.id if r is not None else "")
        return np.array(out, dtype=object)

    return RearrangementMDP(
        positions=pos, goals=goals, agent_start=(spec.agent_start.x, spec.agent_start.y), metric=metric,
        object_ids=[o.id for o in objs], labels=[o.category for o in objs],
        observability=[o.observability for o in objs], receptacle_ids=rec_ids, receptacle_positions=rec_pos,
        receptacle_enclosed=enclosed, current_receptacle=cur_rec, candidates=cands, room_fn=room_fn,
        view_radius_m=view_radius_m, block_radius_m=radius, start_done=[not o.misplaced for o in objs],
        buffer_provider=PrecomputedBuffers(by_index, buffer_fallback),
        rewards=rewards or MDPRewards(),
    )
