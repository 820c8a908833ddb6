"""UODM speed on one CPU core: model load time, then scoring 40 objects × 60 receptacles.

    .venv/bin/python benchmarks/uodm_speed.py [--repeats 5]

Prints: checkpoint + encoder load time; the first scoring call with a cold embedding cache
(the encoder embeds ~130 new labels); and warm calls (labels cached, as when a planner calls it
every step). The disk cache is off, so every run starts cold. Target: warm and cold ≤ 1 s.
"""

from __future__ import annotations

import argparse
import time

t_import = time.perf_counter()
import torch
from mopor_maniskill.policies.uodm import UODM, ReceptacleCandidate

IMPORT_S = time.perf_counter() - t_import

ROOMS = {
    "kitchen": ["fridge", "kitchen_cabinet", "counter", "sink", "stove", "shelf", "dining_table"],
    "living_room": ["sofa", "coffee_table", "tv_stand", "bookshelf", "armchair", "shelf"],
    "bedroom": ["bed", "nightstand", "wardrobe", "dresser", "desk", "chest_of_drawers"],
    "bathroom": ["sink", "toilet", "bathroom_cabinet", "shelf"],
    "dining_room": ["dining_table", "shelf", "chest_of_drawers"],
    "office": ["desk", "bookshelf", "shelf"],
    "hallway": ["shelf", "chest_of_drawers"],
}
OBJECTS = [
    "frying_pan",
    "mug",
    "apple",
    "banana",
    "bowl",
    "cereal_box",
    "cutting_board",
    "kettle",
    "toaster",
    "wine_glass",
    "milk_carton",
    "spatula",
    "book",
    "remote_control",
    "pillow",
    "blanket",
    "lamp",
    "alarm_clock",
    "laptop",
    "headphones",
    "phone_charger",
    "notebook",
    "pen",
    "stapler",
    "toothbrush",
    "toothpaste",
    "shampoo",
    "soap",
    "towel",
    "hair_dryer",
    "toilet_paper",
    "shoes",
    "umbrella",
    "keys",
    "backpack",
    "vase",
    "candle",
    "plant",
    "teddy_bear",
    "board_game",
]


def receptacles(n: int = 60) -> list[ReceptacleCandidate]:
    out = []
    i = 0
    while len(out) < n:
        for room, cats in ROOMS.items():
            for cat in cats:
                if len(out) < n:
                    out.append(ReceptacleCandidate(room, cat, f"rec_{i:03d}"))
                    i += 1
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="warm scoring calls to time")
    args = ap.parse_args()
    torch.set_num_threads(1)
    recs = receptacles(60)
    assert len(OBJECTS) == 40

    t = time.perf_counter()
    model = UODM.load(cache_dir=None)
    load_ckpt_s = time.perf_counter() - t
    t = time.perf_counter()
    model.encoder.embed(["warm up"])  # forces the transformer to load
    load_encoder_s = time.perf_counter() - t
    print(
        f"load: import torch + uodm {IMPORT_S:.3f} s, checkpoint {load_ckpt_s:.3f} s, "
        f"text encoder {load_encoder_s:.3f} s"
    )

    t = time.perf_counter()
    ranked = model.rank_receptacles_batch(OBJECTS, recs)
    cold_s = time.perf_counter() - t
    warm = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        model.rank_receptacles_batch(OBJECTS, recs)
        warm.append(time.perf_counter() - t)
    print("score 40 objects x 60 receptacles (2400 pairs), 1 thread:")
    print(f"  cold label cache: {cold_s:.3f} s")
    print(
        f"  warm label cache: best {min(warm):.3f} s, mean {sum(warm) / len(warm):.3f} s over {len(warm)}"
    )
    print(f"  target <= 1 s: {'met' if max(cold_s, *warm) <= 1.0 else 'NOT met'}")
    top = {r.id: r for r in recs}
    for obj, row in list(zip(OBJECTS, ranked))[:3]:
        best = top[row[0][0]]
        print(f"  e.g. {obj}: top = {best.category} in the {best.room} (score {row[0][1]:.3f})")


if __name__ == "__main__":
    main()
