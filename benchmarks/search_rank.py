"""How well can a searcher guess where the benchmark hides its unseen objects?

For every unseen object of generated episodes, the receptacles it could be in are ranked and
the rank of the one that holds it is recorded (1 = first guess right). The pool is what a
searcher faces: every receptacle but the object's own goal receptacle (the agent knows it from
the goal state; an object sitting elsewhere on its own goal receptacle keeps it), and for an
object inside a closed receptacle only the articulated ones (open tops around the apartment are
seen empty on the way). A ranker's ties count at their expected rank (no lucky tie-breaks).
Rankers:

- ``random``: the expected rank of uniform random search, (pool + 1) / 2;
- ``uodm``: the shipped UODM (Housekeep-trained) scores, as ``ours`` uses them; each
  ``--weights`` checkpoint adds a column;
- ``prior``: the shipped object-blind receptacle prior (``policies/weights/uodm_prior.json``,
  each room-receptacle's mean over Housekeep's training objects), as ``ours-prior`` uses it;
- ``goals-first``: not a model but a fact of the benchmark a searcher may use: the receptacles
  that hold another object's goal (known from the goal state) first, then the prior's order;
- ``generator``: the generator's own placement distribution for a misplaced object (privileged,
  a bound and not a method: it knows the object's category weights in the project catalog and
  whether it is behind a door). The generator puts an object of class ``po`` on an open
  surface and one of class ``fo`` on an enclosed one, drawing the slots (receptacle surfaces)
  of its category's ``misplaced`` places first, with probability proportional to their weights,
  and only if none is free any other slot of the class (``_place_current`` in
  ``mopor_maniskill/benchmark/generator.py``). A receptacle is ranked by the weight of its
  first-tier slots, then by its number of other slots. Swap-pair members and blockers (``objects
  on a goal`` counts them) the generator puts on another object's goal instead (the partner's,
  or a victim's, a plausible one first): for them the bound, which knows the rule that placed
  each object, ranks the receptacles holding other objects' goals first, plausible ones (the
  object's misplaced or tidy places) before the rest. Not modelled: the generator keeps ``po``
  objects off slots in the first view.

    .venv/bin/python benchmarks/search_rank.py [--splits multi-10-po multi-10-fo multi-20-po] [--episodes 10] [--seed 101] [--weights CKPT ...]

No simulator: episodes come from the generator, ranks from the models.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from mopor_maniskill.policies.uodm import UODM, ReceptacleCandidate, ReceptaclePrior

from mopor_maniskill.benchmark.generator import EYE_LEVEL_MARGIN_M, generate_episode
from mopor_maniskill.core.agent_model import CAMERA_HEIGHT_M
from mopor_maniskill.core.object_catalog import OBJECT_CATEGORIES
from mopor_maniskill.core.placement import footprint_rect

OTHER_SLOT_WEIGHT = 0.05
"""The generator's weight of a slot outside the category's misplaced places (second tier)."""


def expected_rank(scores: Sequence, true_index: int) -> float:
    """1-based rank of item ``true_index`` when ``scores`` (higher first, any comparable values)
    order the items, its ties counted at their mean rank."""
    t = scores[true_index]
    better = sum(s > t for s in scores)
    ties = sum(s == t for s in scores)
    return better + (ties + 1) / 2


def generator_weights(spec, obj, pool) -> list[tuple[float, float]]:
    """Per receptacle of ``pool``, ``(first-tier weight, second-tier weight)`` of the generator's
    draw of a current place for the misplaced object ``obj`` (see the module docstring)."""
    room_type = {r.id: r.type for r in spec.layout.rooms}
    fo = obj.observability == "fo"
    goal = obj.goal.receptacle_id
    mis = dict(OBJECT_CATEGORIES[obj.category].misplaced)
    mis_rooms = {p.partition("|")[0] for p in mis}

    def slots(rec):  # the generator's slots: enclosed ones, or open tops below eye level
        return [s for s in rec.surfaces
                if (s.enclosed or s.z <= CAMERA_HEIGHT_M - EYE_LEVEL_MARGIN_M) and s.enclosed == fo]

    def first(rec, fallback: int) -> float:
        w = mis.get(f"{room_type[rec.room]}|{rec.category}", 0.0)
        if fallback == 1:  # fo, no enclosed misplaced slot: closed receptacles of its misplaced rooms
            w = 1.0 if room_type[rec.room] in mis_rooms else 0.0
        elif fallback == 2:  # fo, none of those either: every closed receptacle
            w = 1.0
        return w * len(slots(rec))

    candidates = [r for r in spec.receptacles if r.id != goal]
    fallback = 0
    if fo:
        while fallback < 2 and not any(first(r, fallback) > 0 for r in candidates):
            fallback += 1
    out = []
    for rec in pool:
        w1 = first(rec, fallback) if rec.id != goal else 0.0
        w2 = 0.0 if fo or rec.id == goal or w1 > 0 else OTHER_SLOT_WEIGHT * len(slots(rec))
        out.append((w1, w2))
    return out


def on_a_goal(spec, obj) -> bool:
    """Whether ``obj`` sits on another object's goal (its footprint overlaps that goal's on the
    same surface): a swap-pair member or a blocker, which the generator places by that rule
    (on the partner's or the victim's goal), not by its misplaced places."""
    def rect(p, o):
        return footprint_rect(p.position[0], p.position[1], p.yaw, o.size)

    here = rect(obj.current, obj)
    for o in spec.objects:
        if o.id != obj.id and (o.goal.receptacle_id, o.goal.surface_id) == (
                obj.current.receptacle_id, obj.current.surface_id):
            g = rect(o.goal, o)
            if not (here[2] <= g[0] or g[2] <= here[0] or here[3] <= g[1] or g[3] <= here[1]):
                return True
    return False


def goal_weights(spec, obj, pool) -> list[tuple[int, int]]:
    """Per receptacle of ``pool``, ``(plausible goals, goals)``: how many other objects' goals it
    holds whose place (room type | category) is among ``obj``'s misplaced or tidy places, and how
    many in all. The generator puts a swap-pair member on its partner's goal and a blocker on a
    victim's goal, a plausible one first."""
    room_type = {r.id: r.type for r in spec.layout.rooms}
    cat = OBJECT_CATEGORIES[obj.category]
    plausible = {p for p, _ in cat.misplaced} | {p for p, _ in cat.tidy}
    out = []
    for rec in pool:
        goals = [o for o in spec.objects if o.id != obj.id and o.goal.receptacle_id == rec.id]
        key = f"{room_type[rec.room]}|{rec.category}"
        out.append((len(goals) if key in plausible else 0, len(goals)))
    return out


