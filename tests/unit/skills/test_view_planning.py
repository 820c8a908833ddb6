"""Completion looks: where the candidate stands are, and what the ray cast says a look shows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mopor_maniskill.core.default_episode import default_episode
from mopor_maniskill.core.episode import Pose2D
from mopor_maniskill.core.visibility import points_in_view, scene_boxes
from mopor_maniskill.skills.coverage import object_pixels
from mopor_maniskill.skills.view_planning import CoverageConfig, candidate_stands


def _articulated_and_open():
    spec = default_episode(0)
    art = next(r for r in spec.receptacles if r.articulated)
    flat = next(r for r in spec.receptacles if not r.articulated)
    return spec, art, flat


def test_candidate_stands_lie_outside_the_footprint_and_in_front_of_an_articulated_receptacle():
    _spec, art, flat = _articulated_and_open()
    cfg = CoverageConfig()
    for rec, front_only in ((art, True), (flat, False)):
        stands = candidate_stands(rec, cfg, front_only)
        assert stands
        for x, y in stands:
            lx, ly = rec.pose.inverse_transform(x, y)
            gap = math.hypot(max(abs(lx) - rec.size[0] / 2, 0.0), max(abs(ly) - rec.size[1] / 2, 0.0))
            assert gap >= min(cfg.distances_m) * math.cos(math.radians(45)) - 1e-6, (rec.id, lx, ly)
            if front_only:
                bearing = math.degrees(math.atan2(lx, -ly))  # 0 straight in front
                assert abs(bearing) <= cfg.front_arc_deg + 1e-6
    # all round an open receptacle: some stand behind it
    assert any(rec_ly > 0 for rec_ly in (flat.pose.inverse_transform(*s)[1] for s in candidate_stands(flat, cfg, False)))


def test_a_point_behind_a_wall_of_boxes_is_not_in_view():
    pose = Pose2D(0.0, 0.0, 0.0)
    target = np.array([[2.0, 0.0, 0.5], [2.0, 0.0, 0.5]])
    seen, rays = points_in_view(target, pose, np.zeros((0, 6)))
    assert seen.all() and np.allclose(rays[:, 2], 0.5 - 1.3)  # the head camera is 1.3 m up
    wall = np.array([[1.0, -1.0, 0.0, 1.1, 1.0, 2.0]])
    seen, _ = points_in_view(target, pose, wall)
    assert not seen.any()
    behind = np.array([[-2.0, 0.0, 0.5]])
    assert not points_in_view(behind, pose, np.zeros((0, 6)))[0].any()


def test_the_ray_cast_sees_into_an_opened_cabinet_but_not_a_closed_one():
    spec, art, _flat = _articulated_and_open()
    art = next(r for r in spec.receptacles if r.category == "kitchen_cabinet")
    inside = next(s for s in art.surfaces if s.enclosed and art.joint(s.joint).kind == "revolute")
    x, y = art.pose.transform(inside.cx + 0.15, inside.cy)  # off the gap between the two doors
    pt = np.array([[x, y, inside.z + 0.01]])
    sx, sy = art.pose.transform(0.0, -art.size[1] / 2 - 1.3)
    pose = Pose2D(sx, sy, math.atan2(y - sy, x - sx))
    assert not points_in_view(pt, pose, scene_boxes(spec))[0].any()
    assert points_in_view(pt, pose, scene_boxes(spec, opened=art.id))[0].any()


def test_object_pixels_fall_with_distance_squared_and_a_bigger_probe_shows_more():
    small, cup = CoverageConfig().probe_sizes
    near = object_pixels(4096 / 1.0 ** 2, 0.5, small)
    far = object_pixels(4096 / 2.0 ** 2, 0.5, small)
    assert near == pytest.approx(4 * far)
    assert object_pixels(4096 / 2.0 ** 2, 0.5, cup) > far


def test_bad_coverage_config_is_refused():
    with pytest.raises(ValueError, match="probe_sizes"):
        CoverageConfig(probe_sizes=((0.05, 0.0, 0.04),))
    with pytest.raises(ValueError, match="max_looks"):
        CoverageConfig(max_looks=-1)


def test_the_last_probe_takes_a_look_that_covers_a_few_spots_where_a_smaller_probe_waits_for_a_better_one(monkeypatch):
    """Under a cabinet's upper shelf only a far stand shows the bottom shelf, and only 3 of its
    76 open spots: a pitcher stood there (multi-20-fo seed 1717 episode 0)."""
    from types import SimpleNamespace

    import mopor_maniskill.skills.view_planning as vp

    _spec, art, _flat = _articulated_and_open()
    cfg = CoverageConfig()
    planner = vp.CoveragePlanner(SimpleNamespace(env=None, spec=None), coverage=None, config=cfg)
    monkeypatch.setattr(vp.motion, "base_pose", lambda env: (0.0, 0.0, 0.0))
    monkeypatch.setattr(planner, "occluders", lambda rec, objects: np.zeros((0, 6)))

    def in_view(pts, pose, occ, vis):  # every stand shows the same 3 spots, 1 m away, level
        seen = np.zeros(len(pts), dtype=bool)
        seen[:3] = True
        rays = np.tile([1.0, 0.0, 0.0], (len(pts), 1))
        return seen, rays

    monkeypatch.setattr(vp, "points_in_view", in_view)
    geo = SimpleNamespace(approach=lambda xy, max_snap_m=0.15: SimpleNamespace(ok=True, xy=xy),
                          distance=lambda a, b: 1.0)
    pts = np.zeros((76, 3))
    fxfy = 1e4  # every seen spot at plenty of pixels for either probe
    small, large = cfg.probe_sizes[0], cfg.probe_sizes[-1]
    vis = vp.VisibilityConfig(width=128, height=128)
    assert planner._best_stand(art, pts, small, (), [geo], [], vis, fxfy) is None
    plan = planner._best_stand(art, pts, large, (), [geo], [], vis, fxfy)
    assert plan is not None and plan[2] is geo
    assert planner._best_stand(art, pts[:20], small, (), [geo], [], vis, fxfy) is not None  # 3 of 20: enough


def test_a_look_is_planned_on_the_plain_map_when_the_base_stands_inside_the_drawn_in_door_swing(monkeypatch):
    """With the cabinet's doors drawn in, the base standing in their swing has no way anywhere on
    that map; the look is planned on the plain one (seed 7373 multi-10-fo episode 3: a tea box at
    the back of a kitchen cabinet's bottom shelf, seen only from a far stand, never looked at)."""
    from types import SimpleNamespace

    import mopor_maniskill.skills.view_planning as vp

    _spec, art, _flat = _articulated_and_open()
    cfg = CoverageConfig()
    planner = vp.CoveragePlanner(SimpleNamespace(env=None, spec=None), coverage=None, config=cfg)
    monkeypatch.setattr(vp.motion, "base_pose", lambda env: (0.0, 0.0, 0.0))
    monkeypatch.setattr(planner, "occluders", lambda rec, objects: np.zeros((0, 6)))
    monkeypatch.setattr(vp, "points_in_view", lambda pts, pose, occ, vis: (
        np.ones(len(pts), dtype=bool), np.tile([1.0, 0.0, 0.0], (len(pts), 1))))

    def geo(metres):
        return SimpleNamespace(approach=lambda xy, max_snap_m=0.15: SimpleNamespace(ok=True, xy=xy),
                               distance=lambda a, b: metres)

    walled_in, plain = geo(math.inf), geo(2.0)
    pts = np.zeros((10, 3))
    vis = vp.VisibilityConfig(width=128, height=128)
    large = cfg.probe_sizes[-1]
    assert planner._best_stand(art, pts, large, (), [walled_in], [], vis, 1e4) is None
    plan = planner._best_stand(art, pts, large, (), [walled_in, plain], [], vis, 1e4)
    assert plan is not None and plan[2] is plain
