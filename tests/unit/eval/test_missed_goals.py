"""Objects the goal-state exploration never perceived: the oracle still knows their goals.

Seed 53 multi-20-po ep 2: marker_0 lay beside a stapler on a desk and no exploration view
resolved it. The oracle's plan is made from the episode spec, so its world model must hold
every spec object; before, the oracle crashed there with ``KeyError: unknown object 'marker_0'``.
"""

from __future__ import annotations

import pytest

from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.core.world_model import ObjectEntry, WorldModel
from mopor_maniskill.eval.runner import with_missed_goals


@pytest.fixture(scope="module")
def spec():
    return generate_episode("multi-20-po", 53, 2)


def _perceived(spec, missing: str) -> tuple[ObjectEntry, ...]:
    return tuple(ObjectEntry(o.id, o.category, o.goal.position, Box3D(o.goal.position, o.size, o.goal.yaw))
                 for o in spec.objects if o.id != missing)


def _missed(spec) -> str:
    """The object the exploration is taken to have missed (the episode's last; the generator's
    version decides which objects it holds)."""
    return spec.objects[-1].id


def test_the_oracle_world_model_holds_every_spec_object(spec):
    goals = with_missed_goals(spec, _perceived(spec, _missed(spec)))
    assert sorted(o.object_id for o in goals) == sorted(o.id for o in spec.objects)
    wm = WorldModel.from_goal_state((0.0, 0.0, 0.0), goals, ())
    marker = wm.object(_missed(spec))
    truth = spec.object(_missed(spec))
    assert marker.label == truth.category
    assert marker.goal.box.center == truth.goal.position and marker.goal.box.size == truth.size


def test_perceived_goals_are_kept_as_perceived(spec):
    seen = _perceived(spec, _missed(spec))
    moved = ObjectEntry(seen[0].object_id, seen[0].label, (1.0, 2.0, 0.5), Box3D((1.0, 2.0, 0.5), seen[0].box.size))
    goals = with_missed_goals(spec, (moved,) + seen[1:])
    assert goals[0] is moved  # only what was missed comes from the spec
    assert len(goals) == len(spec.objects)
