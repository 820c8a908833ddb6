"""Perception on synthetic frames: back-projection, detection modes and noise, fusion, errors, M^R."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mopor_maniskill.core.agent_model import camera_pose, intrinsics
from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.core.episode import Pose2D
from mopor_maniskill.core.receptacle_grid import SurfaceRect
from mopor_maniskill.core.world_model import ObjectEntry
from mopor_maniskill.perception import (
    CameraFrame,
    FrameError,
    PerceptionConfig,
    PerceptionError,
    SceneMemory,
    aabb_iou,
    backproject,
    box_from_points,
    clean_points,
    compare_entries,
    current_state,
    detect,
)

W = H = 64


def extrinsic_cv(base: Pose2D) -> np.ndarray:
    """World -> OpenCV camera (x right, y down, z forward) from the agent model's camera pose."""
    pos, R = camera_pose(base)  # columns: forward, left, up
    R_cw = np.stack([-R[:, 1], -R[:, 2], R[:, 0]], axis=1)
    return np.concatenate([R_cw.T, (-R_cw.T @ pos)[:, None]], axis=1)


def render_boxes(base: Pose2D, boxes: dict[int, Box3D], floor_id: int = 1):
    """Ray-cast a floor (z = 0) and axis-aligned boxes; returns depth (m) and segmentation."""
    K = intrinsics(W, H)
    E = extrinsic_cv(base)
    R, t = E[:, :3], E[:, 3]
    origin = -R.T @ t
    v, u = np.mgrid[0:H, 0:W]
    d_cam = np.stack([(u + 0.5 - K[0, 2]) / K[0, 0], (v + 0.5 - K[1, 2]) / K[1, 1], np.ones_like(u, float)], -1)
    d_world = d_cam @ R  # R^T d per pixel
    depth = np.zeros((H, W))
    seg = np.zeros((H, W), int)
    s_floor = np.where(d_world[..., 2] < 0, -origin[2] / np.minimum(d_world[..., 2], -1e-9), np.inf)
    best = s_floor.copy()
    seg[np.isfinite(best)] = floor_id
    for sid, b in boxes.items():
        lo = np.array(b.center) - np.array(b.size) / 2
        hi = np.array(b.center) + np.array(b.size) / 2
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (lo - origin) / d_world
            t2 = (hi - origin) / d_world
        tmin = np.nanmax(np.minimum(t1, t2), axis=-1)
        tmax = np.nanmin(np.maximum(t1, t2), axis=-1)
        hit = (tmax >= tmin) & (tmin > 0) & (tmin < best)
        best[hit] = tmin[hit]
        seg[hit] = sid
    ok = np.isfinite(best)
    depth[ok] = best[ok]  # ray parameter = camera z, since d_cam has z = 1
    return CameraFrame(depth, seg, K, E)


TABLE = {1: SimpleNamespace(kind="floor", id="floor:a", category="floor", room="a"),
         5: SimpleNamespace(kind="object", id="cup_0", category="cup", room="kitchen_0"),
         7: SimpleNamespace(kind="receptacle", id="kitchen_0/cab_0", category="cabinet", room="kitchen_0"),
         8: SimpleNamespace(kind="receptacle", id="kitchen_0/cab_0", category="cabinet", room="kitchen_0")}
BASE = Pose2D(0.0, 0.0, 0.0)
CUP = Box3D((1.6, 0.1, 0.06), (0.12, 0.12, 0.12))
CAB_BODY = Box3D((2.6, -0.5, 0.4), (0.5, 0.5, 0.8))
CAB_DOOR = Box3D((2.34, -0.5, 0.4), (0.02, 0.5, 0.8))


def test_backprojected_floor_and_box_points_lie_on_the_surfaces():
    f = render_boxes(BASE, {5: CUP})
    floor = backproject(f, f.segmentation == 1)
    assert len(floor) > 100 and np.abs(floor[:, 2]).max() < 1e-6
    cup = backproject(f, f.segmentation == 5)
    lo, hi = np.array(CUP.center) - 0.06, np.array(CUP.center) + 0.06
    assert len(cup) > 5 and np.all((cup >= lo - 1e-6) & (cup <= hi + 1e-6))
    assert np.allclose(f.camera_position, camera_pose(BASE)[0])


