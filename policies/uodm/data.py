"""Reading the Housekeep AMT annotations and pair files for UODM, with row-level errors.

Only the standard library's ``csv`` module is used (``policies`` does not depend on pandas).
"""

from __future__ import annotations

import csv
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

AMT_COLUMNS = (
    "object",
    "room",
    "receptacle",
    "n_correct",
    "n_misplaced",
    "n_implausible",
    "mean_inverse_rank_score",
    "label",
    "object_split",
)
PAIR_COLUMNS = ("object", "room", "receptacle")
LABELS = ("probable", "implausible")
SCORE_TARGETS = ("inverse_rank", "misplaced", "misplaced_first")
"""What the Ranking Network regresses on (see :func:`ranking_target`)."""


class UODMDataError(ValueError):
    """A data file is missing, lacks columns, or has a bad row (the message names file and row)."""


def words(label: str) -> str:
    """Turn a snake_case label into the words the encoder reads: ``'bath_sheet'`` → ``'bath sheet'``."""
    return " ".join(label.replace("_", " ").replace("-", " ").split()).lower()


def receptacle_phrase(room: str, receptacle: str) -> str:
    """The room-receptacle text embedded as one phrase, e.g. ``'sink in the bathroom'``."""
    return f"{words(receptacle)} in the {words(room)}"


def pair_phrase(obj: str, room: str, receptacle: str) -> str:
    """The whole (object, room, receptacle) triple as one text, e.g. ``'towel in the sink in the
    bathroom'``: the feature term ``t`` embeds it, so the encoder itself relates the three."""
    return f"{words(obj)} in the {receptacle_phrase(room, receptacle)}"


@dataclass(frozen=True)
class AMTRow:
    """One annotated object-room-receptacle triple of the Housekeep AMT data."""

    object: str
    room: str
    receptacle: str
    n_correct: int
    n_misplaced: int
    n_implausible: int
    mean_inverse_rank_score: float
    label: str
    object_split: str

    @property
    def probable(self) -> bool:
        return self.label == "probable"


def ranking_target(row: AMTRow, target: str = "inverse_rank") -> float:
    """The score in [0, 1] a Ranking Network learns for ``row``.

    - ``inverse_rank``: the AMT mean inverse rank (the paper's ground-truth score; a receptacle
      ranked early in an annotator's "correct" or "misplaced" list scores alike);
    - ``misplaced``: the fraction of annotators who listed it as a place the object is found
      misplaced (``n_misplaced / 10``);
    - ``misplaced_first``: the paper's stated preference order, misplaced before correct before
      implausible: ``(n_misplaced + 0.5 n_correct) / 10``.
    """
    n = row.n_correct + row.n_misplaced + row.n_implausible
    if target == "inverse_rank":
        return row.mean_inverse_rank_score
    if target == "misplaced":
        return row.n_misplaced / n if n else 0.0
    if target == "misplaced_first":
        return (row.n_misplaced + 0.5 * row.n_correct) / n if n else 0.0
    raise ValueError(f"unknown ranking target {target!r}; known: {', '.join(SCORE_TARGETS)}")


@dataclass(frozen=True)
class Pair:
    """One (object, room, receptacle) query of a pairs file, with the row it came from."""

    object: str
    room: str
    receptacle: str
    row: int


def _open_rows(path: Path, required: Iterable[str]) -> tuple[list[str], list[tuple[int, dict]]]:
    path = Path(path)
    if not path.is_file():
        raise UODMDataError(f"{path}: file not found")
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        header = list(reader.fieldnames or [])
        missing = [c for c in required if c not in header]
        if missing:
            raise UODMDataError(
                f"{path}: missing column(s) {', '.join(missing)} (header has: {', '.join(header) or 'nothing'})"
            )
        # Row numbers count the header as row 1, as a spreadsheet shows them.
        rows = [(i, r) for i, r in enumerate(reader, start=2)]
    return header, rows


def _text_field(path: Path, row_no: int, row: dict, field: str) -> str:
    value = row.get(field)
    if value is None:
        raise UODMDataError(f"{path}: row {row_no}: field {field!r} is missing (short row)")
    value = value.strip()
    if not value or not words(value):
        raise UODMDataError(f"{path}: row {row_no}: field {field!r} is empty")
    return value


def read_pairs(path: Path | str) -> tuple[list[str], list[Pair], list[dict]]:
    """Read a pairs CSV with columns object, room, receptacle (others are kept, unused).

    Returns ``(header, pairs, raw_rows)``; raises :class:`UODMDataError` naming the row of any
    empty label.
    """
    path = Path(path)
    header, rows = _open_rows(path, PAIR_COLUMNS)
    pairs = []
    for row_no, r in rows:
        vals = [_text_field(path, row_no, r, c) for c in PAIR_COLUMNS]
        pairs.append(Pair(*vals, row=row_no))
    if not pairs:
        raise UODMDataError(f"{path}: no data rows")
    return header, pairs, [r for _, r in rows]


