"""The project's object catalog: small objects, their size, mass, look, and commonsense priors.

Written by hand from common sense for this project. ``tidy`` lists where an object category is
kept in a tidy home (``"room_type|receptacle_category"`` with weights); ``misplaced`` lists
plausible-but-wrong places where it gets left, closed ones included (cereal put away in the
fridge, a book in a TV-stand drawer) so that objects hidden in closed receptacles follow
commonsense too. The generator draws goal placements from ``tidy``
and untidy (current) placements from ``misplaced``. The Housekeep annotations are *not* used here:
the search model (UODM) is trained on those and must be graded on priors it did not see.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = ["OBJECT_CATEGORIES", "ObjectCategory", "object_category"]


@dataclass(frozen=True)
class ObjectCategory:
    """One object category.

    ``size_min``/``size_max``: (x, y, z) box extents in metres; ``mass_kg``; ``shape`` of the
    primitive-tier geometry; ``color`` RGB in [0, 1]; ``ycb``: YCB scan file stem used by the real
    tier ("" = primitive geometry in both tiers); ``tidy`` and ``misplaced``: tuples of
    ``("room_type|receptacle_category", weight)``.
    """

    name: str
    size_min: tuple[float, float, float]
    size_max: tuple[float, float, float]
    mass_kg: float
    shape: Literal["box", "cylinder", "sphere"]
    color: tuple[float, float, float]
    tidy: tuple[tuple[str, float], ...]
    misplaced: tuple[tuple[str, float], ...]
    ycb: str = ""


def _p(spec: str) -> tuple[tuple[str, float], ...]:
    """Parse 'kitchen|fridge:3, kitchen|counter' into weighted places (default weight 1)."""
    out = []
    for item in spec.split(","):
        item = item.strip()
        if not item:
            continue
        place, _, w = item.partition(":")
        out.append((place.strip(), float(w) if w else 1.0))
    return tuple(out)


_O = ObjectCategory
_FRUIT_TIDY = _p("kitchen|fridge:3, kitchen|counter:2, dining_room|dining_table:1, kitchen|kitchen_island:1")
_FRUIT_MIS = _p("living_room|coffee_table:3, living_room|sofa, bedroom|nightstand:2, bedroom|desk, office|desk, living_room|side_table, kitchen|kitchen_cabinet:2, dining_room|sideboard")
_FOOD_TIDY = _p("kitchen|kitchen_cabinet:3, kitchen|pantry_shelf:3, kitchen|counter")
_FOOD_MIS = _p("living_room|coffee_table:2, bedroom|desk, office|desk:2, living_room|tv_stand, dining_room|dining_table, kitchen|fridge:2, dining_room|sideboard:2")
_DISH_TIDY = _p("kitchen|kitchen_cabinet:3, dining_room|sideboard:2, kitchen|counter")
_DISH_MIS = _p("living_room|coffee_table:3, bedroom|nightstand, office|desk:2, bedroom|desk, kitchen|kitchen_sink:2, living_room|side_table, kitchen|fridge, living_room|tv_stand")
_TOY_TIDY = _p("kids_room|bookshelf:2, kids_room|dresser:2, living_room|bookshelf:1, living_room|tv_stand:1, bedroom|dresser")
_TOY_MIS = _p("living_room|sofa:2, living_room|coffee_table:2, kitchen|counter, bathroom|bathtub, dining_room|dining_table, hallway|console_table, bedroom|bed, bedroom|nightstand, bedroom|wardrobe")
_TOOL_TIDY = _p("laundry_room|laundry_shelf:3, kitchen|kitchen_cabinet:1, hallway|shoe_cabinet:1, storage_room|laundry_shelf:2")
_TOOL_MIS = _p("kitchen|counter:2, living_room|coffee_table:2, dining_room|dining_table, bedroom|desk, office|desk, hallway|console_table, living_room|tv_stand:2, bedroom|nightstand")
_TOILETRY_TIDY = _p("bathroom|bathroom_cabinet:3, bathroom|bathroom_sink:3, bathroom|towel_shelf:1")
_TOILETRY_MIS = _p("bedroom|nightstand:2, bedroom|dresser, kitchen|kitchen_sink:2, living_room|coffee_table, kitchen|counter, kitchen|kitchen_cabinet")
_BOOK_TIDY = _p("living_room|bookshelf:4, office|bookshelf:3, bedroom|nightstand:1, kids_room|bookshelf:1")
_BOOK_MIS = _p("kitchen|counter:2, dining_room|dining_table:2, living_room|sofa:2, bathroom|towel_shelf, living_room|coffee_table, bedroom|bed, living_room|tv_stand:2, bedroom|dresser")
_OFFICE_TIDY = _p("office|desk:3, office|filing_cabinet:3, bedroom|desk:2")
_OFFICE_MIS = _p("kitchen|counter:2, living_room|coffee_table:2, dining_room|dining_table:2, living_room|sofa, bedroom|bed, bedroom|nightstand:2, dining_room|sideboard")
_LINEN_TIDY = _p("bedroom|wardrobe:3, bathroom|towel_shelf:3, laundry_room|laundry_shelf:2, bedroom|dresser")
_LINEN_MIS = _p("living_room|sofa:3, kitchen|counter, dining_room|dining_table, bedroom|bed:2, living_room|armchair:2, bathroom|bathroom_cabinet:2, living_room|tv_stand")
_DECOR_TIDY = _p("living_room|tv_stand:2, living_room|bookshelf:2, dining_room|sideboard:2, living_room|side_table:2, hallway|console_table:2")
_DECOR_MIS = _p("kitchen|counter:2, bathroom|bathroom_sink, bedroom|desk, office|desk, dining_room|dining_table:2, bedroom|dresser, kitchen|kitchen_cabinet")

OBJECT_CATEGORIES: dict[str, ObjectCategory] = {c.name: c for c in [
    # fruit and produce
    _O("apple", (0.07, 0.07, 0.07), (0.08, 0.08, 0.08), 0.2, "sphere", (0.8, 0.1, 0.1), _FRUIT_TIDY, _FRUIT_MIS, "013_apple"),
    _O("banana", (0.18, 0.06, 0.04), (0.20, 0.07, 0.05), 0.15, "box", (0.95, 0.85, 0.2), _FRUIT_TIDY, _FRUIT_MIS, "011_banana"),
    _O("orange", (0.07, 0.07, 0.07), (0.08, 0.08, 0.08), 0.2, "sphere", (1.0, 0.55, 0.0), _FRUIT_TIDY, _FRUIT_MIS, "017_orange"),
    _O("lemon", (0.06, 0.06, 0.06), (0.07, 0.07, 0.07), 0.1, "sphere", (1.0, 0.95, 0.2), _FRUIT_TIDY, _FRUIT_MIS, "014_lemon"),
    _O("peach", (0.06, 0.06, 0.06), (0.07, 0.07, 0.07), 0.15, "sphere", (1.0, 0.7, 0.5), _FRUIT_TIDY, _FRUIT_MIS, "015_peach"),
    _O("pear", (0.06, 0.06, 0.09), (0.07, 0.07, 0.10), 0.18, "cylinder", (0.7, 0.8, 0.2), _FRUIT_TIDY, _FRUIT_MIS, "016_pear"),
    _O("plum", (0.05, 0.05, 0.05), (0.06, 0.06, 0.06), 0.08, "sphere", (0.5, 0.1, 0.4), _FRUIT_TIDY, _FRUIT_MIS, "018_plum"),
    _O("strawberry_box", (0.14, 0.10, 0.06), (0.16, 0.12, 0.07), 0.3, "box", (0.9, 0.2, 0.3), _p("kitchen|fridge:4, kitchen|counter"), _FRUIT_MIS),
    _O("milk_carton", (0.07, 0.07, 0.18), (0.08, 0.08, 0.20), 1.0, "box", (0.95, 0.95, 0.95), _p("kitchen|fridge:5"), _FOOD_MIS),
    _O("butter", (0.12, 0.07, 0.04), (0.13, 0.07, 0.05), 0.25, "box", (1.0, 0.9, 0.5), _p("kitchen|fridge:5"), _FOOD_MIS),
    _O("yogurt_cup", (0.07, 0.07, 0.07), (0.08, 0.08, 0.08), 0.15, "cylinder", (0.9, 0.9, 1.0), _p("kitchen|fridge:5"), _FOOD_MIS),
    _O("juice_bottle", (0.07, 0.07, 0.18), (0.08, 0.08, 0.20), 1.0, "cylinder", (1.0, 0.6, 0.1), _p("kitchen|fridge:4, kitchen|pantry_shelf"), _FOOD_MIS),
    # pantry
    _O("cereal_box", (0.19, 0.07, 0.18), (0.20, 0.08, 0.20), 0.4, "box", (0.9, 0.7, 0.3), _FOOD_TIDY, _FOOD_MIS, "003_cracker_box"),
    _O("sugar_box", (0.09, 0.04, 0.17), (0.10, 0.05, 0.18), 0.5, "box", (0.95, 0.95, 0.8), _FOOD_TIDY, _FOOD_MIS, "004_sugar_box"),
    _O("soup_can", (0.066, 0.066, 0.10), (0.07, 0.07, 0.11), 0.35, "cylinder", (0.8, 0.2, 0.1), _FOOD_TIDY, _FOOD_MIS, "005_tomato_soup_can"),
    _O("coffee_can", (0.10, 0.10, 0.14), (0.10, 0.10, 0.14), 0.4, "cylinder", (0.2, 0.3, 0.6), _FOOD_TIDY, _FOOD_MIS, "002_master_chef_can"),
    _O("tuna_can", (0.085, 0.085, 0.033), (0.09, 0.09, 0.035), 0.17, "cylinder", (0.5, 0.6, 0.8), _FOOD_TIDY, _FOOD_MIS, "007_tuna_fish_can"),
    _O("mustard_bottle", (0.06, 0.09, 0.17), (0.07, 0.10, 0.19), 0.4, "box", (1.0, 0.85, 0.0), _p("kitchen|fridge:2, kitchen|pantry_shelf:2, kitchen|kitchen_cabinet"), _FOOD_MIS, "006_mustard_bottle"),
    _O("pudding_box", (0.09, 0.035, 0.11), (0.09, 0.04, 0.12), 0.2, "box", (0.6, 0.4, 0.2), _FOOD_TIDY, _FOOD_MIS, "008_pudding_box"),
    _O("tea_box", (0.12, 0.07, 0.07), (0.14, 0.08, 0.08), 0.1, "box", (0.3, 0.6, 0.3), _FOOD_TIDY, _FOOD_MIS),
    # dishes and kitchenware
    _O("mug", (0.09, 0.09, 0.09), (0.10, 0.10, 0.10), 0.3, "cylinder", (0.2, 0.5, 0.9), _DISH_TIDY, _DISH_MIS, "025_mug"),
    _O("cup", (0.08, 0.08, 0.10), (0.09, 0.09, 0.11), 0.15, "cylinder", (0.9, 0.9, 0.9), _DISH_TIDY, _DISH_MIS, "065-c_cups"),
    _O("bowl", (0.15, 0.15, 0.06), (0.16, 0.16, 0.07), 0.3, "cylinder", (0.95, 0.95, 0.9), _DISH_TIDY, _DISH_MIS, "024_bowl"),
    _O("plate", (0.22, 0.22, 0.025), (0.26, 0.26, 0.03), 0.4, "cylinder", (1.0, 1.0, 1.0), _DISH_TIDY, _DISH_MIS, "029_plate"),
    _O("wine_glass", (0.08, 0.08, 0.16), (0.08, 0.08, 0.18), 0.2, "cylinder", (0.8, 0.9, 0.95), _p("dining_room|sideboard:3, kitchen|kitchen_cabinet:3"), _DISH_MIS),
    _O("pitcher", (0.12, 0.12, 0.17), (0.13, 0.13, 0.18), 0.6, "cylinder", (0.3, 0.4, 0.8), _DISH_TIDY, _DISH_MIS, "019_pitcher_base"),
    _O("kettle", (0.17, 0.14, 0.17), (0.19, 0.15, 0.18), 1.0, "cylinder", (0.7, 0.7, 0.75), _p("kitchen|counter:5"), _DISH_MIS),
    _O("frying_pan", (0.26, 0.26, 0.05), (0.28, 0.28, 0.06), 1.2, "cylinder", (0.15, 0.15, 0.15), _p("kitchen|kitchen_cabinet:4, kitchen|counter"), _DISH_MIS),
    _O("spatula", (0.30, 0.07, 0.03), (0.33, 0.08, 0.03), 0.1, "box", (0.2, 0.2, 0.2), _p("kitchen|kitchen_cabinet:3, kitchen|counter:2"), _DISH_MIS, "033_spatula"),
    _O("cutting_board", (0.35, 0.25, 0.02), (0.40, 0.28, 0.025), 0.8, "box", (0.7, 0.5, 0.3), _p("kitchen|counter:3, kitchen|kitchen_cabinet:2"), _DISH_MIS),
    _O("dish_sponge", (0.09, 0.06, 0.03), (0.10, 0.07, 0.04), 0.02, "box", (0.9, 0.9, 0.2), _p("kitchen|kitchen_sink:5"), _TOILETRY_MIS, "026_sponge"),
    _O("dish_soap", (0.07, 0.05, 0.19), (0.08, 0.05, 0.20), 0.5, "box", (0.2, 0.8, 0.3), _p("kitchen|kitchen_sink:5, kitchen|kitchen_cabinet"), _TOILETRY_MIS),
    # cleaning and tools
    _O("bleach_bottle", (0.10, 0.07, 0.20), (0.10, 0.07, 0.20), 1.2, "box", (0.9, 0.95, 1.0), _p("laundry_room|laundry_shelf:3, kitchen|kitchen_cabinet:2, bathroom|bathroom_cabinet:2"), _TOOL_MIS, "021_bleach_cleanser"),
    _O("spray_cleaner", (0.09, 0.06, 0.20), (0.10, 0.07, 0.20), 0.6, "box", (0.3, 0.6, 1.0), _p("laundry_room|laundry_shelf:2, kitchen|kitchen_cabinet:2, bathroom|bathroom_cabinet:2"), _TOOL_MIS, "022_windex_bottle"),
    _O("hammer", (0.30, 0.10, 0.03), (0.33, 0.11, 0.04), 0.6, "box", (0.5, 0.3, 0.2), _TOOL_TIDY, _TOOL_MIS, "048_hammer"),
    _O("screwdriver", (0.20, 0.03, 0.03), (0.22, 0.03, 0.03), 0.1, "box", (0.9, 0.3, 0.1), _TOOL_TIDY, _TOOL_MIS, "043_phillips_screwdriver"),
    _O("wrench", (0.20, 0.05, 0.015), (0.22, 0.06, 0.02), 0.25, "box", (0.6, 0.6, 0.65), _TOOL_TIDY, _TOOL_MIS, "042_adjustable_wrench"),
    _O("power_drill", (0.18, 0.06, 0.18), (0.19, 0.07, 0.19), 1.0, "box", (0.1, 0.2, 0.7), _TOOL_TIDY, _TOOL_MIS, "035_power_drill"),
    _O("scissors", (0.20, 0.08, 0.015), (0.21, 0.09, 0.02), 0.08, "box", (0.9, 0.2, 0.2), _p("office|desk:3, office|filing_cabinet:2, kitchen|kitchen_cabinet"), _OFFICE_MIS, "037_scissors"),
    _O("padlock", (0.05, 0.03, 0.08), (0.05, 0.03, 0.09), 0.2, "box", (0.8, 0.7, 0.2), _p("hallway|shoe_cabinet:2, laundry_room|laundry_shelf:2, office|filing_cabinet"), _TOOL_MIS, "038_padlock"),
    _O("flashlight", (0.20, 0.04, 0.04), (0.22, 0.045, 0.045), 0.2, "cylinder", (0.1, 0.1, 0.1), _p("hallway|shoe_cabinet:2, bedroom|nightstand:2, kitchen|kitchen_cabinet"), _TOOL_MIS),
    # toiletries and linen
    _O("toothpaste", (0.18, 0.04, 0.04), (0.19, 0.045, 0.045), 0.1, "box", (0.2, 0.5, 0.9), _TOILETRY_TIDY, _TOILETRY_MIS),
    _O("shampoo", (0.07, 0.04, 0.18), (0.08, 0.05, 0.20), 0.4, "box", (0.6, 0.2, 0.7), _p("bathroom|bathtub:3, bathroom|bathroom_cabinet:2, bathroom|towel_shelf"), _TOILETRY_MIS),
    _O("soap_bar", (0.09, 0.06, 0.03), (0.10, 0.06, 0.035), 0.12, "box", (0.95, 0.8, 0.9), _p("bathroom|bathroom_sink:5, bathroom|bathtub:2"), _TOILETRY_MIS),
    _O("toilet_paper", (0.11, 0.11, 0.10), (0.12, 0.12, 0.11), 0.1, "cylinder", (1.0, 1.0, 1.0), _p("bathroom|toilet:3, bathroom|bathroom_cabinet:3, bathroom|towel_shelf:2"), _TOILETRY_MIS),
    _O("hair_brush", (0.22, 0.06, 0.04), (0.24, 0.07, 0.05), 0.1, "box", (0.3, 0.2, 0.2), _p("bathroom|bathroom_sink:2, bathroom|bathroom_cabinet:2, bedroom|dresser:2"), _TOILETRY_MIS),
    _O("towel", (0.30, 0.20, 0.06), (0.35, 0.25, 0.08), 0.4, "box", (0.3, 0.7, 0.8), _LINEN_TIDY, _LINEN_MIS),
    _O("folded_shirt", (0.30, 0.25, 0.04), (0.32, 0.27, 0.05), 0.2, "box", (0.8, 0.8, 0.6), _p("bedroom|wardrobe:4, bedroom|dresser:4"), _LINEN_MIS),
    _O("socks", (0.12, 0.08, 0.04), (0.14, 0.10, 0.05), 0.05, "box", (0.2, 0.2, 0.3), _p("bedroom|dresser:5, bedroom|wardrobe"), _LINEN_MIS),
    _O("pillow", (0.45, 0.30, 0.12), (0.50, 0.35, 0.14), 0.5, "box", (0.9, 0.9, 0.95), _p("bedroom|bed:5, bedroom|wardrobe"), _p("living_room|sofa:2, living_room|armchair:2, dining_room|dining_table, kitchen|counter, office|desk")),
    _O("cushion", (0.38, 0.38, 0.10), (0.42, 0.42, 0.12), 0.4, "box", (0.7, 0.3, 0.3), _p("living_room|sofa:5, living_room|armchair:3"), _p("bedroom|bed:2, kitchen|counter, dining_room|dining_table, office|desk, living_room|coffee_table")),
    # books, office, electronics
    _O("book", (0.15, 0.03, 0.22), (0.17, 0.04, 0.24), 0.5, "box", (0.5, 0.1, 0.1), _BOOK_TIDY, _BOOK_MIS),
    _O("magazine", (0.21, 0.28, 0.01), (0.22, 0.29, 0.012), 0.2, "box", (0.9, 0.5, 0.6), _p("living_room|coffee_table:4, living_room|tv_stand, living_room|bookshelf"), _BOOK_MIS),
    _O("notebook", (0.15, 0.21, 0.015), (0.16, 0.22, 0.02), 0.2, "box", (0.2, 0.4, 0.2), _OFFICE_TIDY, _OFFICE_MIS),
    _O("marker", (0.13, 0.02, 0.02), (0.14, 0.025, 0.025), 0.02, "cylinder", (0.1, 0.1, 0.8), _OFFICE_TIDY, _OFFICE_MIS, "040_large_marker"),
    _O("stapler", (0.15, 0.04, 0.05), (0.17, 0.05, 0.06), 0.3, "box", (0.2, 0.2, 0.2), _OFFICE_TIDY, _OFFICE_MIS),
    _O("laptop", (0.32, 0.22, 0.02), (0.35, 0.24, 0.025), 1.5, "box", (0.4, 0.4, 0.45), _p("office|desk:5, bedroom|desk:3"), _p("kitchen|counter:2, dining_room|dining_table:2, living_room|sofa:2, bedroom|bed:2, living_room|coffee_table")),
    _O("headphones", (0.18, 0.16, 0.08), (0.19, 0.17, 0.09), 0.3, "box", (0.1, 0.1, 0.1), _p("office|desk:4, bedroom|nightstand:2"), _p("kitchen|counter, living_room|sofa:2, dining_room|dining_table, bathroom|bathroom_sink")),
    _O("tv_remote", (0.17, 0.05, 0.02), (0.19, 0.05, 0.025), 0.15, "box", (0.15, 0.15, 0.15), _p("living_room|coffee_table:4, living_room|tv_stand:3"), _p("kitchen|counter:2, bedroom|bed:2, bathroom|bathroom_sink, dining_room|dining_table, bedroom|nightstand")),
    _O("phone_charger", (0.08, 0.05, 0.03), (0.09, 0.05, 0.03), 0.1, "box", (0.95, 0.95, 0.95), _p("bedroom|nightstand:4, office|desk:3"), _p("kitchen|counter:2, living_room|coffee_table, dining_room|dining_table, bathroom|bathroom_sink")),
    _O("alarm_clock", (0.12, 0.06, 0.09), (0.13, 0.07, 0.10), 0.3, "box", (0.8, 0.1, 0.1), _p("bedroom|nightstand:6"), _p("kitchen|counter, living_room|coffee_table:2, office|desk, bathroom|bathroom_sink")),
    # toys and games
    _O("toy_car", (0.12, 0.06, 0.05), (0.14, 0.07, 0.06), 0.15, "box", (0.9, 0.1, 0.1), _TOY_TIDY, _TOY_MIS),
    _O("toy_airplane", (0.17, 0.15, 0.06), (0.18, 0.16, 0.07), 0.1, "box", (0.2, 0.6, 0.9), _TOY_TIDY, _TOY_MIS, "072-a_toy_airplane"),
    _O("rubiks_cube", (0.057, 0.057, 0.057), (0.057, 0.057, 0.057), 0.1, "box", (0.9, 0.6, 0.1), _TOY_TIDY, _TOY_MIS, "077_rubiks_cube"),
    _O("lego_brick", (0.06, 0.03, 0.03), (0.065, 0.032, 0.035), 0.02, "box", (0.1, 0.8, 0.1), _TOY_TIDY, _TOY_MIS, "073-a_lego_duplo"),
    _O("soccer_ball", (0.14, 0.14, 0.14), (0.14, 0.14, 0.14), 0.3, "sphere", (0.95, 0.95, 0.95), _p("kids_room|bookshelf:2, hallway|shoe_cabinet:2, storage_room|laundry_shelf:2"), _TOY_MIS, "053_mini_soccer_ball"),
    _O("tennis_ball", (0.065, 0.065, 0.065), (0.067, 0.067, 0.067), 0.06, "sphere", (0.8, 1.0, 0.2), _p("hallway|shoe_cabinet:3, storage_room|laundry_shelf:2, kids_room|dresser"), _TOY_MIS, "056_tennis_ball"),
    _O("dice_set", (0.08, 0.06, 0.03), (0.09, 0.07, 0.03), 0.05, "box", (0.9, 0.9, 0.9), _p("living_room|tv_stand:3, living_room|bookshelf:2, kids_room|bookshelf"), _TOY_MIS, "062_dice"),
    _O("board_game", (0.30, 0.30, 0.07), (0.32, 0.32, 0.08), 0.8, "box", (0.2, 0.3, 0.7), _p("living_room|tv_stand:3, living_room|bookshelf:3, kids_room|bookshelf:2"), _TOY_MIS),
    _O("teddy_bear", (0.20, 0.15, 0.25), (0.22, 0.16, 0.28), 0.3, "box", (0.6, 0.4, 0.2), _p("kids_room|bed:4, bedroom|bed:2, kids_room|bookshelf"), _TOY_MIS),
    # decor and misc
    _O("vase", (0.12, 0.12, 0.25), (0.14, 0.14, 0.28), 0.8, "cylinder", (0.3, 0.5, 0.9), _DECOR_TIDY, _DECOR_MIS),
    _O("candle", (0.07, 0.07, 0.10), (0.08, 0.08, 0.12), 0.2, "cylinder", (0.95, 0.9, 0.8), _DECOR_TIDY, _DECOR_MIS),
    _O("picture_frame", (0.20, 0.04, 0.25), (0.22, 0.05, 0.28), 0.4, "box", (0.5, 0.35, 0.2), _DECOR_TIDY, _DECOR_MIS),
    _O("potted_plant", (0.15, 0.15, 0.25), (0.17, 0.17, 0.30), 1.0, "cylinder", (0.2, 0.6, 0.2), _p("living_room|side_table:3, living_room|tv_stand:2, office|desk, hallway|console_table:2"), _DECOR_MIS),
    _O("keys", (0.08, 0.04, 0.02), (0.09, 0.045, 0.02), 0.05, "box", (0.8, 0.75, 0.3), _p("hallway|console_table:5, hallway|shoe_cabinet:2"), _p("kitchen|counter:2, bedroom|nightstand, living_room|sofa, bathroom|bathroom_sink, dining_room|dining_table")),
    _O("wallet", (0.11, 0.09, 0.02), (0.12, 0.09, 0.025), 0.1, "box", (0.3, 0.15, 0.1), _p("hallway|console_table:4, bedroom|nightstand:3"), _p("kitchen|counter:2, living_room|sofa:2, bathroom|bathroom_sink, dining_room|dining_table")),
    _O("sunglasses", (0.14, 0.05, 0.04), (0.15, 0.05, 0.045), 0.03, "box", (0.05, 0.05, 0.05), _p("hallway|console_table:4, bedroom|dresser:2"), _p("kitchen|counter, living_room|coffee_table:2, bathroom|bathroom_sink, bedroom|bed")),
    _O("medicine_bottle", (0.045, 0.045, 0.08), (0.05, 0.05, 0.09), 0.06, "cylinder", (0.9, 0.5, 0.1), _p("bathroom|bathroom_cabinet:5, kitchen|kitchen_cabinet"), _p("bedroom|nightstand:3, kitchen|counter:2, living_room|coffee_table, dining_room|dining_table")),
    _O("water_bottle", (0.07, 0.07, 0.22), (0.075, 0.075, 0.24), 0.6, "cylinder", (0.4, 0.7, 1.0), _p("kitchen|fridge:3, kitchen|pantry_shelf:2"), _p("bedroom|nightstand:2, office|desk:2, living_room|coffee_table:2, bedroom|desk")),
]}


def object_category(name: str) -> ObjectCategory:
    """Look up a category; unknown names list the known ones."""
    try:
        return OBJECT_CATEGORIES[name]
    except KeyError:
        raise KeyError(f"unknown object category {name!r}; known: {sorted(OBJECT_CATEGORIES)}") from None
