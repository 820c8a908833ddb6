"""The navigation maps' input error."""

from __future__ import annotations

__all__ = ["NavGridError"]


class NavGridError(ValueError):
    """Bad input to a map constructor or query; the message names the argument and the problem."""
