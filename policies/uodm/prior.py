"""The object-blind receptacle prior: UODM's baseline, and the scorer of ``ours-prior``.

Each (room, receptacle) pair scores the mean relevance (by default the AMT mean inverse rank)
it has over the training objects; the object's label is ignored. On Housekeep the mean inverse
rank is computed within a room, so rooms with few receptacles score high for almost every
object: this prior is what that, and the plain "where do things go" frequencies, explain
without any object-specific knowledge. It has the ranking calls of :class:`~.model.UODM`
(``score_pairs``, ``score_matrix``, ``rank_receptacles_batch``, ``rank_receptacles``), so a
searcher can use either.

Labels go through the same alias mapping as UODM's scoring (:func:`~.data.canonical_room`,
:func:`~.data.canonical_receptacle`: ``office`` → ``home_office``, ``nightstand`` → ``chest``):
the prior has no data on a name Housekeep lacks. A pair still without data (Housekeep has no
``bookshelf`` in a ``dining_room``) gets, in this order, the receptacle's mean over the rooms
that have it, the room's mean over its receptacles, the overall mean (``strict=False``, the
default, what a searcher uses), or raises :class:`PriorLabelError` (``strict=True``).

The file is a small JSON, built by ``mopor uodm prior --data CSV --out FILE``; the shipped one
is ``policies/weights/uodm_prior.json``.
"""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .data import AMTRow, canonical_receptacle, canonical_room, ranking_target
from .model import ReceptacleRanker
from .vocabulary import label_key

PRIOR_FORMAT = "mopor-uodm-prior"
PRIOR_VERSION = 1
SHIPPED_PRIOR = Path(__file__).resolve().parent.parent / "weights" / "uodm_prior.json"


class PriorLabelError(KeyError):
    """A (room, receptacle) pair the prior has no data for (``strict=True``), or a bad prior file."""

    def __str__(self) -> str:
        return str(self.args[0])


def _canon(room: str, receptacle: str) -> tuple[str, str]:
    return canonical_room(label_key(room)), canonical_receptacle(label_key(receptacle))


