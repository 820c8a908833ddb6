"""EpisodeSpec: what the benchmark says is true about one rearrangement episode.

Frozen dataclasses with a versioned JSON form (``schema: "mopor-episode/1"``) that round-trips
exactly. Read by the ManiSkill env (to build the scene), the benchmark generator (which writes
it) and the simulator-free planning MDP.

Frames and units: world frame is z-up, metres, radians. A receptacle's local frame has its
origin at the centre of its footprint on the floor; local +x runs along its width, local +y
along its depth, and its **front** (where doors open and drawers slide out) faces local -y.
A world pose is ``(x, y, yaw)``: local -> world is a rotation by ``yaw`` about z then a
translation.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from .serde import ContractError, from_jsonable, to_jsonable

SCHEMA = "mopor-episode/1"

RoomType = Literal[
    "living_room", "bedroom", "bathroom", "kitchen", "dining_room", "office", "hallway",
    "laundry_room", "kids_room", "storage_room",
]
Observability = Literal["visible", "po", "fo"]

__all__ = [
    "SCHEMA",
    "Doorway",
    "EpisodeSpec",
    "EpisodeSpecError",
    "EpisodeTags",
    "JointSpec",
    "Layout",
    "ObjectSpec",
    "Observability",
    "Placement",
    "Pose2D",
    "ReceptacleSpec",
    "Room",
    "RoomType",
    "SurfaceSpec",
    "load_episode",
    "save_episode",
]


class EpisodeSpecError(ContractError):
    """Bad episode JSON: the message names the file, the field and what was expected."""


@dataclass(frozen=True)
class Pose2D:
    """A planar pose on the floor: position in metres, heading ``yaw`` in radians about +z."""

    x: float
    y: float
    yaw: float = 0.0

    def transform(self, lx: float, ly: float) -> tuple[float, float]:
        """Map a point from this pose's local frame to the world frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return (self.x + c * lx - s * ly, self.y + s * lx + c * ly)

    def inverse_transform(self, wx: float, wy: float) -> tuple[float, float]:
        """Map a world point into this pose's local frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = wx - self.x, wy - self.y
        return (c * dx + s * dy, -s * dx + c * dy)


@dataclass(frozen=True)
class Room:
    """An axis-aligned rectangular room ``[x0, x1] x [y0, y1]`` (wall centre lines)."""

    id: str
    type: RoomType
    x0: float
    y0: float
    x1: float
    y1: float

    def __post_init__(self):
        if not (self.x1 > self.x0 and self.y1 > self.y0):
            raise ValueError(f"room {self.id} has an empty rectangle")

    @property
    def center(self) -> tuple[float, float]:
        return ((self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2)

    @property
    def area_m2(self) -> float:
        return (self.x1 - self.x0) * (self.y1 - self.y0)

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        return (self.x0 + margin <= x <= self.x1 - margin) and (self.y0 + margin <= y <= self.y1 - margin)


@dataclass(frozen=True)
class Doorway:
    """An opening in the wall shared by two rooms, centred at ``(x, y)``.

    ``axis`` is the direction of the wall the doorway is cut into: ``"x"`` for a wall running
    along x (rooms above/below each other), ``"y"`` for a wall running along y.
    """

    id: str
    room_a: str
    room_b: str
    x: float
    y: float
    width: float
    axis: Literal["x", "y"]


@dataclass(frozen=True)
class Layout:
    """Rooms, doorways and wall dimensions of an apartment."""

    seed: int
    rooms: tuple[Room, ...]
    doorways: tuple[Doorway, ...]
    wall_height: float = 2.5
    wall_thickness: float = 0.1

    def room(self, room_id: str) -> Room:
        for r in self.rooms:
            if r.id == room_id:
                return r
        raise KeyError(f"unknown room {room_id!r}; known: {[r.id for r in self.rooms]}")

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x0, y0, x1, y1) of the whole apartment."""
        return (min(r.x0 for r in self.rooms), min(r.y0 for r in self.rooms),
                max(r.x1 for r in self.rooms), max(r.y1 for r in self.rooms))

    def room_at(self, x: float, y: float) -> Room | None:
        for r in self.rooms:
            if r.contains(x, y):
                return r
        return None


