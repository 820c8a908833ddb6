"""Fit the prior that turns UODM's scores into a probability over receptacles.

For every unseen object of generated episodes the pool is what the runner's belief covers:
every receptacle of the episode. The prior is ``softmax(score / T)`` over the pool, the
object's own goal receptacle weighted by ``goal_receptacle_weight`` and the articulated ones
(doors, drawers) by ``articulated_weight``. The three are chosen by maximum likelihood of the
receptacle that really holds the object (a grid search over ``T`` and the articulated weight;
the goal weight from the share of objects on their own goal receptacle), then the
log-likelihood per object, the top-1 hit rate and the mean predicted probability of the top
choice are printed. A third fit adds ``goal_host_weight`` (receptacles holding another
object's goal) on a coarser grid.

The splits default to equal P.O. and F.O. ones, as in Table 1: the agent cannot tell an object
out of view from one behind a door, so one prior serves both.

    .venv/bin/python benchmarks/calibrate_search_prior.py --seeds 300 301 302 --episodes 10

No simulator: episodes come from the generator, scores from the shipped UODM. Develop seeds
only (300-320); the constants in ``mopor_maniskill/core/belief.py`` cite the run used.
"""

from __future__ import annotations

import argparse

import numpy as np
from mopor_maniskill.policies.uodm import UODM, ReceptacleCandidate

from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.core.belief import BeliefConfig, prior_from_scores


def cases(spec, model: UODM):
    """(scores by receptacle id over the pool, the true receptacle, the goal receptacle, the
    articulated receptacles, the receptacles holding another object's goal)."""
    room_type = {r.id: r.type for r in spec.layout.rooms}
    articulated = frozenset(r.id for r in spec.receptacles if r.articulated)
    cands = [ReceptacleCandidate(room_type[r.room], r.category, r.id) for r in spec.receptacles]
    out = []
    for o in spec.objects:
        if o.observability == "visible":
            continue
        hosts = frozenset(p.goal.receptacle_id for p in spec.objects if p.id != o.id)
        out.append((dict(model.rank_receptacles(o.category, cands)), o.current.receptacle_id, o.goal.receptacle_id,
                    articulated, hosts))
    return out


def log_lik(data, t: float, goal_w: float, art_w: float = 1.0, host_w: float = 1.0) -> tuple[float, float, float]:
    """(mean log-probability of the truth, top-1 hit rate, mean top probability) under the
    runner's own prior (:func:`~mopor_maniskill.core.belief.prior_from_scores`)."""
    config = BeliefConfig(temperature=t, goal_receptacle_weight=goal_w, articulated_weight=art_w,
                          goal_host_weight=host_w)
    ll, hit, top = [], [], []
    for scores, truth, goal, articulated, hosts in data:
        p = prior_from_scores(scores, list(scores), goal, config, articulated, hosts)
        ll.append(np.log(max(p[truth], 1e-12)))
        best = max(p, key=p.get)
        hit.append(float(best == truth))
        top.append(p[best])
    return float(np.mean(ll)), float(np.mean(hit)), float(np.mean(top))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--splits", nargs="+", default=["multi-10-po", "multi-10-fo", "multi-20-po", "multi-20-fo"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[300, 301, 302])
    ap.add_argument("--episodes", type=int, default=10)
    a = ap.parse_args(argv)
    model = UODM.load()
    data = []
    for split in a.splits:
        for seed in a.seeds:
            for i in range(a.episodes):
                data.extend(cases(generate_episode(split, seed, i), model))
    on_goal = np.mean([c[1] == c[2] for c in data])
    n_pool = np.mean([len(c[0]) for c in data])
    goal_w = max(on_goal * (n_pool - 1) / max(1 - on_goal, 1e-6), 1e-3)  # uniform-share equivalent
    in_art = np.mean([c[1] in c[3] for c in data])
    n_art = np.mean([len(c[3]) for c in data])
    in_host = np.mean([c[1] in c[4] and c[1] != c[2] for c in data])
    n_host = np.mean([len(c[4] - {c[2]}) for c in data])
    print(f"{len(data)} unseen objects, pool {n_pool:.1f} receptacles ({n_art:.1f} articulated, {n_host:.1f} holding "
          f"another object's goal), on own goal receptacle {on_goal:.3f} -> goal_receptacle_weight ~ {goal_w:.3f}; "
          f"in an articulated one {in_art:.3f} (uniform share {n_art / n_pool:.3f}); on another's goal receptacle "
          f"{in_host:.3f} (uniform share {n_host / n_pool:.3f})")
    u = float(np.mean([-np.log(len(c[0])) for c in data]))
    fine, coarse = np.geomspace(0.5, 20.0, 23), np.geomspace(0.5, 20.0, 12)
    t_fine, t_coarse = np.geomspace(0.005, 2.0, 40), np.geomspace(0.05, 4.0, 20)
    fits = (("articulated and goal-host weights 1", [1.0], [1.0], t_fine),
            ("articulated weight only", fine, [1.0], t_fine),
            ("both fitted (coarse grid)", coarse, coarse, t_coarse))
    for label, art_grid, host_grid, t_grid in fits:
        best = None
        for w in art_grid:
            for h in host_grid:
                for t in t_grid:
                    ll, hit, top = log_lik(data, float(t), goal_w, float(w), float(h))
                    if best is None or ll > best[3]:
                        best = (float(w), float(h), float(t), ll, hit, top)
        w, h, t, ll, hit, top = best
        print(f"{label}: articulated_weight {w:.2f}, goal_host_weight {h:.2f}, temperature {t:.4f}: mean log-lik "
              f"{ll:.3f} (uniform {u:.3f}), top-1 {hit:.3f}, mean top probability {top:.3f}")


if __name__ == "__main__":
    main()
