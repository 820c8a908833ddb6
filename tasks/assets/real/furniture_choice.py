"""Which Sweet Home 3D model a receptacle category uses at a size, decided deterministically.

An explicit, hand-checked candidate list per receptacle category (BlendSwap CC-0 preferred,
then CC-BY libraries) and, for categories not in that list, the catalog's ``sh3d_name``
matched as a whole word against model names. A candidate is accepted only when fitting it to
the requested size stretches its axes by at most :data:`MAX_FURNITURE_STRETCH` relative to each
other (and, for open shelving, when its boards meet the primitive's shelves); otherwise there
is no real visual and the reason says why.
"""

from __future__ import annotations

import re

import numpy as np

from mopor_maniskill.core.furniture import build_furniture
from mopor_maniskill.core.receptacle_catalog import receptacle_category

from .fitting import check_size, stretch_of
from .sh3d import LIBRARY_ORDER, Sh3dModel

__all__ = ["FURNITURE_CANDIDATES", "MAX_FURNITURE_STRETCH", "SHELF_TOLERANCE_M", "SURFACE_FIT_CATEGORIES",
           "candidate_models", "check_fit", "choose_furniture", "support_fraction", "tile_units",
           "unit_boxes"]

MAX_FURNITURE_STRETCH = 1.6

# Receptacle category -> candidate models in preference order. A candidate is a tuple of
# catalog ids; more than one id means a run of units side by side along x (the ids cycled), one
# unit per ~nominal width, as a kitchen counter is built from base cabinets. Chosen by looking at
# the library icons and the catalog sizes.
FURNITURE_CANDIDATES: dict[str, tuple[tuple[str, ...], ...]] = {
    "fridge": (("Blend Swap CC-0#largeFridge",), ("Blend Swap CC-0#refrigerator",)),
    "kitchen_cabinet": (("Blend Swap CC-0#lowerCabinet", "Blend Swap CC-0#lowerCabinet"),
                        ("Blend Swap CC-BY#kitchenLowerCabinet",)),
    "counter": (("Blend Swap CC-0#drawersCabinet", "Blend Swap CC-0#lowerCabinet"),),
    "kitchen_sink": (("Blend Swap CC-0#sinkCabinet", "Blend Swap CC-0#lowerCabinet"),
                     ("Blend Swap CC-BY#kitchenSink",)),
    "kitchen_island": (("Blend Swap CC-BY#kitchenIsland",),),
    "pantry_shelf": (("Kator Legaz#utility-shelving",), ("Scopia#kids_shelves",)),
    "dining_table": (("Blend Swap CC-BY#table",), ("Scopia#white_kitchen_table",)),
    "sideboard": (("Blend Swap CC-BY#chest",), ("Blend Swap CC-BY#dresserWithDrawers",)),
    "sofa": (("Blend Swap CC-0#couch",), ("Blend Swap CC-0#winchesterSofa",)),
    "armchair": (("Blend Swap CC-0#armchair2",), ("Blend Swap CC-0#modernArmchair",)),
    "coffee_table": (("Blend Swap CC-BY#coffeeTable",),),
    "tv_stand": (("Blend Swap CC-BY#tvStand",),),
    "bookshelf": (("Kator Legaz#utility-shelving",), ("Scopia#kids_shelves",)),
    "side_table": (("Blend Swap CC-0#bedsideTable2",), ("Blend Swap CC-BY#bedsideTable",)),
    "bed": (("Blend Swap CC-0#bed2",), ("Blend Swap CC-0#bed1",)),
    "nightstand": (("Blend Swap CC-0#bedsideTable2",), ("Blend Swap CC-BY#bedsideTable",)),
    "wardrobe": (("Blend Swap CC-BY#wardrobe2",), ("Blend Swap CC-BY#wardrobe",)),
    "dresser": (("Blend Swap CC-BY#chest",), ("Blend Swap CC-BY#dresserWithDrawers",)),
    "desk": (("Blend Swap CC-0#lbDesk",), ("Blend Swap CC-BY#simpleDesk",)),
    "filing_cabinet": (("Kator Legaz#filing-cabinet",),),
    "bathroom_cabinet": (("Blend Swap CC-0#upperCabinet",),),
    "bathroom_sink": (("Blend Swap CC-0#modernVanity",),),
    "toilet": (("Blend Swap CC-0#toiletsUnit",), ("Blend Swap CC-BY#toilets_unit_jay_hardy",)),
    "bathtub": (("Blend Swap CC-BY#bath_jay_hardy",),),
    "towel_shelf": (("Kator Legaz#utility-shelving",), ("Scopia#kids_shelves",)),
    "shoe_cabinet": (("Blend Swap CC-BY#kitchenUpperCabinet",),),
    "console_table": (),
    "laundry_shelf": (("Kator Legaz#utility-shelving",), ("Scopia#kids_shelves",)),
}
_NO_MODEL_REASONS = {
    "console_table": "no narrow console table in the Sweet Home 3D libraries (the nearest are "
                     "desks and dining tables, at twice the depth)",
}
# Support heights (cm, in the model's own catalog units) measured from the geometry where the
# catalog gives none and the top of the bounding box is not where things rest.
_SUPPORT_OVERRIDES_CM = {"Blend Swap CC-0#sinkCabinet": 88.5}

# Open shelving: heights of the boards things rest on, as fractions of the model's height,
# measured from the converted geometry (area of upward faces per 1 cm bin). An open-shelf
# category takes a model only if these boards lie within SHELF_TOLERANCE_M of the primitive's
# shelves, or objects would float between the boards. (BlendSwap CC-0 "bookcase" has the right
# boards but opaque glass doors, so it is not a candidate.)
_SHELF_BOARDS = {
    "Kator Legaz#utility-shelving": (0.05, 0.275, 0.517, 0.775, 1.0),
    "Scopia#kids_shelves": (0.037, 0.22, 0.461, 0.645, 0.797, 1.0),
}
SHELF_TOLERANCE_M = 0.05

