"""Small hand-built layouts and an EpisodeSpec for the navigation-grid tests."""

from __future__ import annotations

import pytest

from mopor_maniskill.core.episode import (
    Doorway,
    EpisodeSpec,
    EpisodeTags,
    JointSpec,
    Layout,
    ObjectSpec,
    Placement,
    Pose2D,
    ReceptacleSpec,
    Room,
    SurfaceSpec,
)


def two_rooms(door: bool = True, door_y: float = 3.0, width: float = 0.9) -> Layout:
    """Rooms a = [0, 5] x [0, 6] and b = [5, 10] x [0, 6] sharing the wall x = 5, with a
    doorway centred at (5, door_y) when ``door``."""
    rooms = (Room("a", "living_room", 0.0, 0.0, 5.0, 6.0), Room("b", "kitchen", 5.0, 0.0, 10.0, 6.0))
    doors = (Doorway("d_ab", "a", "b", 5.0, door_y, width, "y"),) if door else ()
    return Layout(seed=0, rooms=rooms, doorways=doors, wall_height=2.5, wall_thickness=0.1)


@pytest.fixture
def make_two_rooms():
    """The :func:`two_rooms` factory (test modules cannot import conftest by name)."""
    return two_rooms


@pytest.fixture
def episode() -> EpisodeSpec:
    """Two rooms; a table in room a (rotated 30 degrees) and a fridge against b's right wall,
    one object on the table that belongs in the fridge."""
    table = ReceptacleSpec(
        id="table_0", category="table", room="a", pose=Pose2D(2.0, 3.0, 0.5236),
        size=(1.2, 0.8, 0.75), surfaces=(SurfaceSpec("top", 0.0, 0.0, 0.6, 0.4, 0.75),))
    fridge = ReceptacleSpec(
        id="fridge_0", category="fridge", room="b", pose=Pose2D(9.6, 3.0, 1.5708),
        size=(0.7, 0.7, 1.8), surfaces=(SurfaceSpec("shelf", 0.0, 0.0, 0.3, 0.3, 0.9,
                                                    enclosed=True, joint="door"),),
        joints=(JointSpec("door", "revolute", "door_link", 0.0, 1.57),))
    mug = ObjectSpec(
        id="mug_0", category="mug", size=(0.08, 0.08, 0.1), mass=0.3,
        goal=Placement("fridge_0", "shelf", (9.6, 3.0, 0.95)),
        current=Placement("table_0", "top", (2.0, 3.0, 0.8)))
    return EpisodeSpec(
        episode_id="nav-test-0", split="test", seed=0, layout=two_rooms(),
        receptacles=(table, fridge), objects=(mug,), agent_start=Pose2D(1.0, 1.0, 0.0),
        tags=EpisodeTags(n_objects=1, n_visible=1, n_po=0, n_fo=0, n_swap_pairs=0, n_blocked=0))
