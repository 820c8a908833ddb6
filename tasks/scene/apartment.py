"""Build an EpisodeSpec's apartment in SAPIEN: floors, walls, receptacles, objects.

Follows ManiSkill's SceneBuilder split: :meth:`ApartmentSceneBuilder.build` creates every
actor and articulation once per episode layout (slow), :meth:`initialize` places objects and
closes every joint for the goal or current phase (fast).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import sapien
import torch
from mani_skill.utils.structs.pose import Pose
from mopor_maniskill.tasks.assets.real import SURFACE_FIT_CATEGORIES, RealAssetLibrary

from mopor_maniskill.core.episode import EpisodeSpec, ReceptacleSpec
from mopor_maniskill.core.furniture import BoxPart, FurnitureModel, build_furniture
from mopor_maniskill.core.object_catalog import object_category
from mopor_maniskill.core.receptacle_catalog import receptacle_category
from mopor_maniskill.core.walls import wall_segments

AssetTier = Literal["primitive", "real"]

ROOM_FLOOR_COLORS = {
    "living_room": (0.78, 0.70, 0.58), "kitchen": (0.82, 0.82, 0.80), "bedroom": (0.70, 0.62, 0.55),
    "bathroom": (0.75, 0.82, 0.85), "dining_room": (0.74, 0.66, 0.55), "office": (0.66, 0.66, 0.70),
    "hallway": (0.72, 0.70, 0.66), "laundry_room": (0.80, 0.80, 0.84), "kids_room": (0.80, 0.74, 0.62),
    "storage_room": (0.70, 0.70, 0.70),
}
ROLE_SHADE = {"body": 1.0, "door": 0.92, "drawer": 0.92, "handle": 0.35, "cushion": 1.1, "top": 0.95, "basin": 1.15}
KIND_COLORS = {
    "table": (0.55, 0.38, 0.22), "solid": (0.85, 0.83, 0.78), "sofa": (0.35, 0.42, 0.55), "bed": (0.62, 0.48, 0.36),
    "open_shelf": (0.60, 0.45, 0.30), "cabinet": (0.86, 0.84, 0.80), "drawers": (0.70, 0.55, 0.40),
    "toilet": (0.95, 0.95, 0.95), "tub": (0.95, 0.95, 0.97), "vanity": (0.90, 0.90, 0.88),
}
FRIDGE_COLOR = (0.92, 0.93, 0.95)
AXIS_QUAT = {  # rotation taking the joint frame's x-axis onto the named axis (wxyz)
    "+x": (1.0, 0.0, 0.0, 0.0), "-x": (0.0, 0.0, 0.0, 1.0),
    "+y": (math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)), "-y": (math.sqrt(0.5), 0.0, 0.0, -math.sqrt(0.5)),
    "+z": (math.sqrt(0.5), 0.0, -math.sqrt(0.5), 0.0), "-z": (math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0),
}


_FURNITURE_PHYS = None


def _furniture_phys():
    global _FURNITURE_PHYS
    if _FURNITURE_PHYS is None:
        _FURNITURE_PHYS = sapien.physx.PhysxMaterial(static_friction=1.0, dynamic_friction=0.9, restitution=0.0)
    return _FURNITURE_PHYS


def yaw_quat(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


@dataclass(frozen=True)
class SegmentInfo:
    """What a segmentation id denotes: ``kind`` in object / receptacle / wall / floor / agent."""

    kind: str
    id: str
    category: str
    room: str


def _material(rgb, roughness=0.7):
    return sapien.render.RenderMaterial(base_color=[*rgb, 1.0], roughness=roughness, metallic=0.0)


def _shade(rgb, k):
    return tuple(min(1.0, c * k) for c in rgb)


class ApartmentSceneBuilder:
    """Creates the SAPIEN entities of an :class:`EpisodeSpec` and places them per phase."""

    def __init__(self, env, spec: EpisodeSpec, asset_tier: AssetTier = "primitive"):
        self.env = env
        self.spec = spec
        self.asset_tier = asset_tier
        self.objects: dict[str, object] = {}        # object id -> Actor
        self.receptacles: dict[str, object] = {}    # receptacle id -> Actor | Articulation
        self.models: dict[str, FurnitureModel] = {}
        self.walls: list = []
        self.floors: list = []
        self._real = None
        if asset_tier == "real":
            self._real = RealAssetLibrary()  # raises MissingRealAssetsError with instructions
        elif asset_tier != "primitive":
            raise ValueError(f"unknown asset_tier {asset_tier!r}; use 'primitive' or 'real'")

    # ------------------------------------------------------------------ build
    def build(self) -> None:
        scene = self.env.scene
        lay = self.spec.layout
        for room in lay.rooms:
            b = scene.create_actor_builder()
            hx, hy = (room.x1 - room.x0) / 2, (room.y1 - room.y0) / 2
            b.add_box_collision(half_size=[hx, hy, 0.05])
            b.add_box_visual(half_size=[hx, hy, 0.05], material=_material(ROOM_FLOOR_COLORS.get(room.type, (0.7, 0.7, 0.7)), 0.9))
            b.initial_pose = sapien.Pose(p=[room.center[0], room.center[1], -0.05])
            self.floors.append(b.build_static(name=f"floor:{room.id}"))
        t, h = lay.wall_thickness, lay.wall_height
        wall_mat = _material((0.93, 0.92, 0.89), 0.9)
        for k, seg in enumerate(wall_segments(lay)):
            length = seg.hi - seg.lo
            half = [length / 2, t / 2, h / 2] if seg.axis == "x" else [t / 2, length / 2, h / 2]
            mid = (seg.lo + seg.hi) / 2
            p = [mid, seg.coord, h / 2] if seg.axis == "x" else [seg.coord, mid, h / 2]
            b = scene.create_actor_builder()
            b.add_box_collision(half_size=half)
            b.add_box_visual(half_size=half, material=wall_mat)
            b.initial_pose = sapien.Pose(p=p)
            self.walls.append(b.build_static(name=f"wall:{k}"))
        for rec in self.spec.receptacles:
            self._build_receptacle(rec)
        for obj in self.spec.objects:
            self._build_object(obj)

    def _build_receptacle(self, rec: ReceptacleSpec) -> None:
        cat = receptacle_category(rec.category)
        model = build_furniture(cat.kind, rec.size, **cat.params)
        self.models[rec.id] = model
        base_rgb = FRIDGE_COLOR if rec.category == "fridge" else KIND_COLORS.get(cat.kind, (0.7, 0.7, 0.7))
        pose = sapien.Pose(p=[rec.pose.x, rec.pose.y, 0.0], q=yaw_quat(rec.pose.yaw))
        scene = self.env.scene
        if not model.joints:
            b = scene.create_actor_builder()
            real_visual = self._real_furniture_visual(rec)
            for part in model.links["body"]:
                b.add_box_collision(pose=sapien.Pose(p=list(part.center)), half_size=list(part.half),
                                    material=_furniture_phys())
                if real_visual is None:
                    b.add_box_visual(pose=sapien.Pose(p=list(part.center)), half_size=list(part.half),
                                     material=_material(_shade(base_rgb, ROLE_SHADE.get(part.role, 1.0))))
            if real_visual is not None:
                b.add_visual_from_file(real_visual)
            b.initial_pose = pose
            self.receptacles[rec.id] = b.build_static(name=f"rec:{rec.id}")
            return
        ab = scene.create_articulation_builder()
        ab.initial_pose = pose
        links = {}
        body = ab.create_link_builder()
        body.set_name("body")
        self._add_parts(body, model.links["body"], base_rgb)
        links["body"] = body
        for j in model.joints:
            lb = ab.create_link_builder(links[j.parent])
            lb.set_name(j.child)
            lb.set_joint_name(j.name)
            frame = sapien.Pose(p=list(j.origin), q=list(AXIS_QUAT[j.axis]))
            lb.set_joint_properties(j.kind, limits=[[j.lower, j.upper]], pose_in_parent=frame,
                                    pose_in_child=frame, friction=0.0, damping=5.0)
            # child geometry is given in the receptacle frame; the child link frame equals it at q = 0
            self._add_parts(lb, model.links[j.child], base_rgb)
            links[j.child] = lb
        art = ab.build(name=f"rec:{rec.id}", fix_root_link=True)
        for j in model.joints:
            joint = art.joints_map[j.name]
            # the builder ignores the joint friction given above: PhysX keeps its default
            # coefficient (0.05), a Coulomb friction proportional to the joint's reaction load,
            # which stalled the heavy cantilevered doors and loaded drawers 5-23% short of their
            # drive targets (open and closed alike). Without it the drives reach their limits.
            for pj in joint._objs:
                pj.set_friction(0.0)
            # soft, well-damped drives: doors swing and drawers slide slowly enough that
            # contents ride along instead of sliding off
            if j.kind == "revolute":
                joint.set_drive_properties(stiffness=60.0, damping=30.0, force_limit=100.0)
            else:
                joint.set_drive_properties(stiffness=150.0, damping=120.0, force_limit=100.0)
            joint.set_drive_target(0.0)
        self.receptacles[rec.id] = art

    def _add_parts(self, lb, parts: tuple[BoxPart, ...], base_rgb) -> None:
        for part in parts:
            p = sapien.Pose(p=list(part.center))
            if part.role != "handle":
                lb.add_box_collision(pose=p, half_size=list(part.half), material=_furniture_phys())
            lb.add_box_visual(pose=p, half_size=list(part.half),
                              material=_material(_shade(base_rgb, ROLE_SHADE.get(part.role, 1.0))))

    def _real_furniture_visual(self, rec: ReceptacleSpec) -> str | None:
        if self._real is None:
            return None
        fit = "surface" if rec.category in SURFACE_FIT_CATEGORIES else "box"
        vis = self._real.furniture_visual(rec.category, rec.size, fit=fit)
        return None if vis is None else vis.path

    def _build_object(self, obj) -> None:
        cat = object_category(obj.category)
        sx, sy, sz = obj.size
        b = self.env.scene.create_actor_builder()
        mat = _material(cat.color, 0.5)
        phys = sapien.physx.PhysxMaterial(static_friction=1.0, dynamic_friction=0.9, restitution=0.0)
        volume = sx * sy * sz
        density = obj.mass / max(volume, 1e-6)
        b.add_box_collision(half_size=[sx / 2, sy / 2, sz / 2], material=phys, density=density)
        visual = None
        if self._real is not None and cat.ycb:
            vis = self._real.object_visual(obj.category, obj.size)  # None: no scan fits this size
            visual = None if vis is None else vis.path
        if visual is not None:
            b.add_visual_from_file(visual)
        elif cat.shape == "sphere":
            b.add_sphere_visual(radius=min(sx, sy, sz) / 2, material=mat)
        elif cat.shape == "cylinder" and sx > 1.5 * max(sy, sz):
            # a lying cylinder (a marker, a flashlight) runs along x, as SAPIEN's do; drawn upright
            # it was a 2 cm puck inside a 13 cm collision box and the exploration missed it
            b.add_cylinder_visual(radius=min(sy, sz) / 2, half_length=sx / 2, material=mat)
        elif cat.shape == "cylinder":
            # SAPIEN cylinders run along x: rotate them upright
            b.add_cylinder_visual(pose=sapien.Pose(q=[math.sqrt(0.5), 0, math.sqrt(0.5), 0]),
                                  radius=min(sx, sy) / 2, half_length=sz / 2, material=mat)
        else:
            b.add_box_visual(half_size=[sx / 2, sy / 2, sz / 2], material=mat)
        p = obj.goal.position
        b.initial_pose = sapien.Pose(p=list(p), q=yaw_quat(obj.goal.yaw))
        actor = b.build(name=f"obj:{obj.id}")
        self.objects[obj.id] = actor

    # ------------------------------------------------------------------ initialize
    def initialize(self, phase: Literal["goal", "current"]) -> None:
        """Close every joint and put every object at its goal or current placement."""
        for rec in self.spec.receptacles:
            ent = self.receptacles[rec.id]
            if rec.articulated:
                ent.set_qpos(torch.zeros((1, len(rec.joints))))
                ent.set_qvel(torch.zeros((1, len(rec.joints))))
                for j in rec.joints:
                    ent.joints_map[j.name].set_drive_target(0.0)
        for obj in self.spec.objects:
            pl = obj.goal if phase == "goal" else obj.current
            actor = self.objects[obj.id]
            p = torch.tensor([[pl.position[0], pl.position[1], pl.position[2] + 0.002]], dtype=torch.float32)
            q = torch.tensor([yaw_quat(pl.yaw)], dtype=torch.float32)
            actor.set_pose(Pose.create_from_pq(p, q))
            actor.set_linear_velocity(torch.zeros((1, 3)))
            actor.set_angular_velocity(torch.zeros((1, 3)))

    # ------------------------------------------------------------------ queries
    def segment_table(self) -> dict[int, SegmentInfo]:
        """Segmentation id -> what it denotes (every link of an articulated receptacle included)."""
        table: dict[int, SegmentInfo] = {}
        for oid, actor in self.objects.items():
            o = self.spec.object(oid)
            room = self.spec.receptacle(o.current.receptacle_id).room
            table[int(actor._objs[0].per_scene_id)] = SegmentInfo("object", oid, o.category, room)
        for rid, ent in self.receptacles.items():
            rec = self.spec.receptacle(rid)
            if rec.articulated:
                for link in ent.links:
                    table[int(link._objs[0].entity.per_scene_id)] = SegmentInfo("receptacle", rid, rec.category, rec.room)
            else:
                table[int(ent._objs[0].per_scene_id)] = SegmentInfo("receptacle", rid, rec.category, rec.room)
        for k, w in enumerate(self.walls):
            table[int(w._objs[0].per_scene_id)] = SegmentInfo("wall", f"wall:{k}", "wall", "")
        for f, room in zip(self.floors, self.spec.layout.rooms):
            table[int(f._objs[0].per_scene_id)] = SegmentInfo("floor", f"floor:{room.id}", "floor", room.id)
        return table

    def surface_link_pose(self, receptacle_id: str, surface_id: str) -> np.ndarray:
        """4x4 world pose of the link carrying a surface (the receptacle frame at q = 0)."""
        rec = self.spec.receptacle(receptacle_id)
        surf = rec.surface(surface_id)
        ent = self.receptacles[receptacle_id]
        if rec.articulated:
            link = ent.links_map[surf.link]
            return link.pose.to_transformation_matrix()[0].cpu().numpy()
        return ent.pose.to_transformation_matrix()[0].cpu().numpy()