def read_amt(path: Path | str) -> list[AMTRow]:
    """Read the AMT object-room-receptacle CSV, checking every field of every row."""
    path = Path(path)
    _, rows = _open_rows(path, AMT_COLUMNS)
    out = []
    for row_no, r in rows:
        obj, room, rec = (_text_field(path, row_no, r, c) for c in PAIR_COLUMNS)
        try:
            counts = [int(r[c]) for c in ("n_correct", "n_misplaced", "n_implausible")]
            score = float(r["mean_inverse_rank_score"])
        except (TypeError, ValueError) as e:
            raise UODMDataError(f"{path}: row {row_no}: bad number ({e})") from e
        if not 0.0 <= score <= 1.0:
            raise UODMDataError(
                f"{path}: row {row_no}: mean_inverse_rank_score {score} outside [0, 1]"
            )
        label = (r.get("label") or "").strip()
        if label not in LABELS:
            raise UODMDataError(f"{path}: row {row_no}: label {label!r} is not one of {LABELS}")
        split = _text_field(path, row_no, r, "object_split")
        out.append(AMTRow(obj, room, rec, *counts, score, label, split))
    if not out:
        raise UODMDataError(f"{path}: no data rows")
    return out


def split_rows(rows: list[AMTRow], split: str, path: Path | str = "data") -> list[AMTRow]:
    """Rows of one object split; an unknown split is an error listing the ones present."""
    chosen = [r for r in rows if r.object_split == split]
    if not chosen:
        present = sorted({r.object_split for r in rows})
        raise UODMDataError(f"{path}: no rows with object_split={split!r} (present: {present})")
    return chosen


# Training-time label augmentation: Housekeep's room and receptacle names next to the names an
# apartment generator is likely to use for the same thing. Each training epoch swaps a label
# for a synonym with some probability, so the networks learn from the words' meaning rather
# than from 49 fixed strings.
ROOM_SYNONYMS: dict[str, tuple[str, ...]] = {
    "corridor": ("hallway", "hall"),
    "home_office": ("office", "study"),
    "childs_room": ("kids_room", "nursery"),
    "utility_room": ("laundry_room",),
    "television_room": ("tv_room", "den"),
    "lobby": ("entrance_hall", "foyer"),
    "pantry_room": ("pantry",),
    "exercise_room": ("gym",),
    "storage_room": ("storeroom",),
    "living_room": ("lounge",),
}
RECEPTACLE_SYNONYMS: dict[str, tuple[str, ...]] = {
    "top_cabinet": ("wall_cabinet", "upper_cabinet"),
    "bottom_cabinet": ("cupboard", "base_cabinet"),
    "chest": ("chest_of_drawers", "dresser"),
    "sofa_chair": ("armchair",),
    "sofa": ("couch",),
    "shelf": ("shelves", "shelving_unit"),
    "table": ("side_table",),
    "cooktop": ("hob",),
    "speaker_system": ("stereo",),
    "washer": ("washing_machine",),
    "dryer": ("tumble_dryer",),
    "fridge": ("refrigerator",),
    "carpet": ("rug",),
    "basket": ("hamper",),
}


PROJECT_RECEPTACLE_ALIASES: dict[str, str] = {
    "kitchen_cabinet": "bottom_cabinet",
    "bathroom_cabinet": "bottom_cabinet",
    "sideboard": "bottom_cabinet",
    "filing_cabinet": "bottom_cabinet",
    "shoe_cabinet": "bottom_cabinet",
    "tv_stand": "bottom_cabinet",
    "nightstand": "chest",
    "wardrobe": "chest",
    "bookshelf": "shelf",
    "pantry_shelf": "shelf",
    "towel_shelf": "shelf",
    "laundry_shelf": "shelf",
    "dining_table": "table",
    "desk": "table",
    "kitchen_island": "counter",
    "kitchen_sink": "sink",
    "bathroom_sink": "sink",
}
"""Receptacle categories of the project's apartments that Housekeep has under another name.

The networks only ever saw Housekeep's 32 receptacle names (and the synonyms above); a name
such as ``nightstand`` is far from all of them in embedding space and gets an uninformed
score. Scoring maps it to the Housekeep category it is an instance of first."""


def _inverse(table: dict[str, tuple[str, ...]]) -> dict[str, str]:
    return {syn: canon for canon, syns in table.items() for syn in syns}


_ROOM_CANON = _inverse(ROOM_SYNONYMS)
_RECEPTACLE_CANON = {**_inverse(RECEPTACLE_SYNONYMS), **PROJECT_RECEPTACLE_ALIASES}


def canonical_room(room: str) -> str:
    """The Housekeep room type a room label names (``office`` → ``home_office``), else itself."""
    return _ROOM_CANON.get(room, room)


def canonical_receptacle(receptacle: str) -> str:
    """The Housekeep receptacle a category names (``nightstand`` → ``chest``), else itself."""
    return _RECEPTACLE_CANON.get(receptacle, receptacle)
