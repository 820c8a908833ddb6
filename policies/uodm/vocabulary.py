"""Which labels UODM has grounds to score: its training vocabulary and the project's catalogs.

UODM embeds any text, so a label it never saw (``moon_base``) still gets a score, often a
confident one. :func:`unknown_labels` finds the labels of a query that are in neither the
training vocabulary of the checkpoint nor the project's object, receptacle and room catalogs,
so ``mopor uodm score`` can say so. Labels are compared as the encoder reads them
(:func:`~.data.words`: case, spaces and underscores do not matter) after the alias mapping the
scoring applies (:func:`~.data.canonical_room`, :func:`~.data.canonical_receptacle`).

A checkpoint written by ``mopor uodm train`` keeps its vocabulary in ``train_info``; one without
(the shipped ``uodm.pt``) may have it beside it, in ``<name>.vocab.json``.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from mopor_maniskill.core.object_catalog import OBJECT_CATEGORIES
from mopor_maniskill.core.receptacle_catalog import RECEPTACLE_CATEGORIES, ROOM_FURNISHING

from .data import (
    PROJECT_RECEPTACLE_ALIASES,
    RECEPTACLE_SYNONYMS,
    ROOM_SYNONYMS,
    AMTRow,
    canonical_receptacle,
    canonical_room,
    words,
)

FIELDS = ("object", "room", "receptacle")


def label_key(label: str) -> str:
    """``'Wine Glass'``, ``'wine_glass'`` → ``'wine_glass'``."""
    return words(label).replace(" ", "_")


def _keys(labels: Iterable[str]) -> frozenset[str]:
    return frozenset(label_key(x) for x in labels)


@dataclass(frozen=True)
class Vocabulary:
    """Object, room and receptacle labels (as :func:`label_key` forms)."""

    objects: frozenset[str] = frozenset()
    rooms: frozenset[str] = frozenset()
    receptacles: frozenset[str] = frozenset()

    def __or__(self, other: Vocabulary) -> Vocabulary:
        return Vocabulary(self.objects | other.objects, self.rooms | other.rooms,
                          self.receptacles | other.receptacles)

    @classmethod
    def of_rows(cls, rows: Iterable[AMTRow]) -> Vocabulary:
        """The labels of training rows, with the room and receptacle synonyms that training swaps
        in (:data:`~.data.ROOM_SYNONYMS`, :data:`~.data.RECEPTACLE_SYNONYMS`)."""
        rows = list(rows)
        return cls(_keys(r.object for r in rows), _keys(r.room for r in rows),
                   _keys(r.receptacle for r in rows)) | _synonyms()

    def to_dict(self) -> dict[str, list[str]]:
        return {"objects": sorted(self.objects), "rooms": sorted(self.rooms),
                "receptacles": sorted(self.receptacles)}

    @classmethod
    def from_dict(cls, d: dict) -> Vocabulary:
        return cls(_keys(d.get("objects", ())), _keys(d.get("rooms", ())), _keys(d.get("receptacles", ())))


def _synonyms() -> Vocabulary:
    rooms = [*ROOM_SYNONYMS, *(s for syns in ROOM_SYNONYMS.values() for s in syns)]
    recs = [*RECEPTACLE_SYNONYMS, *(s for syns in RECEPTACLE_SYNONYMS.values() for s in syns)]
    return Vocabulary(rooms=_keys(rooms), receptacles=_keys(recs))


def catalog_vocabulary() -> Vocabulary:
    """The project's catalogs: object categories, receptacle categories (and their Housekeep
    aliases, :data:`~.data.PROJECT_RECEPTACLE_ALIASES`) and room types."""
    return Vocabulary(_keys(OBJECT_CATEGORIES), _keys(ROOM_FURNISHING),
                      _keys([*RECEPTACLE_CATEGORIES, *PROJECT_RECEPTACLE_ALIASES])) | _synonyms()


def sidecar_path(checkpoint: Path | str) -> Path:
    """``uodm.pt`` → ``uodm.vocab.json``."""
    return Path(checkpoint).with_suffix(".vocab.json")


def read_sidecar(checkpoint: Path | str) -> dict | None:
    """The vocabulary dict stored beside ``checkpoint``, or None when there is none (or it is
    unreadable: the vocabulary only decides warnings)."""
    path = sidecar_path(checkpoint)
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return d if isinstance(d, dict) else None


def unknown_labels(vocabulary: Vocabulary, objects: Sequence[str], rooms: Sequence[str],
                   receptacles: Sequence[str]) -> dict[str, list[str]]:
    """Per field (``object``, ``room``, ``receptacle``), the distinct labels (as given, sorted) that
    ``vocabulary`` does not hold after the scoring's alias mapping; fields with none are left out."""
    known = {"object": vocabulary.objects, "room": vocabulary.rooms, "receptacle": vocabulary.receptacles}
    canon = {"object": lambda k: k, "room": canonical_room, "receptacle": canonical_receptacle}
    out = {}
    for field, labels in zip(FIELDS, (objects, rooms, receptacles)):
        bad = sorted({x for x in labels if canon[field](label_key(x)) not in known[field]
                      and label_key(x) not in known[field]})
        if bad:
            out[field] = bad
    return out


def describe_unknown(unknown: dict[str, list[str]], limit: int = 8) -> str:
    """``"room 'moon_base'; object 'zorb', 'blip'"``, at most ``limit`` labels per field."""
    parts = []
    for field in FIELDS:
        labels = unknown.get(field, [])
        if labels:
            shown = ", ".join(repr(x) for x in labels[:limit])
            more = f" and {len(labels) - limit} more" if len(labels) > limit else ""
            parts.append(f"{field} {shown}{more}")
    return "; ".join(parts)
