"""The real asset tier's errors."""

from __future__ import annotations

__all__ = ["MissingRealAssetsError", "NoRealModelError"]


class MissingRealAssetsError(RuntimeError):
    """The sources of the ``real`` asset tier are not installed."""


class NoRealModelError(LookupError):
    """A category has no acceptable real model (the message says why)."""

