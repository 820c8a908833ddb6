"""Labelled egocentric frames for training and evaluating the learned segmenter.

For one episode loaded in a MoPOR-Rearrange-v1 env, both phases (goal, current) are rendered
from viewpoints like the ones the skills use: spins at room centres, stands in front of (and
beside) every receptacle looking at it, looks at objects from reaching and search distances,
and random free poses. In each phase a random share of the articulated receptacles is opened
(by their joint drives, the physics settling the objects on drawers). The base is placed at
each pose directly (no driving: only the frame matters). Each frame's targets come from the
simulator's segmentation through :func:`mopor_maniskill.perception.classes.label_map`: that is
labelling training data, which is what the segment table may be used for here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mopor_maniskill.core.navgrid import M2D
from mopor_maniskill.perception import CameraFrame
from mopor_maniskill.perception.classes import instance_map, label_map

from . import motion
from .scene import stand_candidates

__all__ = ["LabelledFrames", "ViewPlan", "episode_frames", "view_poses"]


@dataclass(frozen=True)
class ViewPlan:
    """How many views of each kind one phase of an episode gets."""

    spin_headings: int = 6
    """Views per room centre (evenly spread headings, random start)."""
    per_receptacle: int = 1
    """Views of each receptacle from a stand point at a random distance in front or beside it."""
    per_object: int = 1
    """Views of each object from a random free point 0.6-2.5 m away."""
    random_views: int = 10
    """Views from uniformly random free poses."""
    open_probability: float = 0.5
    """Each articulated receptacle is opened in a phase with this probability."""
    settle_steps: int = 40
    """Control steps the joints get to open (objects on drawers ride with them)."""


@dataclass(frozen=True, eq=False)
class LabelledFrames:
    """Frames of one episode: ``rgb`` (N, H, W, 3) uint8, ``depth`` (N, H, W) float16 metres,
    ``label`` (N, H, W) uint8 classes, ``instance`` (N, H, W) uint16 codes (objects 1..n in
    episode order, receptacles 1000 + index), ``intrinsic`` (N, 3, 3), ``extrinsic`` (N, 3, 4),
    ``phase`` (N,) 0 goal / 1 current."""

    rgb: np.ndarray
    depth: np.ndarray
    label: np.ndarray
    instance: np.ndarray
    intrinsic: np.ndarray
    extrinsic: np.ndarray
    phase: np.ndarray


def _free(grid: M2D, xy) -> bool:
    return bool(grid.is_free(np.asarray(xy, dtype=float)))


def _facing(rng, stand, face, jitter_rad: float = 0.12) -> tuple[float, float, float]:
    yaw = math.atan2(face[1] - stand[1], face[0] - stand[0]) + float(rng.normal(0.0, jitter_rad))
    return (float(stand[0]), float(stand[1]), yaw)


def view_poses(spec, grid: M2D, rng: np.random.Generator, plan: ViewPlan,
               object_xy: dict[str, np.ndarray]) -> list[tuple[float, float, float]]:
    """Base poses (x, y, yaw) for one phase; every pose stands on a free cell of ``grid``."""
    poses: list[tuple[float, float, float]] = []
    for room in spec.layout.rooms:
        c = ((room.x0 + room.x1) / 2 + rng.uniform(-0.3, 0.3), (room.y0 + room.y1) / 2 + rng.uniform(-0.3, 0.3))
        if _free(grid, c):
            start = rng.uniform(0, 2 * math.pi)
            poses += [(float(c[0]), float(c[1]), start + 2 * math.pi * k / plan.spin_headings)
                      for k in range(plan.spin_headings)]
    for rec in spec.receptacles:
        for _ in range(plan.per_receptacle):
            dist = float(rng.uniform(0.45, 1.8))
            cands = [s for s, _f in stand_candidates(rec, None, dist, front_only=False) if _free(grid, s)]
            if not cands:
                continue
            stand = cands[0] if rng.random() < 0.5 else cands[int(rng.integers(len(cands)))]
            face = rec.pose.transform(rng.uniform(-0.35, 0.35) * rec.size[0], rng.uniform(-0.3, 0.3) * rec.size[1])
            poses.append(_facing(rng, stand, face))
    for xy in object_xy.values():
        for _ in range(plan.per_object):
            for _try in range(20):
                r, a = rng.uniform(0.6, 2.5), rng.uniform(0, 2 * math.pi)
                stand = (float(xy[0] + r * math.cos(a)), float(xy[1] + r * math.sin(a)))
                if _free(grid, stand):
                    poses.append(_facing(rng, stand, xy, 0.2))
                    break
    rows, cols = np.nonzero(grid.free)
    if len(rows):
        pick = rng.integers(len(rows), size=plan.random_views)
        pts = grid.cell_to_world(np.stack([rows[pick], cols[pick]], axis=1))
        poses += [(float(p[0]), float(p[1]), float(rng.uniform(-math.pi, math.pi))) for p in pts]
    return poses


def _open_some(env, rng, plan: ViewPlan) -> None:
    u = env.unwrapped
    opened = False
    for rec in u.episode_spec.receptacles:
        if rec.articulated and rng.random() < plan.open_probability:
            for j in rec.joints:
                if rng.random() < 0.7:
                    u.set_receptacle_open(rec.id, float(rng.uniform(0.5, 1.0)), joint=j.name)
                    opened = True
    if opened:
        motion.hold(env, plan.settle_steps)


def _place_base(env, pose) -> None:
    art = env.unwrapped.agent.robot._objs[0]
    art.qpos = np.asarray(pose, dtype=np.float32)
    art.qvel = np.zeros(3, dtype=np.float32)


def episode_frames(env, rng: np.random.Generator, plan: ViewPlan = ViewPlan()) -> LabelledFrames:
    """Render the labelled frames of both phases of the episode loaded in ``env`` (a
    MoPOR-Rearrange-v1 env with ``obs_mode="rgb+depth+segmentation"``, ``pd_base_pos``)."""
    u = env.unwrapped
    spec = u.episode_spec
    grid = M2D.from_episode(spec)
    codes = {("object", o.id): i + 1 for i, o in enumerate(spec.objects)}
    codes |= {("receptacle", r.id): 1000 + i for i, r in enumerate(spec.receptacles)}
    out: dict[str, list] = {k: [] for k in ("rgb", "depth", "label", "instance", "intrinsic", "extrinsic", "phase")}
    for phase_i, phase in enumerate(("goal", "current")):
        env.reset(options={"phase": phase})
        u.render_sensors_on_step = False
        _open_some(env, rng, plan)
        table = u.segment_table
        for pose in view_poses(spec, grid, rng, plan, u.object_positions()):
            _place_base(env, pose)
            f = CameraFrame.from_obs(u.get_obs())
            if f.rgb is None:
                raise ValueError("episode_frames needs obs_mode with rgb (rgb+depth+segmentation)")
            out["rgb"].append(np.asarray(f.rgb, dtype=np.uint8))
            out["depth"].append(f.depth_m.astype(np.float16))
            out["label"].append(label_map(f.segmentation, table))
            out["instance"].append(instance_map(f.segmentation, table, codes))
            out["intrinsic"].append(f.intrinsic.astype(np.float32))
            out["extrinsic"].append(f.extrinsic.astype(np.float32))
            out["phase"].append(phase_i)
    return LabelledFrames(**{k: np.stack(v) if k != "phase" else np.asarray(v, dtype=np.uint8)
                             for k, v in out.items()})