@settings(max_examples=40, deadline=None)
@given(st.floats(0, W - 1), st.floats(0, H - 1), st.floats(0.2, 10.0), st.floats(-math.pi, math.pi))
def test_backprojection_inverts_projection(u, v, z, yaw):
    base = Pose2D(1.0, -2.0, yaw)
    K, E = intrinsics(W, H), extrinsic_cv(base)
    depth = np.zeros((H, W))
    r, c = int(v), int(u)
    depth[r, c] = z
    p = backproject(CameraFrame(depth, np.zeros((H, W), int), K, E))
    assert p.shape == (1, 3)
    cam = E[:, :3] @ p[0] + E[:, 3]
    pix = K @ cam / cam[2]
    assert cam[2] == pytest.approx(z, rel=1e-9)
    assert pix[0] == pytest.approx(c + 0.5, abs=1e-6) and pix[1] == pytest.approx(r + 0.5, abs=1e-6)


def test_frame_rejects_mismatched_arrays():
    with pytest.raises(FrameError, match="segmentation shape"):
        CameraFrame(np.zeros((4, 4)), np.zeros((4, 5), int), np.eye(3), np.zeros((3, 4)))
    with pytest.raises(FrameError, match="intrinsic"):
        CameraFrame(np.zeros((4, 4)), np.zeros((4, 4), int), np.eye(4), np.zeros((3, 4)))


def test_gt_detection_merges_receptacle_links_and_uses_simulator_boxes():
    f = render_boxes(BASE, {5: CUP, 7: CAB_BODY, 8: CAB_DOOR})
    boxes = {"cup_0": CUP, "kitchen_0/cab_0": CAB_BODY}
    dets = detect(f, TABLE, PerceptionConfig(mode="gt"), gt_boxes=boxes)
    assert sorted((d.kind, d.instance_id) for d in dets) == [("object", "cup_0"), ("receptacle", "kitchen_0/cab_0")]
    cab = next(d for d in dets if d.kind == "receptacle")
    assert cab.pixels == int(np.isin(f.segmentation, [7, 8]).sum())
    assert next(d for d in dets if d.kind == "object").box == CUP
    with pytest.raises(PerceptionError, match="gt_boxes"):
        detect(f, TABLE, PerceptionConfig(mode="gt"))


def test_min_pixels_and_noise():
    f = render_boxes(BASE, {5: CUP})
    n = int((f.segmentation == 5).sum())
    assert detect(f, TABLE, PerceptionConfig(mode="rgbd", min_pixels=n + 1)) == []
    assert detect(f, TABLE, PerceptionConfig(mode="rgbd", miss_rate=1.0)) == []
    dets = detect(f, TABLE, PerceptionConfig(mode="rgbd", confusion_rate=1.0), labels=["cup", "book", "apple"])
    assert dets[0].label in ("book", "apple")
    rng = np.random.default_rng(3)
    kept = sum(len(detect(f, TABLE, PerceptionConfig(mode="rgbd", miss_rate=0.3), rng=rng)) for _ in range(200))
    assert 110 <= kept <= 170  # about 70% of 200
    with pytest.raises(PerceptionError, match="miss_rate"):
        PerceptionConfig(miss_rate=1.5)


def test_rgbd_fusion_boxes_the_object_from_two_views_and_votes_labels():
    cfg = PerceptionConfig(mode="rgbd")
    mem = SceneMemory(cfg)
    views = [Pose2D(0.0, 0.0, 0.05), Pose2D(1.6, 1.4, -math.pi / 2), Pose2D(0.4, 1.0, -0.6)]
    for k, base in enumerate(views):
        f = render_boxes(base, {5: CUP})
        dets = detect(f, TABLE, cfg)
        if k == 0:  # one confused view is outvoted
            dets = [type(d)(d.kind, d.instance_id, "book", d.room, d.pixels, d.points) for d in dets]
        mem.add(dets)
    (cup,) = mem.objects()
    assert cup.label == "cup" and cup.n_views == 3
    assert np.linalg.norm(np.subtract(cup.centroid, CUP.center)) < 0.04
    assert aabb_iou(cup.box, CUP) > 0.4


