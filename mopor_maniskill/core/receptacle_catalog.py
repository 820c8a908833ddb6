"""The project's receptacle catalog: which furniture exists, its size, geometry and rooms.

Written from common sense for this project (not derived from any dataset). Each category names a
procedural geometry kind (:mod:`mopor_maniskill.core.furniture`), a size range, where in a room
it stands (against a wall or free-standing) and, for the ``real`` asset tier, a Sweet Home 3D
catalog id to use as its visual model.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

__all__ = ["RECEPTACLE_CATEGORIES", "ROOM_FURNISHING", "ReceptacleCategory", "receptacle_category"]


@dataclass(frozen=True)
class ReceptacleCategory:
    """One receptacle category.

    ``size_min``/``size_max``: (width, depth, height) ranges in metres. ``placement``: ``wall`` (back
    against a wall, front facing the room) or ``center`` (free-standing). ``kind`` and ``params``
    select the procedural geometry. ``articulated`` is true for kinds with doors or drawers.
    ``sh3d_name``: substring of the Sweet Home 3D furniture name used by the real tier.
    """

    name: str
    kind: str
    size_min: tuple[float, float, float]
    size_max: tuple[float, float, float]
    placement: Literal["wall", "center"] = "wall"
    params: dict = field(default_factory=dict)
    sh3d_name: str = ""

    @property
    def articulated(self) -> bool:
        return self.kind in ("cabinet", "drawers")


_C = ReceptacleCategory
RECEPTACLE_CATEGORIES: dict[str, ReceptacleCategory] = {c.name: c for c in [
    # kitchen
    _C("fridge", "cabinet", (0.65, 0.65, 1.70), (0.80, 0.72, 1.85), params={"n_doors": 1, "n_shelves": 3}, sh3d_name="fridge"),
    _C("kitchen_cabinet", "cabinet", (0.80, 0.55, 0.85), (1.20, 0.60, 0.90), params={"n_doors": 2, "n_shelves": 2}, sh3d_name="cabinet"),
    _C("counter", "solid", (1.00, 0.60, 0.88), (1.60, 0.65, 0.92), sh3d_name="counter"),
    _C("kitchen_sink", "vanity", (0.90, 0.60, 0.88), (1.20, 0.65, 0.92), sh3d_name="sink"),
    _C("kitchen_island", "solid", (1.00, 0.70, 0.88), (1.40, 0.90, 0.92), placement="center", sh3d_name="island"),
    _C("pantry_shelf", "open_shelf", (0.70, 0.35, 1.50), (1.00, 0.40, 1.80), params={"n_shelves": 4}, sh3d_name="shelf"),
    # dining
    _C("dining_table", "table", (1.20, 0.80, 0.74), (1.60, 0.95, 0.76), placement="center", sh3d_name="table"),
    _C("sideboard", "cabinet", (1.20, 0.45, 0.80), (1.60, 0.50, 0.90), params={"n_doors": 2, "n_shelves": 2}, sh3d_name="sideboard"),
    # living
    _C("sofa", "sofa", (1.80, 0.85, 0.80), (2.20, 0.95, 0.90), sh3d_name="sofa"),
    _C("armchair", "sofa", (0.80, 0.80, 0.80), (0.95, 0.90, 0.90), sh3d_name="armchair"),
    _C("coffee_table", "table", (0.90, 0.50, 0.42), (1.20, 0.65, 0.46), placement="center", sh3d_name="coffee table"),
    _C("tv_stand", "drawers", (1.20, 0.45, 0.50), (1.60, 0.50, 0.55), params={"n_drawers": 2}, sh3d_name="tv"),
    _C("bookshelf", "open_shelf", (0.80, 0.32, 1.60), (1.00, 0.38, 1.90), params={"n_shelves": 4}, sh3d_name="bookcase"),
    _C("side_table", "table", (0.45, 0.45, 0.55), (0.55, 0.55, 0.62), sh3d_name="side table"),
    # bedroom
    _C("bed", "bed", (1.40, 2.00, 0.55), (1.80, 2.10, 0.60), sh3d_name="bed"),
    _C("nightstand", "drawers", (0.45, 0.40, 0.55), (0.55, 0.45, 0.60), params={"n_drawers": 2}, sh3d_name="bedside"),
    _C("wardrobe", "cabinet", (1.00, 0.58, 1.80), (1.40, 0.62, 2.00), params={"n_doors": 2, "n_shelves": 3}, sh3d_name="wardrobe"),
    _C("dresser", "drawers", (0.90, 0.48, 0.85), (1.20, 0.52, 0.95), params={"n_drawers": 3}, sh3d_name="chest"),
    # office / study
    _C("desk", "table", (1.10, 0.60, 0.74), (1.40, 0.70, 0.76), sh3d_name="desk"),
    _C("filing_cabinet", "drawers", (0.45, 0.55, 0.70), (0.50, 0.60, 0.75), params={"n_drawers": 3}, sh3d_name="filing"),
    # bathroom
    _C("bathroom_cabinet", "cabinet", (0.60, 0.40, 0.80), (0.80, 0.45, 0.85), params={"n_doors": 1, "n_shelves": 2}, sh3d_name="cabinet"),
    _C("bathroom_sink", "vanity", (0.80, 0.50, 0.85), (1.00, 0.55, 0.88), sh3d_name="washbasin"),
    _C("toilet", "toilet", (0.40, 0.65, 0.75), (0.45, 0.70, 0.80), sh3d_name="toilet"),
    _C("bathtub", "tub", (1.50, 0.70, 0.55), (1.70, 0.75, 0.60), sh3d_name="bath"),
    _C("towel_shelf", "open_shelf", (0.50, 0.30, 1.20), (0.60, 0.35, 1.40), params={"n_shelves": 4}, sh3d_name="shelf"),
    # laundry / hallway
    _C("shoe_cabinet", "cabinet", (0.80, 0.35, 0.90), (1.00, 0.40, 1.00), params={"n_doors": 2, "n_shelves": 2}, sh3d_name="shoe"),
    _C("console_table", "table", (0.90, 0.35, 0.78), (1.10, 0.40, 0.82), sh3d_name="console"),
    _C("laundry_shelf", "open_shelf", (0.80, 0.40, 1.50), (1.00, 0.45, 1.70), params={"n_shelves": 4}, sh3d_name="shelf"),
]}

# Which receptacles furnish each room type, in priority order (first ones are placed first and
# always fit in a normal-size room). Articulated ones appear in every main room type.
ROOM_FURNISHING: dict[str, tuple[str, ...]] = {
    "kitchen": ("fridge", "counter", "kitchen_cabinet", "kitchen_sink", "pantry_shelf", "kitchen_island"),
    "living_room": ("sofa", "coffee_table", "tv_stand", "bookshelf", "armchair", "side_table"),
    "bedroom": ("bed", "nightstand", "wardrobe", "dresser", "desk"),
    "bathroom": ("bathroom_sink", "toilet", "bathroom_cabinet", "towel_shelf", "bathtub"),
    "dining_room": ("dining_table", "sideboard", "bookshelf"),
    "office": ("desk", "filing_cabinet", "bookshelf", "armchair"),
    "hallway": ("shoe_cabinet", "console_table"),
    "laundry_room": ("laundry_shelf", "kitchen_cabinet"),
    "kids_room": ("bed", "dresser", "bookshelf", "desk"),
    "storage_room": ("laundry_shelf", "wardrobe"),
}


def receptacle_category(name: str) -> ReceptacleCategory:
    """Look up a category; unknown names list the known ones."""
    try:
        return RECEPTACLE_CATEGORIES[name]
    except KeyError:
        raise KeyError(f"unknown receptacle category {name!r}; known: {sorted(RECEPTACLE_CATEGORIES)}") from None
