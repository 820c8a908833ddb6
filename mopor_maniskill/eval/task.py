"""One unit of evaluation work: an (episode, method) pair, and the function every backend runs.

:func:`run_task` is the whole contract between the driver and a backend: it takes an
:class:`EvalTask` (plain, picklable data), runs the episode in its own env and returns an
:class:`~mopor_maniskill.eval.rows.EpisodeRow`. It never raises for a failing episode: the
exception text goes into ``row.error`` and the row counts as a failure, so a run goes on.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .config import EvalConfig, config_hash
from .rows import EpisodeRow, RowKey

__all__ = ["EvalConfig", "EvalTask", "config_hash", "run_task"]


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
    # imported on first use: the driver and the backends handle tasks as data and need none of
    # the simulator, perception or policy code behind an episode
    from .episode_task import run_episode_task

    return run_episode_task(task)