# Receptacle categories whose catalog height is the height of the resting surface while the
# primitive (and any real model) rises above it: headboard, taps and splashback. Pass
# ``fit="surface"`` for these so the model's surface, not its top, lands at the given height.
SURFACE_FIT_CATEGORIES = frozenset({"bed", "kitchen_sink", "bathroom_sink"})


def candidate_models(category: str, models: dict[str, Sh3dModel]) -> tuple[tuple[str, ...], ...]:
    """The candidate catalog ids of a receptacle category, in preference order (see the module)."""
    if category in FURNITURE_CANDIDATES:
        return FURNITURE_CANDIDATES[category]
    word = receptacle_category(category).sh3d_name.strip().lower()
    if not word:
        return ()
    pattern = re.compile(r"\b" + re.escape(word) + r"\b", re.IGNORECASE)
    order = {lib: k for k, lib in enumerate(LIBRARY_ORDER)}
    hits = [m for m in models.values() if pattern.search(m.name)]
    hits.sort(key=lambda m: (order.get(m.library, len(order)), m.model_id))
    return tuple((m.model_id,) for m in hits)


def choose_furniture(category: str, size, fit: str, models: dict[str, Sh3dModel]):
    """``(units, stretch)``: the models of ``models`` a category uses at ``size``, or a str saying
    why none."""
    receptacle_category(category)
    size_m = check_size(size, f"furniture size for {category!r}")
    check_fit(fit)
    candidates = candidate_models(category, models)
    if not candidates:
        return _NO_MODEL_REASONS.get(category, f"no Sweet Home 3D model matches {category!r}")
    rejected = []
    for ids in candidates:
        missing = [i for i in ids if i not in models]
        if missing:
            rejected.append(f"{missing[0]} is not in the installed libraries")
            continue
        units = tile_units(tuple(models[i] for i in ids), size_m[0])
        boxes = unit_boxes(units, size_m, fit)
        if boxes is None:
            rejected.append(f"{'+'.join(ids)} has no resting surface for fit='surface'")
            continue
        stretch = max(stretch_of(box / np.array(m.oriented_size_m())) for m, (box, _) in zip(units, boxes))
        shelf_problem = shelf_mismatch(category, units, size_m)
        if shelf_problem:
            rejected.append(shelf_problem)
            continue
        if stretch <= MAX_FURNITURE_STRETCH:
            return units, stretch
        rejected.append(f"{'+'.join(ids)} would be stretched {stretch:.2f}x "
                        f"(limit {MAX_FURNITURE_STRETCH})")
    size_txt = "x".join(f"{v:g}" for v in size_m)
    return f"no acceptable model for {category!r} at {size_txt} m (fit={fit!r}): " + "; ".join(rejected)


def tile_units(parts: tuple[Sh3dModel, ...], width_m: float) -> list[Sh3dModel]:
    """One model, or a run of ``parts`` (cycled) with one unit per nominal unit width."""
    if len(parts) == 1:
        return [parts[0]]
    nominal = float(np.mean([p.width_cm for p in parts])) / 100
    n = max(1, round(width_m / nominal))
    return [parts[k % len(parts)] for k in range(n)]


def support_fraction(model: Sh3dModel) -> float | None:
    """Resting height as a fraction of the model's height (None: nothing rests on it)."""
    drop = _SUPPORT_OVERRIDES_CM.get(model.model_id, model.drop_on_top_cm)
    if drop is None:
        return 1.0
    if drop <= 0:
        return None
    return min(drop / model.height_cm, 1.0)


def shelf_mismatch(category: str, units: list[Sh3dModel], size_m: np.ndarray) -> str:
    """Why the model's boards do not match an open-shelf category's shelves ("" if they do)."""
    cat = receptacle_category(category)
    if cat.kind != "open_shelf":
        return ""
    model_id = units[0].model_id
    if len(units) != 1 or model_id not in _SHELF_BOARDS:
        return f"{model_id}: shelf boards not measured, needed for an open shelf"
    primitive = build_furniture(cat.kind, tuple(size_m), **cat.params)
    wanted = sorted(float(s.z) for s in primitive.surfaces)
    boards = [float(f * size_m[2]) for f in _SHELF_BOARDS[model_id]]
    if len(boards) != len(wanted) or max(abs(a - b) for a, b in zip(boards, wanted)) > SHELF_TOLERANCE_M:
        return (f"{model_id} has boards at {_heights(boards)} m, the primitive's shelves are at "
                f"{_heights(wanted)} m (tolerance {SHELF_TOLERANCE_M} m)")
    return ""


def _heights(values) -> str:
    return "[" + ", ".join(f"{v:.2f}" for v in values) + "]"


def check_fit(fit: str) -> None:
    if fit not in ("box", "surface"):
        raise ValueError(f"fit must be 'box' or 'surface', got {fit!r}")


def unit_boxes(units: list[Sh3dModel], size_m: np.ndarray, fit: str):
    """Per unit: target box (w, d, h) and its centre, left to right along x; None if unfit."""
    w, d, h = size_m
    unit_w = w / len(units)
    out = []
    for k, model in enumerate(units):
        height = h
        if fit == "surface":
            frac = support_fraction(model)
            if frac is None:
                return None
            height = h / frac
        out.append((np.array([unit_w, d, height]), np.array([-w / 2 + (k + 0.5) * unit_w, 0.0, height / 2])))
    return out

