"""Search skills: look for objects at one receptacle, or around one viewpoint.

:func:`search_receptacle` goes to a receptacle and looks at it; an articulated one is opened a
joint group at a time, looked into, and closed again, and the search stops at the first group
that showed the sought object; with a stop condition it ends at the first view that shows it,
wherever that is (Algorithm 1, lines 18-19). :func:`look_around` drives to a point and turns on the spot (the
coverage exploration's look; it never opens anything).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable

from mopor_maniskill.core.world_model import SkillResult

from . import motion
from .explore import joint_groups, look_at_receptacle, look_from_sides, look_into, stopped
from .primitives import SkillContext, ViewTracker, close_receptacle, navigate, open_receptacle
from .scene import open_stand_distance

__all__ = ["look_around", "search_receptacle"]


def search_receptacle(ctx: SkillContext, rec, sought: Iterable[str], found: Callable[[], bool],
                      stop: Callable[[], bool] | None = None) -> tuple[list[SkillResult], bool]:
    """Look for the ``sought`` objects at receptacle ``rec`` (its id, or its spec); (skill
    results, reached).

    ``found`` is asked after each look inside an articulated receptacle whether the object the
    search is for is now known (the caller folds the views into its world model there). Behind
    doors that showed nothing, the receptacle is also looked at from each side of its front
    before it is called empty. ``reached``: whether some stand in front of it was reached.
    ``stop`` (Algorithm 1, lines 18-19): asked after every processed view; once it holds the
    search ends there (the drive toward the receptacle too), except that a receptacle opened by
    the search is closed again.
    """
    if isinstance(rec, str):  # the agent names it; the skill knows its geometry
        rec = ctx.spec.receptacle(rec)
    sought = tuple(sought)
    results: list[SkillResult] = []
    if not rec.articulated:
        looks = look_at_receptacle(ctx, rec, sought=sought, stop=stop)
        return looks, any(r.success and not r.detail.get("stopped") for r in looks)
    stand = open_stand_distance(rec)
    nav = navigate(ctx, rec.id, sought=sought, distance_m=stand, stop=stop)
    results.append(nav)
    if not nav.success or stopped(results):
        return results, False
    for group in joint_groups(rec):
        results.append(open_receptacle(ctx, rec.id, joint=group, sought=sought))
        if stop is not None and stop():
            hit = True
        else:
            results.extend(look_into(ctx, rec, group, sought=sought, sides=False, stop=stop))
            hit = stopped(results) or found()
            if not hit and any(j.name in group and j.kind == "revolute" for j in rec.joints):
                results.extend(look_from_sides(ctx, rec, sought=sought, stop=stop))
                hit = stopped(results) or found()
        results.append(navigate(ctx, rec.id, distance_m=stand, sought=sought))
        results.append(close_receptacle(ctx, rec.id, joint=group, sought=sought))
        if hit:
            break
    return results, True


def look_around(ctx: SkillContext, xy, sought: Iterable[str] = (), headings: int = 8) -> list[SkillResult]:
    """Drive to ``xy`` and look in ``headings`` directions, turning on the spot."""
    results = [navigate(ctx, xy, sought=tuple(sought))]
    t = ViewTracker(ctx)
    yaw0 = motion.base_pose(ctx.env)[2]
    for k in range(headings):
        motion.turn_to(ctx.env, yaw0 + 2 * math.pi * k / headings, on_step=t.on_step, kinematic=ctx.kinematic)
        t.view()
    return results