@dataclass(frozen=True)
class JointSpec:
    """One joint of an articulated receptacle.

    ``kind`` is ``"revolute"`` (a door, limits in radians; positive opens outward) or
    ``"prismatic"`` (a drawer, limits in metres; positive slides out of the front). ``link`` names
    the moving link (door or drawer) that the joint drives.
    """

    name: str
    kind: Literal["revolute", "prismatic"]
    link: str
    lower: float
    upper: float


@dataclass(frozen=True)
class SurfaceSpec:
    """A flat place inside or on a receptacle where objects can rest.

    Given in the receptacle's local frame: centre ``(cx, cy)``, half extents ``(hx, hy)``, height
    ``z`` of the resting plane above the floor; ``max_height`` the free height above it. ``link`` is the receptacle link that carries it
    (``"body"`` for the carcass, or a drawer link that moves with its joint). ``enclosed`` is true
    for a surface hidden when the receptacle is closed; ``joint`` names the joint that opens it.
    """

    id: str
    cx: float
    cy: float
    hx: float
    hy: float
    z: float
    link: str = "body"
    enclosed: bool = False
    joint: str | None = None
    max_height: float = 0.6
    """Free height above the surface (to the shelf or top above it), metres."""


@dataclass(frozen=True)
class ReceptacleSpec:
    """A piece of furniture that holds objects: static or articulated.

    ``size`` = (width along local x, depth along local y, height), metres.
    """

    id: str
    category: str
    room: str
    pose: Pose2D
    size: tuple[float, float, float]
    surfaces: tuple[SurfaceSpec, ...]
    joints: tuple[JointSpec, ...] = ()

    @property
    def articulated(self) -> bool:
        return bool(self.joints)

    def surface(self, surface_id: str) -> SurfaceSpec:
        for s in self.surfaces:
            if s.id == surface_id:
                return s
        raise KeyError(f"receptacle {self.id} has no surface {surface_id!r}")

    def joint(self, name: str) -> JointSpec:
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(f"receptacle {self.id} has no joint {name!r}")


@dataclass(frozen=True)
class Placement:
    """Where an object rests: on ``surface_id`` of ``receptacle_id``.

    ``position`` is the world position of the object's box centre with every joint closed;
    ``yaw`` its heading. For objects on a drawer the receptacle-relative position is what counts.
    """

    receptacle_id: str
    surface_id: str
    position: tuple[float, float, float]
    yaw: float = 0.0


@dataclass(frozen=True)
class ObjectSpec:
    """A small object to be rearranged.

    ``size`` = (x, y, z) extents of its box in its own frame (metres); ``mass`` in kg.
    ``observability`` is how it starts in the current state: ``visible`` in the agent's first
    view, ``po`` (partially observable: out of view on some receptacle) or ``fo`` (inside a
    closed articulated receptacle). ``starts_inside_closed`` is true exactly for ``fo``.
    """

    id: str
    category: str
    size: tuple[float, float, float]
    mass: float
    goal: Placement
    current: Placement
    observability: Observability = "visible"
    starts_inside_closed: bool = False

    @property
    def misplaced(self) -> bool:
        return self.goal.receptacle_id != self.current.receptacle_id or _dist3(
            self.goal.position, self.current.position) > 0.10


def _dist3(a, b) -> float:
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)))


