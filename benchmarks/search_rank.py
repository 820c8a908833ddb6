"""How well can a searcher guess where the benchmark hides its unseen objects?

For every unseen object of generated episodes, the receptacles it could be in are ranked and
the rank of the one that holds it is recorded (1 = first guess right). The pool is what a
searcher faces: every receptacle but the object's own goal receptacle (the agent knows it from
the goal state; an object sitting elsewhere on its own goal receptacle keeps it), and for an
object inside a closed receptacle only the articulated ones (open tops around the apartment are
seen empty on the way). Rankers:

- ``random``: the expected rank of uniform random search, (pool + 1) / 2;
- ``uodm``: the shipped UODM (Housekeep-trained) scores, as ``ours`` uses them; each
  ``--weights`` checkpoint adds a column (e.g. one trained with another
  ``--train.score-target``);
- ``catalog``: the generator's own misplaced prior weights (then tidy ones), an upper bound
  on what commonsense alone can know here, since the generator samples from it.

    .venv/bin/python benchmarks/search_rank.py [--splits multi-10-po multi-10-fo multi-20-po] [--episodes 10] [--seed 101] [--weights CKPT ...]

No simulator: episodes come from the generator, ranks from the models.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from mopor_maniskill.policies.uodm import UODM, ReceptacleCandidate

from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.core.object_catalog import OBJECT_CATEGORIES


def ranks(spec, model: UODM, others: dict[str, UODM] | None = None) -> dict[str, list[float]]:
    """Per ranker, the rank of the true receptacle of each unseen object of ``spec``;
    ``others`` are further UODM checkpoints by column name."""
    others = others or {}
    room_type = {r.id: r.type for r in spec.layout.rooms}
    out: dict[str, list[float]] = {"random": [], "uodm": [], **{k: [] for k in others}, "catalog": []}
    for o in spec.objects:
        if o.observability == "visible":
            continue
        true = o.current.receptacle_id
        pool = [r for r in spec.receptacles
                if (r.id != o.goal.receptacle_id or r.id == true) and (o.observability != "fo" or r.articulated)]
        out["random"].append((len(pool) + 1) / 2)
        cands = [ReceptacleCandidate(room_type[r.room], r.category, r.id) for r in pool]
        for name, m in {"uodm": model, **others}.items():
            ids = [rid for rid, _ in m.rank_receptacles(o.category, cands)]
            out[name].append(ids.index(true) + 1)
        cat = OBJECT_CATEGORIES[o.category]
        mis, tidy = dict(cat.misplaced), dict(cat.tidy)

        def prior(r, mis=mis, tidy=tidy):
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
    ap.add_argument("--weights", nargs="*", default=[], type=Path,
                    help="further UODM checkpoints, one column each (named by the checkpoint's folder)")
    a = ap.parse_args(argv)
    model = UODM.load()
    others = {}
    for p in a.weights:
        name = p.parent.name if p.name == "uodm.pt" else p.stem
        others[name] = UODM.load(p)
    cols = ["random", "uodm", *others, "catalog"]
    print(f"mean rank of the receptacle that holds an unseen object (1 = first search); "
          f"seed {a.seed}, {a.episodes} episodes per split")
    w = {c: max(8, len(c) + 1) for c in cols}
    print(f"{'split':<13} {'objects':>7}" + "".join(f"{c:>{w[c]}}" for c in cols) + f" {'uodm top-1':>10}")
    for split in a.splits:
        acc: dict[str, list[float]] = {c: [] for c in cols}
        for i in range(a.episodes):
            for k, v in ranks(generate_episode(split, a.seed, i), model, others).items():
                acc[k].extend(v)
        top1 = np.mean(np.array(acc["uodm"]) == 1)
        print(f"{split:<13} {len(acc['uodm']):>7}" + "".join(f"{np.mean(acc[c]):>{w[c]}.2f}" for c in cols)
              + f" {top1:>10.2f}")


if __name__ == "__main__":
    main()
