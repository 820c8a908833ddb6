"""The semantic classes of the learned segmenter: background, every object category, every
receptacle category (fixed order, from the catalogs), and per-pixel targets from a segment table.

The targets are the training labels of :mod:`.segnet`: rendered frames labelled from the
simulator's segmentation (what each segmentation id denotes). Walls, floor, the agent and
anything the table does not know are background. The learned perception mode never reads the
segment table (docs/design.md, "Learned perception").
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from mopor_maniskill.core.object_catalog import OBJECT_CATEGORIES
from mopor_maniskill.core.receptacle_catalog import RECEPTACLE_CATEGORIES

__all__ = ["BACKGROUND", "CLASS_NAMES", "FIRST_RECEPTACLE", "N_CLASSES", "OBJECT_CLASSES", "RECEPTACLE_CLASSES",
           "class_index", "class_kind", "instance_map", "label_map"]

BACKGROUND = 0
OBJECT_CLASSES: tuple[str, ...] = tuple(sorted(OBJECT_CATEGORIES))
RECEPTACLE_CLASSES: tuple[str, ...] = tuple(sorted(RECEPTACLE_CATEGORIES))
CLASS_NAMES: tuple[str, ...] = ("background", *OBJECT_CLASSES, *RECEPTACLE_CLASSES)
"""Class ``k`` of the network's output: 0 background, then objects, then receptacles."""
N_CLASSES = len(CLASS_NAMES)
FIRST_RECEPTACLE = 1 + len(OBJECT_CLASSES)
"""The first receptacle class: classes 1 .. FIRST_RECEPTACLE - 1 are objects."""
_INDEX = {("object", c): 1 + i for i, c in enumerate(OBJECT_CLASSES)} | \
    {("receptacle", c): FIRST_RECEPTACLE + i for i, c in enumerate(RECEPTACLE_CLASSES)}


def class_index(kind: str, category: str) -> int:
    """The class of an object or receptacle category; 0 (background) for anything else."""
    return _INDEX.get((kind, category), BACKGROUND)


def class_kind(k: int) -> str:
    """'object', 'receptacle' or 'background' for class ``k``."""
    if k <= BACKGROUND or k >= N_CLASSES:
        return "background"
    return "object" if k < FIRST_RECEPTACLE else "receptacle"


def _lut(segment_table: Mapping[int, object], value) -> np.ndarray:
    n = max([int(s) for s in segment_table] + [0]) + 1
    lut = np.zeros(n, dtype=np.int64)
    for sid, info in segment_table.items():
        lut[int(sid)] = value(info)
    return lut


def label_map(segmentation: np.ndarray, segment_table: Mapping[int, object]) -> np.ndarray:
    """Per-pixel class (uint8, H x W) of a segmentation image: the training target."""
    lut = _lut(segment_table, lambda info: class_index(info.kind, info.category))
    seg = np.asarray(segmentation, dtype=np.int64)
    ok = (seg >= 0) & (seg < len(lut))
    return np.where(ok, lut[np.clip(seg, 0, len(lut) - 1)], BACKGROUND).astype(np.uint8)


def instance_map(segmentation: np.ndarray, segment_table: Mapping[int, object],
                 codes: Mapping[tuple[str, str], int]) -> np.ndarray:
    """Per-pixel instance code (uint16, 0: none) from ``codes`` ((kind, id) -> code >= 1); the
    links of one articulated receptacle share their receptacle's code."""
    lut = _lut(segment_table, lambda info: codes.get((info.kind, info.id), 0))
    seg = np.asarray(segmentation, dtype=np.int64)
    ok = (seg >= 0) & (seg < len(lut))
    return np.where(ok, lut[np.clip(seg, 0, len(lut) - 1)], 0).astype(np.uint16)
