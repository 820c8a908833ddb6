"""How well can a searcher guess where the benchmark hides its unseen objects?

For every unseen object of generated episodes, the receptacles it could be in are ranked and
the rank of the one that holds it is recorded (1 = first guess right). The pool is what a
searcher faces: every receptacle but the object's own goal receptacle (the agent knows it from
the goal state; an object sitting elsewhere on its own goal receptacle keeps it), and for an
object inside a closed receptacle only the articulated ones (open tops around the apartment are
seen empty on the way). Rankers:

- ``random``: the expected rank of uniform random search, (pool + 1) / 2;
- ``uodm``: the shipped UODM (Housekeep-trained) scores, as ``ours`` uses them;
- ``catalog``: the generator's own misplaced prior weights (then tidy ones), an upper bound
  on what commonsense alone can know here, since the generator samples from it.

    .venv/bin/python benchmarks/search_rank.py [--splits multi-10-po multi-10-fo multi-20-po] [--episodes 10] [--seed 101]

No simulator: episodes come from the generator, ranks from the models.
"""

from __future__ import annotations

import argparse

import numpy as np

from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.core.object_catalog import OBJECT_CATEGORIES
from mopor_maniskill.policies.uodm import UODM, ReceptacleCandidate


def ranks(spec, model: UODM) -> dict[str, list[float]]:
    room_type = {r.id: r.type for r in spec.layout.rooms}
    out: dict[str, list[float]] = {"random": [], "uodm": [], "catalog": []}
    for o in spec.objects:
        if o.observability == "visible":
            continue
        true = o.current.receptacle_id
        pool = [r for r in spec.receptacles
                if (r.id != o.goal.receptacle_id or r.id == true) and (o.observability != "fo" or r.articulated)]
        out["random"].append((len(pool) + 1) / 2)
        cands = [ReceptacleCandidate(room_type[r.room], r.category, r.id) for r in pool]
        ids = [rid for rid, _ in model.rank_receptacles(o.category, cands)]
        out["uodm"].append(ids.index(true) + 1)
        cat = OBJECT_CATEGORIES[o.category]
        mis, tidy = dict(cat.misplaced), dict(cat.tidy)

        def prior(r):
            key = f"{room_type[r.room]}|{r.category}"
            return (mis.get(key, 0.0), tidy.get(key, 0.0))

        # expected rank among ties of the prior ordering (no lucky tie-breaks)
        p_true = prior(spec.receptacle(true))
        better = sum(prior(r) > p_true for r in pool)
        ties = sum(prior(r) == p_true for r in pool)
        out["catalog"].append(better + (ties + 1) / 2)
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--splits", nargs="+", default=["multi-10-po", "multi-10-fo", "multi-20-po"])
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=101)
    a = ap.parse_args(argv)
    model = UODM.load()
    print(f"mean rank of the receptacle that holds an unseen object (1 = first search); "
          f"seed {a.seed}, {a.episodes} episodes per split")
    print(f"{'split':<13} {'objects':>7} {'random':>7} {'uodm':>7} {'catalog':>8} {'uodm top-1':>10}")
    for split in a.splits:
        acc: dict[str, list[float]] = {"random": [], "uodm": [], "catalog": []}
        for i in range(a.episodes):
            for k, v in ranks(generate_episode(split, a.seed, i), model).items():
                acc[k].extend(v)
        top1 = np.mean(np.array(acc["uodm"]) == 1)
        print(f"{split:<13} {len(acc['uodm']):>7} {np.mean(acc['random']):>7.2f} {np.mean(acc['uodm']):>7.2f} "
              f"{np.mean(acc['catalog']):>8.2f} {top1:>10.2f}")


if __name__ == "__main__":
    main()
