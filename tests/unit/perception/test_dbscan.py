"""The grid DBSCAN gives open3d's labels (fusion keeps its largest cluster, so a different label
would move a fused box)."""

import numpy as np
import pytest

from mopor_maniskill.perception.dbscan import dbscan_labels

o3d = pytest.importorskip("open3d")


def _open3d(pts, eps, min_points):
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    return np.asarray(pc.cluster_dbscan(eps=eps, min_points=min_points))


def _cloud(rng):
    parts = [rng.normal(size=(int(rng.integers(3, 1500)), 3)) * rng.uniform(0.003, 0.05, 3) + rng.uniform(-0.3, 0.3, 3)
             for _ in range(int(rng.integers(1, 5)))]
    parts.append(rng.uniform(-0.4, 0.4, size=(int(rng.integers(0, 60)), 3)))
    pts = np.concatenate(parts)
    return pts[rng.permutation(len(pts))]


@pytest.mark.parametrize("seed", range(4))
def test_labels_equal_open3d_on_clouds_of_blobs_and_noise(seed):
    rng = np.random.default_rng(seed)
    for _ in range(6):
        pts = _cloud(rng)
        eps, min_points = float(rng.uniform(0.005, 0.06)), int(rng.integers(1, 6))
        np.testing.assert_array_equal(dbscan_labels(pts, eps, min_points), _open3d(pts, eps, min_points))


@pytest.mark.parametrize("seed", range(3))
def test_labels_equal_open3d_on_sparse_clouds_of_many_patches(seed):
    # furniture seen from afar: points ~1 cm apart on many small patches, fewer than two per grid
    # cell, so the labels come from the pairs of points within eps (not the grid)
    rng = np.random.default_rng(100 + seed)
    patches = []
    for _ in range(int(rng.integers(20, 40))):
        n = int(rng.integers(5, 150))
        uv = rng.uniform(0, 1, size=(n, 2)) * rng.uniform(0.03, 0.3, 2)
        patches.append(np.column_stack([uv, np.zeros(n)]) + rng.uniform(-1.0, 1.0, 3))
    pts = np.concatenate(patches + [pts for pts in [patches[0][:5]]])  # a few duplicate points too
    pts = pts[rng.permutation(len(pts))]
    for eps, min_points in ((0.05, 3), (0.03, 5), (0.08, 1)):
        np.testing.assert_array_equal(dbscan_labels(pts, eps, min_points), _open3d(pts, eps, min_points))


def test_a_dense_object_cloud_is_one_cluster_and_far_points_are_noise():
    rng = np.random.default_rng(0)
    blob = rng.normal(size=(3000, 3)) * 0.02
    far = np.array([[1.0, 1.0, 1.0], [-1.0, 0.5, 0.2]])
    lab = dbscan_labels(np.concatenate([blob, far]), 0.05, 3)
    assert (lab[:3000] == 0).all() and (lab[3000:] == -1).all()
    np.testing.assert_array_equal(lab, _open3d(np.concatenate([blob, far]), 0.05, 3))


def test_two_clusters_are_numbered_by_their_first_point():
    a = np.random.default_rng(1).normal(size=(200, 3)) * 0.01
    pts = np.concatenate([a + 1.0, a])  # the cluster at 1.0 holds point 0
    lab = dbscan_labels(pts, 0.05, 3)
    assert (lab[:200] == 0).all() and (lab[200:] == 1).all()


def test_bad_eps_is_an_error_and_no_points_no_labels():
    assert dbscan_labels(np.zeros((0, 3)), 0.05, 3).shape == (0,)
    with pytest.raises(ValueError, match="eps"):
        dbscan_labels(np.zeros((4, 3)), 0.0, 3)