def test_a_towel_seen_only_from_the_front_is_completed_behind_its_front_face():
    """A towel on a shelf at eye level shows its front face only: the fused box centre is short of
    the truth by half the towel's depth (the seed-11 multi-20-po failures); completing it to the
    towel's footprint away from the camera recovers the centre."""
    towel = Box3D((1.3, 0.05, 1.3), (0.28, 0.24, 0.05))
    cfg = PerceptionConfig(mode="rgbd")
    mem = SceneMemory(cfg)
    for base in (Pose2D(0.0, 0.0, 0.0), Pose2D(0.0, 0.1, 0.0)):
        mem.add(detect(render_boxes(base, {5: towel}), TABLE, cfg))
    (seen,) = mem.objects()
    assert seen.viewpoint is not None and seen.viewpoint[0] < 0.1
    raw = np.subtract(seen.centroid[:2], towel.center[:2])
    assert raw[0] < -0.1  # the box is the front face: 14 cm short in depth
    done = np.subtract(seen.completed_centroid(towel.size[:2])[:2], towel.center[:2])
    assert np.linalg.norm(done) < 0.03
    # the lateral axis was seen edge-on (camera in front): it is not shifted
    assert seen.completed_centroid(towel.size[:2])[1] == pytest.approx(seen.centroid[1])


def test_completion_leaves_whole_boxes_and_simulator_boxes_alone():
    box = Box3D((1.0, 2.0, 0.5), (0.1, 0.2, 0.1))
    gt = ObjectEntry("cup_0", "cup", box.center, box)
    assert gt.completed_centroid((0.3, 0.3)) == gt.centroid  # no viewpoint: nothing to go on
    seen = ObjectEntry("cup_0", "cup", box.center, box, viewpoint=(0.0, 0.0, 1.3))
    assert seen.completed_centroid((0.1, 0.2)) == pytest.approx(seen.centroid)  # fully seen
    # seen diagonally from below-left: both hidden halves lie up and right
    c = seen.completed_centroid((0.3, 0.4))
    assert c[0] == pytest.approx(0.95 + 0.15) and c[1] == pytest.approx(1.9 + 0.2)


def test_outliers_do_not_inflate_the_box():
    rng = np.random.default_rng(0)
    pts = rng.uniform([-0.05, -0.05, 0.0], [0.05, 0.05, 0.1], size=(400, 3))
    noisy = np.concatenate([pts, [[0.8, 0.0, 0.05], [0.0, -0.9, 0.4]]])
    box = box_from_points(clean_points(noisy, PerceptionConfig(mode="rgbd")))
    assert max(box.size) < 0.12


def test_aabb_iou_and_comparison():
    a = Box3D((0, 0, 0), (1, 1, 1))
    assert aabb_iou(a, a) == pytest.approx(1.0)
    assert aabb_iou(a, Box3D((5, 0, 0), (1, 1, 1))) == 0.0
    assert aabb_iou(a, Box3D((0.5, 0, 0), (1, 1, 1))) == pytest.approx(0.5 / 1.5)
    ref = [ObjectEntry("a", "cup", (0, 0, 0), a), ObjectEntry("b", "book", (3, 0, 0), a.moved_to((3, 0, 0)))]
    est = [ObjectEntry("a", "mug", (0.1, 0, 0), a.moved_to((0.1, 0, 0)))]
    e = compare_entries(est, ref)
    assert e.missed == ("b",) and e.recall == 0.5 and e.wrong_labels == ("a",)
    assert e.mean_centroid_error_m == pytest.approx(0.1)


def test_current_state_splits_seen_and_unseen_and_marks_free_space():
    goal = [ObjectEntry("a", "cup", (0, 0, 0.55), Box3D((0, 0, 0.55), (0.1, 0.1, 0.1))),
            ObjectEntry("b", "book", (2, 0, 0.55), Box3D((2, 0, 0.55), (0.1, 0.1, 0.1)))]
    seen = [ObjectEntry("a", "cup", (0.3, 0, 0.55), Box3D((0.3, 0, 0.55), (0.1, 0.1, 0.1)))]
    table = SurfaceRect("t", "top", (0.0, 0.0), 0.0, (0.5, 0.5), 0.5)
    cs = current_state(goal, seen, [table])
    assert [o.object_id for o in cs.visible] == ["a"] and cs.unseen_labels == ("book",)
    grid = cs.free_space
    under = np.hypot(grid.cell_xyz[:, 0] - 0.3, grid.cell_xyz[:, 1]) < 0.03
    assert under.any() and not grid.free[under].any()
    assert grid.free[np.hypot(grid.cell_xyz[:, 0] + 0.3, grid.cell_xyz[:, 1]) < 0.03].all()
    with pytest.raises(ValueError, match="not in the goal state"):
        current_state(goal, [ObjectEntry("z", "x", (0, 0, 0), Box3D((0, 0, 0), (1, 1, 1)))], [table])
