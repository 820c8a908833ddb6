import math

import numpy as np
import pytest

from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.core.collision import footprints_from_episode
from mopor_maniskill.core.episode import (
    EpisodeSpec,
    EpisodeTags,
    Layout,
    ObjectSpec,
    Placement,
    Pose2D,
    ReceptacleSpec,
    Room,
    SurfaceSpec,
)
from mopor_maniskill.core.receptacle_grid import ReceptacleGrid, SurfaceRect


def small_episode() -> EpisodeSpec:
    """A kitchen: a rotated table (one top), a cabinet (top + enclosed shelf), two objects."""
    layout = Layout(seed=0, rooms=(Room("kitchen", "kitchen", 0.0, 0.0, 5.0, 4.0),), doorways=())
    table = ReceptacleSpec(
        "table",
        "table",
        "kitchen",
        Pose2D(2.0, 2.0, math.pi / 2),
        (1.2, 0.8, 0.75),
        (SurfaceSpec("top", 0.0, 0.0, 0.6, 0.4, 0.75),),
    )
    cabinet = ReceptacleSpec(
        "cabinet",
        "cabinet",
        "kitchen",
        Pose2D(4.0, 1.0, 0.0),
        (0.8, 0.5, 0.9),
        (
            SurfaceSpec("top", 0.0, 0.0, 0.4, 0.25, 0.9),
            SurfaceSpec("shelf", 0.0, 0.0, 0.38, 0.23, 0.4, enclosed=True),
        ),
    )
    mug = ObjectSpec(
        "mug",
        "mug",
        (0.1, 0.1, 0.12),
        0.3,
        goal=Placement("table", "top", (2.0, 2.3, 0.81)),
        current=Placement("cabinet", "top", (4.0, 1.0, 0.96)),
    )
    bowl = ObjectSpec(
        "bowl",
        "bowl",
        (0.2, 0.2, 0.08),
        0.4,
        goal=Placement("cabinet", "top", (4.0, 1.0, 0.94)),
        current=Placement("table", "top", (2.0, 2.3, 0.79)),
    )
    return EpisodeSpec(
        "ep0",
        "test",
        0,
        layout,
        (table, cabinet),
        (mug, bowl),
        Pose2D(1.0, 1.0),
        EpisodeTags(2, 2, 0, 0, 1, 0),
    )


def test_lattice_covers_a_rotated_surface_with_cells_inside_it():
    s = SurfaceRect("table", "top", (2.0, 2.0), math.pi / 2, (0.6, 0.4), 0.75)
    g = ReceptacleGrid.from_surfaces([s], cell_m=0.05)
    assert tuple(g.surface_shape[0]) == (
        16,
        24,
    )  # 0.8 m / 0.05 rows along local y, 1.2 m / 0.05 columns
    # rotated by 90 degrees: local x runs along world y
    assert np.ptp(g.cell_xyz[:, 1]) == pytest.approx(1.15) and np.ptp(
        g.cell_xyz[:, 0]
    ) == pytest.approx(0.75)
    assert np.allclose(g.cell_xyz[:, 2], 0.75)
    assert g.free.all() and len(g) == 16 * 24


def test_occupancy_marks_exactly_the_cells_under_a_resting_box():
    s = SurfaceRect("t", "top", (0.0, 0.0), 0.0, (0.5, 0.5), 0.7)
    g = ReceptacleGrid.from_surfaces([s], cell_m=0.1)
    resting = Box3D((0.0, 0.0, 0.75), (0.25, 0.25, 0.1))
    floating = Box3D((0.3, 0.3, 1.5), (0.25, 0.25, 0.1))  # not on this surface: ignored
    occ = g.with_occupancy([resting, floating])
    under = np.abs(g.cell_xyz[:, :2]).max(1) <= 0.125
    assert (~occ.free == under).all() and under.sum() == 4
    assert occ.static_free.all()  # static space untouched
    back = occ.with_occupancy([])
    assert back.free.all()


def test_grid_from_episode_leaves_out_enclosed_surfaces_and_marks_current_objects():
    spec = small_episode()
    g = ReceptacleGrid.from_episode(spec)
    assert [(s.receptacle_id, s.surface_id) for s in g.surfaces] == [
        ("table", "top"),
        ("cabinet", "top"),
    ]
    table = g.surfaces[g.surface_index("table", "top")]
    assert table.center_xy == pytest.approx((2.0, 2.0)) and table.yaw == pytest.approx(math.pi / 2)
    taken = g.cell_xyz[~g.free]
    assert len(taken) > 0
    # the bowl (current on the table) and the mug (current on the cabinet) are what is taken
    near_bowl = np.linalg.norm(taken[:, :2] - [2.0, 2.3], axis=1) < 0.15
    near_mug = np.linalg.norm(taken[:, :2] - [4.0, 1.0], axis=1) < 0.08
    assert (near_bowl | near_mug).all() and near_bowl.any() and near_mug.any()
    with_shelf = ReceptacleGrid.from_episode(spec, include_enclosed=True)
    assert with_shelf.surfaces[-1].enclosed and with_shelf.surfaces[-1].z == 0.4


def test_footprints_from_episode_and_current_overrides():
    spec = small_episode()
    fps = footprints_from_episode(spec)
    assert [f.object_id for f in fps] == ["mug", "bowl"]
    assert fps[0].current.center == (4.0, 1.0, 0.96) and fps[0].goal_receptacle_id == "table"
    assert all(f.misplaced for f in fps)
    moved = footprints_from_episode(spec, {"mug": spec.object("mug").goal})
    assert not moved[0].misplaced
    with pytest.raises(KeyError, match="unknown objects"):
        footprints_from_episode(spec, {"kettle": spec.object("mug").goal})


def test_bad_grid_input_is_named():
    s = SurfaceRect("t", "top", (0.0, 0.0), 0.0, (0.5, 0.5), 0.7)
    with pytest.raises(ValueError, match="duplicate surface t/top"):
        ReceptacleGrid.from_surfaces([s, s])
    with pytest.raises(ValueError, match="cell_m"):
        ReceptacleGrid.from_surfaces([s], cell_m=0.0)
    with pytest.raises(ValueError, match="half extents"):
        SurfaceRect("t", "top", (0.0, 0.0), 0.0, (0.0, 0.5), 0.7)
    with pytest.raises(ValueError, match="floor area 0"):
        ReceptacleGrid.floor_areas([(1.0, 0.0, 0.5, 1.0)])
    with pytest.raises(ValueError, match="static_free"):
        ReceptacleGrid.from_surfaces([s], static_free=np.ones(3, bool))
