import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mopor_maniskill.core.boxes import (
    Box3D,
    BoxArray,
    boxes_overlap,
    boxes_overlap_matrix,
    points_in_footprints,
)

coord = st.floats(-1.0, 1.0)
extent = st.floats(0.02, 0.6)
angle = st.floats(-math.pi, math.pi)
boxes = st.builds(
    lambda x, y, z, sx, sy, sz, yaw: Box3D((x, y, z), (sx, sy, sz), yaw),
    coord,
    coord,
    st.floats(0.0, 0.3),
    extent,
    extent,
    st.floats(0.02, 0.3),
    angle,
)


def test_rotated_box_corners_and_enclosing_rectangle():
    b = Box3D((1.0, 2.0, 0.5), (0.4, 0.2, 0.1), math.pi / 2)
    c = b.corners_xy()
    assert np.allclose(sorted(c[:, 0]), [0.9, 0.9, 1.1, 1.1])
    assert np.allclose(sorted(c[:, 1]), [1.8, 1.8, 2.2, 2.2])
    assert np.allclose(b.enclosing_half_extents_xy(), (0.1, 0.2))
    assert b.z_min == pytest.approx(0.45) and b.z_max == pytest.approx(0.55)


def test_bad_boxes_are_rejected_with_the_problem_named():
    with pytest.raises(ValueError, match="positive"):
        Box3D((0, 0, 0), (0.1, 0.0, 0.1))
    with pytest.raises(ValueError, match="non-finite"):
        Box3D((0, float("nan"), 0), (0.1, 0.1, 0.1))


def test_touching_boxes_and_boxes_on_different_shelves_do_not_overlap():
    a = Box3D((0.0, 0.0, 0.05), (0.1, 0.1, 0.1))
    touching = Box3D((0.1, 0.0, 0.05), (0.1, 0.1, 0.1))
    above = Box3D((0.0, 0.0, 0.45), (0.1, 0.1, 0.1))
    inside = Box3D((0.02, 0.0, 0.05), (0.05, 0.05, 0.05), 0.7)
    m = boxes_overlap_matrix(
        BoxArray.from_boxes([a]), BoxArray.from_boxes([touching, above, inside])
    )
    assert m.tolist() == [[False, False, True]]


def test_aabb_mode_uses_enclosing_rectangles():
    # two thin diagonal boxes side by side: the rotated footprints miss, the enclosing rectangles meet
    a = Box3D((0.0, 0.0, 0.05), (0.5, 0.04, 0.1), math.pi / 4)
    b = Box3D((0.12, -0.12, 0.05), (0.5, 0.04, 0.1), math.pi / 4)
    A, B = BoxArray.from_boxes([a]), BoxArray.from_boxes([b])
    assert not boxes_overlap_matrix(A, B, mode="obb")[0, 0]
    assert boxes_overlap_matrix(A, B, mode="aabb")[0, 0]


@settings(max_examples=300, deadline=None)
@given(boxes, boxes)
def test_separating_axis_test_agrees_with_polygon_clipping(ref, a, b):
    A, B = BoxArray.from_boxes([a]), BoxArray.from_boxes([b])
    area = ref.footprint_overlap_area(a, b)
    zo = ref.z_overlap(a, b)
    strict = boxes_overlap_matrix(A, B, tol_m=1e-3)[0, 0]
    loose = boxes_overlap_matrix(A, B, tol_m=0.0)[0, 0]
    if strict:
        assert area > 0 and zo > 1e-3
    if area > 1e-6 and zo > 1e-6:
        assert loose
    if area == 0.0 or zo < 0:
        assert not loose


@settings(max_examples=100, deadline=None)
@given(
    st.lists(boxes, min_size=1, max_size=8), st.lists(boxes, min_size=1, max_size=8), coord, coord
)
def test_overlap_matrix_is_symmetric_translation_invariant_and_matches_elementwise(xs, ys, dx, dy):
    A, B = BoxArray.from_boxes(xs), BoxArray.from_boxes(ys)
    m = boxes_overlap_matrix(A, B)
    assert (m == boxes_overlap_matrix(B, A).T).all()
    shift = np.array([dx, dy, 0.0])
    moved = boxes_overlap_matrix(
        BoxArray(A.center + shift, A.half, A.yaw), BoxArray(B.center + shift, B.half, B.yaw)
    )
    # a translation may flip a pair that sits within float noise of touching; anything else is a bug
    assert (m != moved).sum() <= 1
    i, j = np.meshgrid(np.arange(len(xs)), np.arange(len(ys)), indexing="ij")
    assert (boxes_overlap(A[i.ravel()], B[j.ravel()]) == m.ravel()).all()
    # the enclosing rectangles contain the footprints, so aabb overlap is implied by obb overlap
    assert (~m | boxes_overlap_matrix(A, B, mode="aabb")).all()


def test_points_in_rotated_footprint():
    b = BoxArray.from_boxes([Box3D((1.0, 1.0, 0.0), (0.4, 0.1, 0.1), math.pi / 2)])
    pts = np.array([[1.0, 1.19], [1.0, 1.21], [1.04, 1.0], [1.06, 1.0]])
    assert points_in_footprints(pts, b)[:, 0].tolist() == [True, False, True, False]