@dataclass(frozen=True)
class EpisodeTags:
    """Counts the benchmark claims about an episode (the generator verifies each)."""

    n_objects: int
    n_visible: int
    n_po: int
    n_fo: int
    n_swap_pairs: int
    n_blocked: int


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode: apartment layout, receptacles, objects (goal + current), agent start, tags."""

    episode_id: str
    split: str
    seed: int
    layout: Layout
    receptacles: tuple[ReceptacleSpec, ...]
    objects: tuple[ObjectSpec, ...]
    agent_start: Pose2D
    tags: EpisodeTags
    schema: str = SCHEMA
    generator: dict[str, str] = field(default_factory=dict)

    def __post_init__(self):
        if self.schema != SCHEMA:
            raise ValueError(f"unsupported schema {self.schema!r} (this version reads {SCHEMA!r})")
        rec_ids = [r.id for r in self.receptacles]
        if len(set(rec_ids)) != len(rec_ids):
            raise ValueError("duplicate receptacle ids")
        obj_ids = [o.id for o in self.objects]
        if len(set(obj_ids)) != len(obj_ids):
            raise ValueError("duplicate object ids")
        room_ids = {r.id for r in self.layout.rooms}
        recs = {r.id: r for r in self.receptacles}
        for r in self.receptacles:
            if r.room not in room_ids:
                raise ValueError(f"receptacle {r.id} is in unknown room {r.room!r}")
            joint_names = {j.name for j in r.joints}
            for s in r.surfaces:
                if s.joint is not None and s.joint not in joint_names:
                    raise ValueError(f"surface {r.id}/{s.id} names unknown joint {s.joint!r}")
        for o in self.objects:
            for which, p in (("goal", o.goal), ("current", o.current)):
                if p.receptacle_id not in recs:
                    raise ValueError(f"object {o.id} {which} is on unknown receptacle {p.receptacle_id!r}")
                recs[p.receptacle_id].surface(p.surface_id)
            if o.starts_inside_closed != (o.observability == "fo"):
                raise ValueError(f"object {o.id}: starts_inside_closed must be true exactly for 'fo'")

    # ---------------------------------------------------------------- lookup helpers
    def receptacle(self, receptacle_id: str) -> ReceptacleSpec:
        for r in self.receptacles:
            if r.id == receptacle_id:
                return r
        raise KeyError(f"unknown receptacle {receptacle_id!r}")

    def object(self, object_id: str) -> ObjectSpec:
        for o in self.objects:
            if o.id == object_id:
                return o
        raise KeyError(f"unknown object {object_id!r}")

    # ---------------------------------------------------------------- JSON
    def to_dict(self) -> dict:
        d = to_jsonable(self)
        # schema first, for humans reading the file
        return {"schema": d.pop("schema"), **d}

    def to_json(self, indent: int | None = 1) -> str:
        return json.dumps(self.to_dict(), indent=indent, sort_keys=False) + "\n"

    @classmethod
    def from_dict(cls, data: dict, source: str = "<dict>") -> EpisodeSpec:
        if not isinstance(data, dict):
            raise EpisodeSpecError(source, "", "a JSON object", data)
        schema = data.get("schema")
        if schema != SCHEMA:
            raise EpisodeSpecError(source, "schema", repr(SCHEMA), schema)
        try:
            return from_jsonable(cls, data, source)
        except EpisodeSpecError:
            raise
        except ContractError as exc:
            raise EpisodeSpecError(exc.source, exc.field, exc.expected) from None

    @classmethod
    def from_json(cls, text: str, source: str = "<string>") -> EpisodeSpec:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise EpisodeSpecError(source, "", f"valid JSON ({exc.msg} at line {exc.lineno} column {exc.colno})") from None
        return cls.from_dict(data, source)


def load_episode(path: str | Path) -> EpisodeSpec:
    """Read an EpisodeSpec JSON file; raises :class:`EpisodeSpecError` naming file and field."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise EpisodeSpecError(str(p), "", f"a readable file ({exc.strerror})") from None
    return EpisodeSpec.from_json(text, str(p))


def save_episode(spec: EpisodeSpec, path: str | Path) -> Path:
    """Write ``spec`` as JSON (deterministic bytes for the same spec)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(spec.to_json())
    return p
