"""Fit the temperature that turns UODM's scores into a probability over receptacles.

For every unseen object of generated episodes the pool is what the runner's belief covers:
every receptacle of the episode (the object's own goal receptacle included, down-weighted by
``--goal-weight``; an object inside a closed receptacle: articulated ones only, since open tops
are seen on the way). The prior is ``softmax(score / T)`` over the pool; ``T`` is chosen by
maximum likelihood of the receptacle that really holds the object (a grid search, then the
log-likelihood per object, the top-1 hit rate and the expected calibration: mean predicted
probability of the top choice vs its hit rate). Also printed: how often an unseen object rests on
its own goal receptacle (the fitted ``goal_receptacle_weight``).

    .venv/bin/python benchmarks/calibrate_search_prior.py --seeds 300 301 302 --episodes 10

No simulator: episodes come from the generator, scores from the shipped UODM. Develop seeds
only (300-320); the constants in ``mopor_maniskill/core/belief.py`` cite the run used.
"""

from __future__ import annotations

import argparse

import numpy as np
from mopor_maniskill.policies.uodm import UODM, ReceptacleCandidate

from mopor_maniskill.benchmark.generator import generate_episode


def cases(spec, model: UODM):
    """(scores over the pool, index of the true receptacle, index of the goal receptacle or -1)."""
    room_type = {r.id: r.type for r in spec.layout.rooms}
    out = []
    for o in spec.objects:
        if o.observability == "visible":
            continue
        pool = [r for r in spec.receptacles if o.observability != "fo" or r.articulated]
        cands = [ReceptacleCandidate(room_type[r.room], r.category, r.id) for r in pool]
        sc = dict(model.rank_receptacles(o.category, cands))
        ids = [r.id for r in pool]
        goal = ids.index(o.goal.receptacle_id) if o.goal.receptacle_id in ids else -1
        out.append((np.array([sc[i] for i in ids]), ids.index(o.current.receptacle_id), goal))
    return out


def log_lik(data, t: float, goal_w: float) -> tuple[float, float, float]:
    """(mean log-probability of the truth, top-1 hit rate, mean top probability)."""
    ll, hit, top = [], [], []
    for s, k, g in data:
        z = s / t
        p = np.exp(z - z.max())
        if g >= 0:
            p[g] *= goal_w
        p /= p.sum()
        ll.append(np.log(max(p[k], 1e-12)))
        hit.append(float(np.argmax(p) == k))
        top.append(float(p.max()))
    return float(np.mean(ll)), float(np.mean(hit)), float(np.mean(top))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--splits", nargs="+", default=["multi-10-po", "multi-10-fo", "multi-20-po"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[300, 301, 302])
    ap.add_argument("--episodes", type=int, default=10)
    a = ap.parse_args(argv)
    model = UODM.load()
    data = []
    for split in a.splits:
        for seed in a.seeds:
            for i in range(a.episodes):
                data.extend(cases(generate_episode(split, seed, i), model))
    on_goal = np.mean([k == g for _, k, g in data])
    n_pool = np.mean([len(s) for s, _, _ in data])
    goal_w = max(on_goal * (n_pool - 1) / max(1 - on_goal, 1e-6), 1e-3)  # uniform-share equivalent
    print(f"{len(data)} unseen objects, pool {n_pool:.1f} receptacles, on own goal receptacle {on_goal:.3f} "
          f"-> goal_receptacle_weight ~ {goal_w:.3f} (relative to a uniform share)")
    best = None
    for t in np.geomspace(0.005, 2.0, 60):
        ll, hit, top = log_lik(data, float(t), goal_w)
        if best is None or ll > best[1]:
            best = (float(t), ll, hit, top)
    t, ll, hit, top = best
    u = float(np.mean([-np.log(len(s)) for s, _, _ in data]))
    print(f"best temperature {t:.4f}: mean log-lik {ll:.3f} (uniform {u:.3f}), top-1 {hit:.3f}, "
          f"mean top probability {top:.3f}")


if __name__ == "__main__":
    main()
