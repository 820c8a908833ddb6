"""The navigation maps' errors."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .geodesics import PathResult

__all__ = ["NavGridError", "NoPathError"]


class NavGridError(ValueError):
    """Bad input to a map constructor or query; the message names the argument and the problem."""


class NoPathError(RuntimeError):
    """No collision-free path between two points; ``result`` says why."""

    def __init__(self, result: PathResult):
        super().__init__(result.reason)
        self.result = result

