"""One evaluation result row: an (episode, method) pair (docs/design.md, "EpisodeRow and episodes.csv").

The row is the unit every backend returns and the driver writes; ``key`` identifies it for
``--resume`` and shard merging before the episode is even generated (split, seed, index, method).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

__all__ = ["COLUMNS", "EpisodeRow", "RowKey"]

RowKey = tuple[str, int, int, str]
"""(split, seed, episode_index, method)."""


@dataclass(frozen=True)
class EpisodeRow:
    """Metrics of one method on one episode.

    ``success`` is the env's verdict at the end (docs/design.md, Metrics). ``n_steps`` counts high-level
    actions (pick-places, buffer moves included, and search attempts). ``ttl_m`` is the metres
    the base travelled in the rearrangement phase of a successful episode (NaN otherwise);
    ``traversal_m`` the same metres whatever the outcome. ``oracle_ttl_m`` is the ``oracle``
    method's ``ttl_m`` on the same episode (filled when the run includes it, else NaN).
    ``error`` is empty unless the episode crashed or hit a limit (then ``success`` is False).
    """

    episode_id: str
    split: str
    method: str
    seed: int
    episode_index: int
    n_objects: int
    n_visible: int
    n_po: int
    n_fo: int
    n_swap_pairs: int
    success: bool
    n_steps: int
    n_search_attempts: int
    n_unseen_found: int
    srn: float
    eod: float
    ttl_m: float
    traversal_m: float
    oracle_ttl_m: float
    exploration_m: float
    perception_s: float
    planning_s: float
    skills_s: float
    wall_s: float
    error: str
    config_hash: str
    git_sha: str

    @property
    def key(self) -> RowKey:
        return (self.split, int(self.seed), int(self.episode_index), self.method)

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, d: dict) -> EpisodeRow:
        """From a CSV record (strings) or a dict of typed values; missing or unknown columns are an error."""
        names = [f.name for f in fields(cls)]
        missing = [n for n in names if n not in d]
        if missing:
            raise ValueError(f"episode row is missing columns {missing}")
        out = {}
        for f in fields(cls):
            v = d[f.name]
            if f.type == "bool":
                out[f.name] = v if isinstance(v, bool) else str(v).strip().lower() in ("true", "1")
            elif f.type == "int":
                out[f.name] = int(v)
            elif f.type == "float":
                out[f.name] = math.nan if v in ("", None, "nan", "NaN") else float(v)
            else:
                out[f.name] = "" if v is None or (isinstance(v, float) and math.isnan(v)) else str(v)
        return cls(**out)


COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(EpisodeRow))
