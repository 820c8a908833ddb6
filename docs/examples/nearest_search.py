"""A search strategy and a method of your own, used without editing mopor-maniskill.

    PYTHONPATH=docs/examples mopor eval --methods nearest_search:NEAREST --split single-room-5 \\
        --episodes 1 --out outputs/nearest

The strategy offers, for every unseen object, the receptacles nearest the agent first (the
object's own goal receptacle still comes last: the base class does that). ``rank`` gets the
receptacles still worth searching; it returns (receptacle id, score) pairs, best first.
"""

import math

from mopor_maniskill.eval.methods import Method
from mopor_maniskill.eval.searchers import ReceptacleSearch


class NearestFirstSearch(ReceptacleSearch):
    """Receptacles by straight-line distance from the agent, nearest first."""

    def rank(self, episode, oid, left):
        x, y, _ = episode.pose()
        where = {r.receptacle_id: r.centroid for r in episode.receptacles}
        return sorted(((r, -math.dist((x, y), where[r][:2])) for r in left), key=lambda t: -t[1])


NEAREST = Method("nearest-first", "gt", "nearest_search:NearestFirstSearch", "nearest",
                 "gt perception, nearest receptacle searched first, nearest-object planner")
