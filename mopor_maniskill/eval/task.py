"""One unit of evaluation work: an (episode, method) pair, and the function every backend runs.

:func:`run_task` is the whole contract between the driver and a backend: it takes an
:class:`EvalTask` (plain, picklable data), runs the episode in its own env and returns an
:class:`~mopor_maniskill.eval.rows.EpisodeRow`. It never raises for a failing episode: the
exception text goes into ``row.error`` and the row counts as a failure, so a run goes on.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field

from .rows import EpisodeRow, RowKey

__all__ = ["EvalConfig", "EvalTask", "config_hash", "run_task"]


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

    def to_dict(self) -> dict:
        return asdict(self)


def config_hash(config: EvalConfig) -> str:
    """Short stable hash of the settings that change results (not where videos go)."""
    d = config.to_dict()
    d.pop("video_dir", None)
    return hashlib.sha1(json.dumps(d, sort_keys=True).encode()).hexdigest()[:10]


@dataclass(frozen=True)
class EvalTask:
    """Run ``method`` on episode ``index`` of ``split`` generated from ``seed``.

    ``episode`` (an EpisodeSpec dict) replaces generation when given (``split`` then only labels
    the row). ``git_sha`` is stamped on the row.
    """

    split: str
    seed: int
    index: int
    method: str
    config: EvalConfig = field(default_factory=EvalConfig)
    episode: dict | None = None
    git_sha: str = ""

    @property
    def key(self) -> RowKey:
        return (self.split, int(self.seed), int(self.index), self.method)


def run_task(task: EvalTask) -> EpisodeRow:
    """Generate (or load) the episode and run the method on it; errors become failed rows."""
    from .runner import run_episode_task

    return run_episode_task(task)
