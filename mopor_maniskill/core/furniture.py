"""Procedural receptacle geometry: boxes per link, joints and resting surfaces.

Pure numpy, no simulator. The scene builder in ``tasks/`` turns a :class:`FurnitureModel` into
SAPIEN actors / articulations; the episode generator reads its surfaces. All coordinates are in
the receptacle's local frame (see :mod:`mopor_maniskill.core.episode`: x = width, y = depth,
front faces -y, z up from the floor).

Joint conventions (checked by the sim tests): a revolute door's positive angle swings it out of
the front; a prismatic drawer's positive travel slides it out of the front.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from .episode import JointSpec, SurfaceSpec

PANEL = 0.02  # panel thickness, m
__all__ = ["FURNITURE_KINDS", "BoxPart", "FurnitureModel", "JointModel", "build_furniture"]


@dataclass(frozen=True)
class BoxPart:
    """An axis-aligned box in the receptacle frame: centre, half extents and a colour role."""

    center: tuple[float, float, float]
    half: tuple[float, float, float]
    role: str = "body"  # body | door | drawer | handle | cushion | top | basin


@dataclass(frozen=True)
class JointModel:
    """A joint between ``parent`` and ``child`` links.

    ``origin`` is the joint position in the receptacle frame; ``axis`` its direction, one of
    ``+x -x +y -y +z -z``. The moving link's geometry is given in the receptacle frame at q = 0.
    """

    name: str
    kind: Literal["revolute", "prismatic"]
    parent: str
    child: str
    origin: tuple[float, float, float]
    axis: str
    lower: float
    upper: float


@dataclass(frozen=True)
class FurnitureModel:
    """Links (name -> boxes), joints and resting surfaces of one receptacle."""

    links: dict[str, tuple[BoxPart, ...]]
    joints: tuple[JointModel, ...]
    surfaces: tuple[SurfaceSpec, ...]

    def joint_specs(self) -> tuple[JointSpec, ...]:
        return tuple(JointSpec(j.name, j.kind, j.child, j.lower, j.upper) for j in self.joints)


def _box(x0, x1, y0, y1, z0, z1, role="body") -> BoxPart:
    return BoxPart(((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2),
                   ((x1 - x0) / 2, (y1 - y0) / 2, (z1 - z0) / 2), role)


def _table(w, d, h, top=0.04, leg=0.05):
    hx, hy = w / 2, d / 2
    parts = [_box(-hx, hx, -hy, hy, h - top, h, "top")]
    for sx in (-1, 1):
        for sy in (-1, 1):
            cx, cy = sx * (hx - leg), sy * (hy - leg)
            parts.append(_box(cx - leg / 2, cx + leg / 2, cy - leg / 2, cy + leg / 2, 0, h - top))
    surf = SurfaceSpec("top", 0.0, 0.0, hx - 0.03, hy - 0.03, h)
    return FurnitureModel({"body": tuple(parts)}, (), (surf,))


def _solid(w, d, h, role="body"):
    hx, hy = w / 2, d / 2
    return FurnitureModel({"body": (_box(-hx, hx, -hy, hy, 0, h, role),)}, (),
                          (SurfaceSpec("top", 0.0, 0.0, hx - 0.03, hy - 0.03, h),))


def _sofa(w, d, h, seat_h=0.45, arm=0.15):
    hx, hy = w / 2, d / 2
    back_d = 0.2
    parts = [
        _box(-hx, hx, -hy, hy, 0, seat_h - 0.1),
        _box(-hx + arm, hx - arm, -hy, hy - back_d, seat_h - 0.1, seat_h, "cushion"),
        _box(-hx, hx, hy - back_d, hy, 0, h),
        _box(-hx, -hx + arm, -hy, hy - back_d, 0, seat_h + 0.15),
        _box(hx - arm, hx, -hy, hy - back_d, 0, seat_h + 0.15),
    ]
    surf = SurfaceSpec("seat", 0.0, -back_d / 2, hx - arm - 0.03, (d - back_d) / 2 - 0.03, seat_h)
    return FurnitureModel({"body": tuple(parts)}, (), (surf,))


def _bed(w, d, h, mattress=0.22):
    hx, hy = w / 2, d / 2
    parts = [
        _box(-hx, hx, -hy, hy, 0, h - mattress),
        _box(-hx, hx, -hy, hy - 0.08, h - mattress, h, "cushion"),
        _box(-hx, hx, hy - 0.08, hy, 0, h + 0.45),
    ]
    return FurnitureModel({"body": tuple(parts)}, (),
                          (SurfaceSpec("top", 0.0, -0.04, hx - 0.08, hy - 0.15, h),))


def _carcass(w, d, h, plinth=0.0):
    """Open-front box: bottom, top, sides, back (front at -y is open)."""
    hx, hy, t = w / 2, d / 2, PANEL
    return [
        _box(-hx, hx, -hy, hy, plinth, plinth + t),          # bottom
        _box(-hx, hx, -hy, hy, h - t, h),                    # top
        _box(-hx, -hx + t, -hy, hy, plinth, h),              # left
        _box(hx - t, hx, -hy, hy, plinth, h),                # right
        _box(-hx, hx, hy - t, hy, plinth, h),                # back
    ] + ([_box(-hx, hx, -hy, hy, 0, plinth)] if plinth > 0 else [])


def _shelf_levels(h, n, z0):
    step = (h - PANEL - z0) / n
    return [z0 + i * step for i in range(n)]


def _open_shelf(w, d, h, n_shelves=3):
    hx, hy, t = w / 2, d / 2, PANEL
    parts = _carcass(w, d, h, plinth=0.05)
    levels = _shelf_levels(h, n_shelves, 0.05 + t)
    surfaces = []
    for i, z in enumerate(levels):
        if i > 0:
            parts.append(_box(-hx + t, hx - t, -hy, hy - t, z - t, z))
        top = levels[i + 1] - t if i + 1 < len(levels) else h - t
        surfaces.append(SurfaceSpec(f"shelf_{i}", 0.0, -t / 2, hx - t - 0.03, hy - t - 0.03, z,
                                    max_height=round(top - z - 0.02, 3)))
    surfaces.append(SurfaceSpec("top", 0.0, 0.0, hx - 0.03, hy - 0.03, h))
    return FurnitureModel({"body": tuple(parts)}, (), tuple(surfaces))


def _cabinet(w, d, h, n_doors=1, n_shelves=2, plinth=0.05):
    """Closed carcass with revolute doors on the front and fixed inner shelves."""
    hx, hy, t = w / 2, d / 2, PANEL
    parts = _carcass(w, d, h, plinth)
    levels = _shelf_levels(h, n_shelves, plinth + t)
    surfaces = []
    links: dict[str, tuple[BoxPart, ...]] = {}
    joints = []
    door_w = w / n_doors
    door_names = []
    for k in range(n_doors):
        name = f"door_{k}"
        door_names.append(name)
        x0 = -hx + k * door_w
        x1 = x0 + door_w
        # door panel in front of the carcass opening, slightly proud of the front face
        y0, y1 = -hy - t, -hy
        hinge_left = (k == 0)  # first door hinged on the left, second on the right
        gap = 0.002
        door = _box(x0 + gap, x1 - gap, y0, y1, plinth + gap, h - gap, "door")
        hz = (plinth + h) / 2
        if hinge_left:
            hx_hinge = x0
            handle = _box(x1 - 0.06, x1 - 0.04, y0 - 0.03, y0, hz - 0.08, hz + 0.08, "handle")
            axis = "-z"
        else:
            hx_hinge = x1
            handle = _box(x0 + 0.04, x0 + 0.06, y0 - 0.03, y0, hz - 0.08, hz + 0.08, "handle")
            axis = "+z"
        links[name] = (door, handle)
        joints.append(JointModel(f"{name}_joint", "revolute", "body", name, (hx_hinge, y0, hz), axis, 0.0, 1.75))
    opener = joints[0].name
    for i, z in enumerate(levels):
        if i > 0:
            parts.append(_box(-hx + t, hx - t, -hy, hy - t, z - t, z))
        top = levels[i + 1] - t if i + 1 < len(levels) else h - t
        surfaces.append(SurfaceSpec(f"inside_{i}", 0.0, -t / 2, hx - t - 0.04, hy - t - 0.04, z,
                                    "body", True, opener, round(top - z - 0.02, 3)))
    surfaces.append(SurfaceSpec("top", 0.0, 0.0, hx - 0.03, hy - 0.03, h))
    links = {"body": tuple(parts), **links}
    return FurnitureModel(links, tuple(joints), tuple(surfaces))


def _drawers(w, d, h, n_drawers=3, plinth=0.05):
    """Carcass with prismatic drawers stacked on the front."""
    hx, hy, t = w / 2, d / 2, PANEL
    parts = _carcass(w, d, h, plinth)
    links: dict[str, tuple[BoxPart, ...]] = {"body": tuple(parts)}
    joints, surfaces = [], []
    inner_h = h - plinth - 2 * t
    dh = inner_h / n_drawers
    gap = 0.004
    body = list(parts)
    for k in range(n_drawers):
        name = f"drawer_{k}"
        z0 = plinth + t + k * dh + gap
        z1 = z0 + dh - 2 * gap
        ix0, ix1 = -hx + t + gap, hx - t - gap
        iy0, iy1 = -hy, hy - t - gap
        # a low drawer box (so an opened drawer can be seen into from head height); a fixed
        # rail on the carcass closes the front above it, so a closed drawer shows nothing
        front_h = min(z1 - z0, 0.16)
        wall_h = front_h - 0.02
        box_parts = (
            _box(ix0, ix1, iy0 - t, iy0, z0, z0 + front_h, "drawer"),       # front panel
            _box(ix0, ix1, iy0, iy1, z0, z0 + t, "body"),                   # bottom
            _box(ix0, ix0 + t, iy0, iy1, z0, z0 + wall_h, "body"),          # left wall
            _box(ix1 - t, ix1, iy0, iy1, z0, z0 + wall_h, "body"),          # right wall
            _box(ix0, ix1, iy1 - t, iy1, z0, z0 + wall_h, "body"),          # back wall
            _box(-0.06, 0.06, iy0 - t - 0.03, iy0 - t, z0 + front_h / 2 - 0.01, z0 + front_h / 2 + 0.01, "handle"),
        )
        if z1 - z0 > front_h + 1e-6:
            body.append(_box(-hx + t, hx - t, iy0 - t, iy0, z0 + front_h, z1 + gap, "drawer"))
        links[name] = box_parts
        travel = 0.8 * (iy1 - iy0)
        joints.append(JointModel(f"{name}_joint", "prismatic", "body", name, (0.0, iy0, (z0 + z1) / 2), "-y", 0.0, travel))
        surfaces.append(SurfaceSpec(f"{name}_inside", 0.0, (iy0 + iy1) / 2, (ix1 - ix0) / 2 - t - 0.03,
                                    (iy1 - iy0) / 2 - t - 0.03, z0 + t, name, True, f"{name}_joint",
                                    round(front_h - t - 0.015, 3)))
    links["body"] = tuple(body)
    surfaces.append(SurfaceSpec("top", 0.0, 0.0, hx - 0.03, hy - 0.03, h))
    return FurnitureModel(links, tuple(joints), tuple(surfaces))


def _toilet(w, d, h):
    hx, hy = w / 2, d / 2
    tank_d = 0.2
    parts = [
        _box(-hx * 0.8, hx * 0.8, -hy, hy - tank_d, 0, 0.42),
        _box(-hx, hx, hy - tank_d, hy, 0, h),
    ]
    return FurnitureModel({"body": tuple(parts)}, (),
                          (SurfaceSpec("tank", 0.0, hy - tank_d / 2, hx - 0.03, tank_d / 2 - 0.03, h),))


def _tub(w, d, h):
    hx, hy, t = w / 2, d / 2, 0.06
    parts = [
        _box(-hx, hx, -hy, hy, 0, 0.1, "basin"),
        _box(-hx, -hx + t, -hy, hy, 0, h), _box(hx - t, hx, -hy, hy, 0, h),
        _box(-hx, hx, -hy, -hy + t, 0, h), _box(-hx, hx, hy - t, hy, 0, h),
    ]
    return FurnitureModel({"body": tuple(parts)}, (),
                          (SurfaceSpec("basin", 0.0, 0.0, hx - t - 0.04, hy - t - 0.04, 0.1),))


def _vanity(w, d, h):
    """Sink counter: a solid counter with a basin inset at the front-centre and a counter surface."""
    hx, hy = w / 2, d / 2
    parts = [_box(-hx, hx, -hy, hy, 0, h), _box(-0.2, 0.2, -hy + 0.05, hy - 0.15, h, h + 0.01, "basin")]
    surfaces = (SurfaceSpec("counter_left", -hx / 2 - 0.1, 0.0, max(hx / 2 - 0.15, 0.05), hy - 0.05, h),
                SurfaceSpec("counter_right", hx / 2 + 0.1, 0.0, max(hx / 2 - 0.15, 0.05), hy - 0.05, h))
    return FurnitureModel({"body": tuple(parts)}, (), surfaces)


FURNITURE_KINDS = {
    "table": _table, "solid": _solid, "sofa": _sofa, "bed": _bed, "open_shelf": _open_shelf,
    "cabinet": _cabinet, "drawers": _drawers, "toilet": _toilet, "tub": _tub, "vanity": _vanity,
}


def build_furniture(kind: str, size: tuple[float, float, float], **params) -> FurnitureModel:
    """Build the geometry of a receptacle of ``kind`` (a key of :data:`FURNITURE_KINDS`)."""
    if kind not in FURNITURE_KINDS:
        raise KeyError(f"unknown furniture kind {kind!r}; known: {sorted(FURNITURE_KINDS)}")
    w, d, h = size
    return FURNITURE_KINDS[kind](w, d, h, **params)
