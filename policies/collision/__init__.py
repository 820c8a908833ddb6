"""Collision resolution and CEM buffers (paper: "Collision Resolution and Buffer Management").

Public entry point: :func:`resolve_collisions`. Pure numpy: no simulator imports, so the
planning MDP and the ManiSkill runner call the same code.

    from mopor_maniskill.core.collision import footprints_from_episode
    from mopor_maniskill.core.receptacle_grid import ReceptacleGrid
    from mopor_maniskill.policies.collision import resolve_collisions

    res = resolve_collisions(footprints_from_episode(spec), ReceptacleGrid.from_episode(spec))
    res["bowl_0"].resolved_goal      # P^B: goal, hold (static for now) or buffer
    res.precedence                   # (first, then): who must move before whom
"""

from .buffer import BufferQuery, BufferResult, buffer_objective, exhaustive_buffer, find_buffer
from .config import CEMConfig
from .detect import CollisionMatrix, detect_collisions
from .resolve import resolve_collisions

__all__ = [
    "BufferQuery",
    "BufferResult",
    "CEMConfig",
    "CollisionMatrix",
    "buffer_objective",
    "detect_collisions",
    "exhaustive_buffer",
    "find_buffer",
    "resolve_collisions",
]
