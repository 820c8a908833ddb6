"""The belief per unseen object: prior, Bayes after views, the seen-empty criterion, the index rule."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from mopor_maniskill.core.belief import (
    BeliefConfig,
    BeliefError,
    LocationBelief,
    miss_probability,
    prior_from_scores,
    search_index,
)
from mopor_maniskill.core.episode import Pose2D, ReceptacleSpec, SurfaceSpec
from mopor_maniskill.perception import CameraFrame
from mopor_maniskill.skills.coverage import SurfaceCoverage

RECS = ("kitchen/counter", "living/sofa", "bedroom/bed")


def test_prior_is_a_softmax_of_the_scores_with_the_goal_receptacle_weighted():
    cfg = BeliefConfig(temperature=0.5, goal_receptacle_weight=2.0)
    p = prior_from_scores({"kitchen/counter": 1.0, "living/sofa": 0.5, "bedroom/bed": 0.5}, RECS, "bedroom/bed", cfg)
    assert sum(p.values()) == pytest.approx(1.0)
    assert p["kitchen/counter"] / p["living/sofa"] == pytest.approx(np.exp(1.0))
    assert p["bedroom/bed"] / p["living/sofa"] == pytest.approx(2.0)


def test_an_articulated_receptacle_is_weighted_and_a_passing_view_of_open_tops_moves_the_mass_behind_doors():
    cfg = BeliefConfig(temperature=1.0, goal_receptacle_weight=1.0, articulated_weight=3.0)
    recs = ("kitchen/fridge", "kitchen/counter", "living/sofa", "bedroom/bed")
    p = prior_from_scores({r: 0.0 for r in recs}, recs, None, cfg, articulated={"kitchen/fridge"})
    assert p["kitchen/fridge"] / p["living/sofa"] == pytest.approx(3.0)
    assert p["kitchen/fridge"] == pytest.approx(0.5)
    # every open top seen in full, nothing found: the fridge holds nearly all of it
    b = LocationBelief("milk_0", p).observe({r: miss_probability(1.0, cfg) for r in recs[1:]})
    assert b.probability("kitchen/fridge") > 0.9
    with pytest.raises(BeliefError, match="articulated_weight"):
        BeliefConfig(articulated_weight=0.0)


def test_a_receptacle_holding_another_objects_goal_is_weighted_but_the_own_goal_only_by_its_own_weight():
    cfg = BeliefConfig(temperature=1.0, goal_receptacle_weight=2.0, articulated_weight=1.0, goal_host_weight=5.0)
    p = prior_from_scores({r: 0.0 for r in RECS}, RECS, "bedroom/bed", cfg, goal_hosts={"living/sofa", "bedroom/bed"})
    assert p["living/sofa"] / p["kitchen/counter"] == pytest.approx(5.0)
    assert p["bedroom/bed"] / p["kitchen/counter"] == pytest.approx(2.0)  # the own goal, even if another's too


def test_a_miss_lowers_that_receptacle_and_renormalises():
    b = LocationBelief("cup_0", {"kitchen/counter": 0.5, "living/sofa": 0.3, "bedroom/bed": 0.2})
    after = b.observe({"kitchen/counter": miss_probability(0.5)})
    assert after.probability("kitchen/counter") < 0.5
    assert after.probability("living/sofa") > 0.3 and after.probability("bedroom/bed") > 0.2
    assert sum(after.probabilities.values()) == pytest.approx(1.0)
    # the others keep their ratio: the view said nothing about them
    assert after.probability("living/sofa") / after.probability("bedroom/bed") == pytest.approx(1.5)


def test_a_full_view_at_high_pixel_count_leaves_next_to_nothing():
    cfg = BeliefConfig(detect_prob=0.999)
    b = LocationBelief("cup_0", {"kitchen/counter": 0.8, "living/sofa": 0.1, "bedroom/bed": 0.1})
    after = b.observe({"kitchen/counter": miss_probability(1.0, cfg)})
    assert after.probability("kitchen/counter") < 0.01


def test_views_of_the_same_spots_are_not_counted_twice():
    # the runner updates with the ratio of miss probabilities of the union coverage
    cfg = BeliefConfig()
    b = LocationBelief("cup_0", {"kitchen/counter": 0.5, "living/sofa": 0.5})
    once = b.observe({"kitchen/counter": miss_probability(0.6, cfg)})
    twice = once.observe({"kitchen/counter": miss_probability(0.6, cfg) / miss_probability(0.6, cfg)})
    assert twice.probability("kitchen/counter") == pytest.approx(once.probability("kitchen/counter"))


def test_a_belief_must_sum_to_one():
    with pytest.raises(BeliefError):
        LocationBelief("cup_0", {"kitchen/counter": 0.5, "living/sofa": 0.2})


def test_without_conditions_on_the_receptacles_tried():
    b = LocationBelief("cup_0", {"kitchen/counter": 0.5, "living/sofa": 0.25, "bedroom/bed": 0.25})
    w = b.without(["kitchen/counter"])
    assert w.probability("kitchen/counter") == 0.0 and w.probability("living/sofa") == pytest.approx(0.5)


def test_index_rule_prefers_a_near_receptacle_serving_two_objects_over_a_far_one():
    near, far = "living/sofa", "bedroom/bed"
    beliefs = {
        "cup_0": LocationBelief("cup_0", {near: 0.35, far: 0.40, "kitchen/counter": 0.25}),
        "book_0": LocationBelief("book_0", {near: 0.5, far: 0.1, "kitchen/counter": 0.4}),
    }
    idx = search_index("cup_0", beliefs, {near: 4.0, far: 12.0, "kitchen/counter": 20.0})
    assert max(idx, key=idx.get) == near
    # alone, a far receptacle with a much higher probability can still win
    alone = {"cup_0": LocationBelief("cup_0", {near: 0.1, far: 0.8, "kitchen/counter": 0.1})}
    idx = search_index("cup_0", alone, {near: 4.0, far: 12.0, "kitchen/counter": 20.0})
    assert max(idx, key=idx.get) == far


def test_index_rule_with_equal_probability_takes_the_cheaper_one():
    b = {"cup_0": LocationBelief("cup_0", {"a": 0.5, "b": 0.5})}
    idx = search_index("cup_0", b, {"a": 2.0, "b": 3.0})
    assert idx["a"] > idx["b"]


# ---------------------------------------------------------------------------- seen empty
def _table_coverage(cfg: BeliefConfig) -> SurfaceCoverage:
    table = ReceptacleSpec("living/table", "table", "living", Pose2D(0.0, 0.0, 0.0), (1.0, 0.6, 0.7),
                           (SurfaceSpec("top", 0.0, 0.0, 0.5, 0.3, 0.7),))
    spec = SimpleNamespace(receptacles=(table,), receptacle=lambda rid: table)
    return SurfaceCoverage(SimpleNamespace(unwrapped=SimpleNamespace(episode_spec=spec)), cfg)


def _down_frame(height_m: float, depth_m: float = 0.0, f: float = 64.0, px: int = 128) -> CameraFrame:
    """A camera ``height_m`` above the floor at the origin looking straight down; every pixel's
    depth is ``depth_m`` (0: no return)."""
    K = np.array([[f, 0, px / 2], [0, f, px / 2], [0, 0, 1.0]])
    R = np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]])
    E = np.concatenate([R, -R @ np.array([[0.0], [0.0], [height_m]])], axis=1)
    return CameraFrame(np.full((px, px), depth_m), np.zeros((px, px), int), K, E)


def test_a_surface_seen_whole_at_enough_pixels_is_seen_empty():
    cfg = BeliefConfig()
    cov = _table_coverage(cfg)
    cov.add_view(_down_frame(1.7))  # 1 m above the top, f = 64: ~4096 px per m^2 facing the camera
    assert cov.covered_fraction("living/table", (0.10, 0.10, 0.1)) == pytest.approx(1.0)  # ~30-41 px
    assert cov.covered_fraction("living/table", (0.03, 0.03, 0.03)) == 0.0  # < 4 px: too small to tell


def test_a_far_or_hidden_surface_is_not_seen_empty():
    cfg = BeliefConfig()
    cov = _table_coverage(cfg)
    cov.add_view(_down_frame(4.7))  # 4 m above: ~256 px per m^2
    assert cov.covered_fraction("living/table", (0.10, 0.10, 0.1)) == 0.0
    cov.add_view(_down_frame(1.7, depth_m=0.5))  # something 0.5 m in front of the camera hides it
    assert cov.covered_fraction("living/table", (0.10, 0.10, 0.1)) == 0.0


def test_part_of_a_surface_in_view_covers_that_part_only():
    cfg = BeliefConfig()
    cov = _table_coverage(cfg)
    cov.add_view(_down_frame(1.7, f=40.0, px=40))  # a narrow view: +-0.5 m at 1 m, the table's 1 x 0.6 m fits
    full = cov.covered_fraction("living/table", (0.2, 0.2, 0.1))
    cov2 = _table_coverage(cfg)
    cov2.add_view(_down_frame(1.7, f=64.0, px=32))  # +-0.25 m: a quarter-ish of the table
    part = cov2.covered_fraction("living/table", (0.2, 0.2, 0.1))
    assert full == pytest.approx(1.0) and 0.2 < part < 0.6
    assert part < cfg.seen_empty_fraction