@dataclass(frozen=True)
class ReceptaclePrior(ReceptacleRanker):
    """Mean relevance of each (room, receptacle) pair over the training objects (object-blind)."""

    pairs: dict[tuple[str, str], float]
    """(Housekeep room, Housekeep receptacle) → mean relevance over the training objects."""
    target: str = "inverse_rank"
    """The relevance averaged (:func:`~.data.ranking_target`)."""
    n_objects: int = 0
    """How many training objects the means are over."""
    strict: bool = False
    """True: a pair without data raises :class:`PriorLabelError` instead of the fallback."""
    _by_receptacle: dict[str, float] = field(init=False, repr=False, compare=False)
    _by_room: dict[str, float] = field(init=False, repr=False, compare=False)
    _overall: float = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if not self.pairs:
            raise PriorLabelError("a receptacle prior needs at least one (room, receptacle) pair")
        rec, room = defaultdict(list), defaultdict(list)
        for (r, c), v in self.pairs.items():
            rec[c].append(v)
            room[r].append(v)
        object.__setattr__(self, "_by_receptacle", {k: float(np.mean(v)) for k, v in rec.items()})
        object.__setattr__(self, "_by_room", {k: float(np.mean(v)) for k, v in room.items()})
        object.__setattr__(self, "_overall", float(np.mean(list(self.pairs.values()))))

    # ---- building and files ----------------------------------------------------------------
    @classmethod
    def from_rows(cls, rows: Iterable[AMTRow], target: str = "inverse_rank") -> ReceptaclePrior:
        """The prior of training rows: each pair's mean ``target`` over the objects that have it."""
        acc: dict[tuple[str, str], list[float]] = defaultdict(list)
        objects = set()
        for r in rows:
            acc[(r.room, r.receptacle)].append(ranking_target(r, target))
            objects.add(r.object)
        # rounded as the file stores them: a prior built and one loaded score alike
        return cls({k: round(float(np.mean(v)), 6) for k, v in acc.items()}, target, len(objects))

    def to_dict(self) -> dict:
        return {
            "format": PRIOR_FORMAT,
            "version": PRIOR_VERSION,
            "target": self.target,
            "n_objects": self.n_objects,
            "pairs": [[r, c, v] for (r, c), v in sorted(self.pairs.items())],
        }

    def save(self, path: Path | str) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        d = self.to_dict()
        head = {k: v for k, v in d.items() if k != "pairs"}
        rows = ",\n".join("  " + json.dumps(p) for p in d["pairs"])  # one pair a line: diffs read well
        path.write_text(json.dumps(head)[:-1] + ', "pairs": [\n' + rows + "\n]}\n", encoding="utf-8")
        return path

    @classmethod
    def load(cls, path: Path | str | None = None, strict: bool = False) -> ReceptaclePrior:
        """Read a prior file (default: the shipped ``policies/weights/uodm_prior.json``)."""
        path = Path(path) if path is not None else SHIPPED_PRIOR
        try:
            d = json.loads(path.read_text(encoding="utf-8"))
        except OSError as e:
            raise PriorLabelError(
                f"receptacle prior not found or unreadable: {path} ({e}); build one with "
                "'mopor uodm prior --data CSV --out FILE'"
            ) from e
        except ValueError as e:
            raise PriorLabelError(f"{path}: not a receptacle prior (not JSON: {e})") from e
        if not isinstance(d, dict) or d.get("format") != PRIOR_FORMAT or d.get("version") != PRIOR_VERSION:
            raise PriorLabelError(f"{path}: not a {PRIOR_FORMAT!r} file of version {PRIOR_VERSION}")
        try:
            pairs = {(str(r), str(c)): float(v) for r, c, v in d["pairs"]}
        except (KeyError, TypeError, ValueError) as e:
            raise PriorLabelError(f"{path}: bad 'pairs' list ({e})") from e
        return cls(pairs, str(d.get("target", "inverse_rank")), int(d.get("n_objects", 0)), strict)

    # ---- scoring ---------------------------------------------------------------------------
    def has_data(self, room: str, receptacle: str) -> bool:
        """Whether the pair (after the alias mapping) has training data of its own."""
        return _canon(room, receptacle) in self.pairs

    def score(self, room: str, receptacle: str) -> float:
        """The prior of one pair (the fallback, or an error when ``strict``, without data)."""
        key = _canon(room, receptacle)
        if key in self.pairs:
            return self.pairs[key]
        if self.strict:
            raise PriorLabelError(
                f"the receptacle prior has no data for receptacle {receptacle!r} in room {room!r} "
                f"(read as {key[1]!r} in {key[0]!r})"
            )
        room_c, rec_c = key
        if rec_c in self._by_receptacle:
            return self._by_receptacle[rec_c]
        return self._by_room.get(room_c, self._overall)

    def score_pairs(
        self, objects: Sequence[str], rooms: Sequence[str], receptacles: Sequence[str]
    ) -> np.ndarray:
        """The prior of each pair; ``objects`` only fixes the length (the prior ignores them)."""
        if not (len(objects) == len(rooms) == len(receptacles)):
            raise ValueError("objects, rooms and receptacles must have the same length")
        memo: dict[tuple[str, str], float] = {}
        out = np.empty(len(rooms))
        for i, (r, c) in enumerate(zip(rooms, receptacles)):
            if (r, c) not in memo:
                memo[(r, c)] = self.score(r, c)
            out[i] = memo[(r, c)]
        return out


def build_prior(rows: Sequence[AMTRow], split: str = "train", target: str = "inverse_rank") -> ReceptaclePrior:
    """The prior of the ``split`` rows (Housekeep's train objects for the shipped file)."""
    from .data import split_rows

    return ReceptaclePrior.from_rows(split_rows(list(rows), split), target)


__all__ = ["PRIOR_FORMAT", "SHIPPED_PRIOR", "PriorLabelError", "ReceptaclePrior", "build_prior"]
