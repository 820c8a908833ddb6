"""The settings shared by every task of an evaluation run, and their hash.

Kept apart from :mod:`.task` and :mod:`.runner` so both can read them without importing each
other. See docs/design.md, "Evaluation".
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass

__all__ = ["EvalConfig", "config_hash"]


@dataclass(frozen=True)
class EvalConfig:
    """Settings shared by every task of a run (part of the config hash)."""

    camera: int = 128
    """Egocentric camera width and height (pixels)."""
    max_steps_factor: float = 4.0
    """Step limit: an episode stops as a failure after ``max_steps_factor * n_objects + 10`` high-level steps."""
    max_searches_per_object: int = 0
    """An unseen object is given up after this many failed searches for it (its row then fails);
    0: only once every receptacle of the apartment has been searched for it. The step limit
    still bounds the episode."""
    max_failed_carries: int = 3
    """A known object is given up (its row then fails) after this many pick-places of it failed
    in a row, e.g. when a door in the way cannot be opened; 0: never (the step limit still ends
    the episode, after the same step repeated until then)."""
    miss_rate: float = 0.0
    """rgbd perception: per-frame detection miss rate (stand-in for a learned detector)."""
    confusion_rate: float = 0.0
    """rgbd perception: per-frame label confusion rate."""
    asset_tier: str = "primitive"
    """'primitive' or 'real' (see ASSETS.md)."""
    video_dir: str = ""
    """When set, egocentric and top-down mp4s of each episode are written here."""
    torch_threads: int = 1
    """Torch intra-op threads per worker (one core per simulator process)."""
    navigation: str = "physical"
    """How the skills move the base: 'physical' (under physics every control step) or
    'kinematic' (along the planned path without physics wherever nothing movable is near;
    see docs/design.md, "Simulation cost")."""
    maps: str = "privileged"
    """Where the agent's maps come from (docs/design.md, "Agent side and skills"): 'privileged'
    (``M^2D``, the receptacles' surfaces and the objects' supports from the episode spec and the
    simulator, as every run before the choice) or 'perceived' (``M^2D`` from the exploration's
    depth, surfaces fitted to the perceived receptacle boxes, supports from the perceived boxes)."""

    def to_dict(self) -> dict:
        return asdict(self)


def config_hash(config: EvalConfig) -> str:
    """Short stable hash of the settings that change results (not where videos go; physical
    navigation and privileged maps hash as before the settings existed, so earlier runs still
    resume)."""
    d = config.to_dict()
    d.pop("video_dir", None)
    if d.get("navigation") == "physical":  # the mode every run had before there was a choice
        d.pop("navigation")
    if d.get("maps") == "privileged":  # the same for the maps
        d.pop("maps")
    return hashlib.sha1(json.dumps(d, sort_keys=True).encode()).hexdigest()[:10]