Scorer = Callable[[str, list[ReceptacleCandidate]], list[float]]


def ranks(spec, scorers: dict[str, Scorer]) -> dict[str, list[float]]:
    """Per ranker (``random``, each of ``scorers`` by name, ``goals-first`` when one is named
    ``prior``, ``generator``), the rank of the true receptacle of each unseen object of ``spec``;
    and ``on_goal`` (1.0 for an object on another's goal)."""
    room_type = {r.id: r.type for r in spec.layout.rooms}
    out: dict[str, list[float]] = {"random": [], **{k: [] for k in scorers}, "goals-first": [], "generator": [],
                                   "on_goal": []}
    if "prior" not in scorers:
        del out["goals-first"]
    for o in spec.objects:
        if o.observability == "visible":
            continue
        true = o.current.receptacle_id
        pool = [r for r in spec.receptacles
                if (r.id != o.goal.receptacle_id or r.id == true) and (o.observability != "fo" or r.articulated)]
        k = next(i for i, r in enumerate(pool) if r.id == true)
        out["random"].append((len(pool) + 1) / 2)
        cands = [ReceptacleCandidate(room_type[r.room], r.category, r.id) for r in pool]
        scores = {name: list(score(o.category, cands)) for name, score in scorers.items()}
        for name, sc in scores.items():
            out[name].append(expected_rank(sc, k))
        gen = generator_weights(spec, o, pool)
        goals = goal_weights(spec, o, pool)
        if on_a_goal(spec, o):  # privileged: the bound knows which rule placed the object
            gen = [(g, w) for g, w in zip(goals, gen)]
        else:
            gen = [((0, 0), w) for w in gen]
        out["generator"].append(expected_rank(gen, k))
        if "prior" in scores:  # not privileged: every goal is known from the goal state
            out["goals-first"].append(expected_rank([(g[1] > 0, p) for g, p in zip(goals, scores["prior"])], k))
        out["on_goal"].append(float(on_a_goal(spec, o)))
    return out


def scorer_of(model) -> Scorer:
    """A scorer from anything with UODM's ``score_matrix`` (UODM, the receptacle prior)."""
    return lambda label, cands: model.score_matrix([label], cands)[0].tolist()


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--splits", nargs="+", default=["multi-10-po", "multi-10-fo", "multi-20-po"])
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=101)
    ap.add_argument("--weights", nargs="*", default=[], type=Path,
                    help="further UODM checkpoints, one column each (named by the checkpoint's folder)")
    a = ap.parse_args(argv)
    scorers = {"uodm": scorer_of(UODM.load())}
    for p in a.weights:
        scorers[p.parent.name if p.name == "uodm.pt" else p.stem] = scorer_of(UODM.load(p))
    scorers["prior"] = scorer_of(ReceptaclePrior.load())
    cols = ["random", *scorers, "goals-first", "generator"]
    print(f"mean rank of the receptacle that holds an unseen object (1 = first search; ties at their "
          f"expected rank); seed {a.seed}, {a.episodes} episodes per split; generator = privileged bound")
    w = {c: max(8, len(c) + 1) for c in cols}
    print(f"{'split':<13} {'objects':>7}" + "".join(f"{c:>{w[c]}}" for c in cols)
          + f" {'uodm top-1':>10} {'prior top-1':>11} {'objects on a goal':>17}")
    for split in a.splits:
        acc: dict[str, list[float]] = {c: [] for c in [*cols, "on_goal"]}
        for i in range(a.episodes):
            for k, v in ranks(generate_episode(split, a.seed, i), scorers).items():
                acc[k].extend(v)
        top1 = {c: np.mean(np.array(acc[c]) <= 1.0) for c in ("uodm", "prior")}
        print(f"{split:<13} {len(acc['uodm']):>7}" + "".join(f"{np.mean(acc[c]):>{w[c]}.2f}" for c in cols)
              + f" {top1['uodm']:>10.2f} {top1['prior']:>11.2f} {int(sum(acc['on_goal'])):>17d}")


if __name__ == "__main__":
    main()
