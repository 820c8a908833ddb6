"""Every read of the episode spec (and of the simulator's object state) the runner makes, kept
off the agent side (docs/design.md, "Agent side and skills").

The agent side (the runner's decisions, :mod:`.resolution`, :mod:`.searchers`, the beliefs)
works from an :class:`~mopor_maniskill.core.agent_episode.AgentEpisode`. What needs the truth is
here, each function named for the role that may read it:

- the **harness**: the step limit, the report of goals the exploration missed;
- the **oracle** (full knowledge, by definition): every goal and every current box;
- the **controllers** (the skills' side of a step): where a place puts the held object (its size,
  heading and resting height at the goal the agent chose; a drawer goal rides with the drawer),
  putting down what a failed carry still holds;
- the **privileged maps** (``EvalConfig.maps = "privileged"``): the agent's maps built from the
  spec and its supports asked of the simulator, as every run before the perceived maps.

``tests/unit/eval/test_agent_side.py`` checks that the agent-side modules read the spec only
through these, and ``tests/sim/test_agent_side.py`` runs an episode whose spec raises on any
read from an agent-side module.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from mopor_maniskill.core.agent_episode import AgentEpisode, ReceptacleModel
from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.core.episode import EpisodeSpec, Pose2D
from mopor_maniskill.core.navgrid import M2D
from mopor_maniskill.core.world_model import ObjectEntry, ReceptacleEntry, WorldModel
from mopor_maniskill.perception.current import surfaces_of
from mopor_maniskill.skills.primitives import SkillContext, look
from mopor_maniskill.skills.scene import object_box, support_of

from .config import EvalConfig

__all__ = [
    "agent_episode_from_spec",
    "drop_held",
    "full_knowledge_entries",
    "identity",
    "missed_goals",
    "place_target",
    "placed_box",
    "sim_support",
    "step_limit",
    "with_missed_goals",
]


# ------------------------------------------------------------------ harness
def step_limit(spec: EpisodeSpec, config: EvalConfig) -> int:
    """The benchmark's step limit for the episode (its true object count)."""
    return int(config.max_steps_factor * len(spec.objects) + 10)


def missed_goals(spec: EpisodeSpec, goal_objects) -> tuple[str, ...]:
    """The objects of the episode the goal-state exploration never perceived (for the row)."""
    seen = {o.object_id for o in goal_objects}
    return tuple(o.id for o in spec.objects if o.id not in seen)


# ------------------------------------------------------------------ oracle
def with_missed_goals(spec: EpisodeSpec, goal_objects) -> tuple[ObjectEntry, ...]:
    """``goal_objects`` and, at their spec goals, the objects of ``spec`` they lack (those the
    goal-state exploration never perceived): what full knowledge of the goal state holds."""
    seen = {o.object_id for o in goal_objects}
    return tuple(goal_objects) + tuple(
        ObjectEntry(o.id, o.category, o.goal.position, Box3D(o.goal.position, o.size, o.goal.yaw))
        for o in spec.objects if o.id not in seen)


def full_knowledge_entries(env, wm: WorldModel, goal_objects) -> list[ObjectEntry]:
    """Every goal object's true current box (the oracle sees everything from the start)."""
    return [ObjectEntry(o.object_id, wm.object(o.object_id).label, b.center, b)
            for o in goal_objects for b in [object_box(env, o.object_id)]]


# ------------------------------------------------------------------ controllers
def place_target(ctx: SkillContext, oid: str, goal: ObjectEntry) -> tuple[tuple[str, str], Callable[[], np.ndarray], float]:
    """Where the place controller puts ``oid`` at its goal (destination, target function, yaw):
    the agent's perceived goal centroid, completed to the object's footprint where the goal views
    saw only part of it, resting on its goal surface at its goal heading; a drawer goal rides
    with the drawer."""
    spec, u = ctx.spec, ctx.env.unwrapped
    o = spec.object(oid)
    rec = spec.receptacle(o.goal.receptacle_id)
    surf = rec.surface(o.goal.surface_id)
    dst = (o.goal.receptacle_id, o.goal.surface_id)
    if rec.articulated and surf.link != "body":
        return dst, lambda: u.goal_positions_now()[oid], o.goal.yaw
    cy, sy = abs(math.cos(o.goal.yaw)), abs(math.sin(o.goal.yaw))
    extent = (cy * o.size[0] + sy * o.size[1], sy * o.size[0] + cy * o.size[1])
    c = goal.completed_centroid(extent)
    xyz = np.array([c[0], c[1], surf.z + o.size[2] / 2])
    return dst, lambda: xyz, o.goal.yaw


def placed_box(ctx: SkillContext, oid: str, at, yaw: float) -> Box3D:
    """The held object's box as the controller put it down (its true size, the heading set)."""
    return Box3D(tuple(float(v) for v in at), tuple(ctx.spec.object(oid).size), float(yaw))


def drop_held(ctx: SkillContext) -> None:
    """A failed carry still holding its object: put it down where it is, and look."""
    u = ctx.env.unwrapped
    if u.held_object is not None:
        p = u.object_positions()[u.held_object]
        u.detach(tuple(float(v) for v in p), 0.0)
        look(ctx)


# ------------------------------------------------------------------ privileged maps
def agent_episode_from_spec(spec: EpisodeSpec, ctx: SkillContext, objects, receptacles: tuple[ReceptacleEntry, ...]
                            ) -> AgentEpisode:
    """The agent's view with the maps of the spec (``maps="privileged"``): ``M^2D`` the skills'
    map (walls and closed footprints), every receptacle's true pose, size and surfaces (those
    perception never saw too), each
    goal object's goal support."""
    surfaces = surfaces_of(spec, include_enclosed=True)
    models = []
    for r in spec.receptacles:  # all of them, as the spec's maps always had
        travel = {s.id: float(r.joint(s.joint).upper) for s in r.surfaces
                  if s.link != "body" and s.joint is not None and r.joint(s.joint).kind == "prismatic"}
        models.append(ReceptacleModel(r.id, r.category, r.pose, tuple(r.size),
                                      tuple(s for s in surfaces if s.receptacle_id == r.id), travel))
    seen = {o.object_id for o in objects}
    support = {o.id: (o.goal.receptacle_id, o.goal.surface_id) for o in spec.objects if o.id in seen}
    rooms = {room.id: tuple(room.center) for room in spec.layout.rooms}
    start = Pose2D(spec.agent_start.x, spec.agent_start.y, spec.agent_start.yaw)
    walls = M2D.from_layout(spec.layout, resolution_m=ctx.grid.resolution_m,
                            agent_radius_m=ctx.grid.agent_radius_m)
    if walls.occupied.shape != ctx.grid.occupied.shape or walls.origin_xy != ctx.grid.origin_xy:
        raise ValueError(f"episode {spec.episode_id}: the walls' grid does not match the skills' map")
    return AgentEpisode(spec.episode_id, spec.split, start, tuple(objects), tuple(receptacles), tuple(models),
                        ctx.grid, support, rooms, "privileged", walls=walls.occupied)


def sim_support(env) -> Callable[[str, ObjectEntry], tuple[str, str] | None]:
    """The privileged maps' support of an object: asked of the simulator at its observed centroid."""
    def support(oid: str, entry: ObjectEntry):
        return support_of(env, oid, position=entry.centroid, z_tol_m=0.08)
    return support


def identity(spec: EpisodeSpec) -> tuple[str, str, Pose2D]:
    """What the agent is told of the episode: its id, its split and the start pose."""
    return spec.episode_id, spec.split, spec.agent_start
