"""The asset tiers of the env, named once for every command that builds one.

``primitive``: boxes and cylinders drawn in the catalog's colours; ``real``: Sweet Home 3D
furniture and YCB scans as visuals (see ASSETS.md). Both tiers collide with the same boxes, so
physics (and with it ``mopor generate`` and ``mopor validate``) does not depend on the tier; what
the agent sees does (docs/design.md, "Asset tiers").
"""

from __future__ import annotations

from typing import Literal

__all__ = ["ASSET_TIERS", "AssetTier", "AssetTierError", "check_asset_tier"]

AssetTier = Literal["primitive", "real"]
ASSET_TIERS: tuple[str, ...] = ("primitive", "real")


class AssetTierError(ValueError):
    """An unknown asset tier; ``tier`` is what was given."""

    def __init__(self, tier: object, flag: str = "--asset-tier"):
        self.tier = tier
        super().__init__(f"{flag} must be one of {', '.join(ASSET_TIERS)}, got {tier!r}")


def check_asset_tier(tier: object, flag: str = "--asset-tier") -> None:
    """Raise :class:`AssetTierError` unless ``tier`` is one of :data:`ASSET_TIERS`. Whether the
    real tier's sources are installed is checked where the simulator is loaded
    (``RealAssetLibrary()`` raises ``MissingRealAssetsError`` with the install commands)."""
    if tier not in ASSET_TIERS:
        raise AssetTierError(tier, flag)
