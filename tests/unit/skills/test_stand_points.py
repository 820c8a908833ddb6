"""The stands the oracle plans with are ones the base can reach from its start."""

from __future__ import annotations

import math

from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.core.navgrid import M2D, GeodesicDistance
from mopor_maniskill.core.stand_points import StandPointMetric, reach_stand_points


def test_no_stand_lies_in_a_pocket_cut_off_from_the_apartment():
    # seed 23 multi-10-po episode 9: the front stand for pillow_0's goal was a free pocket no path
    # reaches; every order then cost infinity and the oracle crashed ("no order")
    spec = generate_episode("multi-10-po", 23, 9)
    grid = M2D.from_episode(spec)
    geo = grid.geodesics
    metric = StandPointMetric.from_spec(spec, geo, GeodesicDistance(grid))
    start = (spec.agent_start.x, spec.agent_start.y)
    for o in spec.objects:
        for pl in (o.current, o.goal):
            xy = tuple(pl.position[:2])
            for s in reach_stand_points(geo, spec.receptacle(pl.receptacle_id), xy):
                assert geo.approach(s, max_snap_m=0.4).component == geo.main_component
            assert math.isfinite(metric(start, xy)), f"{o.id} at {xy} is unreachable from the start"
