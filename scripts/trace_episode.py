"""Run one method on one benchmark episode and print every step: what a row of
``episodes.csv`` came from, for tracing a failure or a TTL.

    .venv/bin/python scripts/trace_episode.py multi-10-po 23 15 oracle

Prints the outcome (success, steps, search attempts, metres, error), then per step its kind,
object, target, success, metres, the objects found on the way and the skill's reason, then every
object left more than 10 cm from its goal, with the world model's status for it (``None``: the
goal-state exploration never saw it). Same settings as ``mopor eval`` (its default
:class:`~mopor_maniskill.eval.task.EvalConfig`, episode seed ``seed * 1000 + index``).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.eval.runner import EpisodeRunner, make_env
from mopor_maniskill.eval.task import EvalConfig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("split")
    ap.add_argument("seed", type=int)
    ap.add_argument("index", type=int)
    ap.add_argument("method")
    args = ap.parse_args()
    spec = generate_episode(args.split, args.seed, args.index)
    cfg = EvalConfig()
    env = make_env(spec, cfg)
    env.reset()
    runner = EpisodeRunner(env, args.method, cfg, seed=args.seed * 1000 + args.index)
    t0 = time.perf_counter()
    out = runner.run()
    print(f"{spec.episode_id} {args.method}: success {out.success}, {out.n_steps} steps, "
          f"{out.n_search_attempts} search attempts, {out.traversal_m:.1f} m, "
          f"error {out.error or '-'}, {time.perf_counter() - t0:.0f} s")
    print("unseen at start:", ", ".join(sorted(runner._unseen_start)) or "-")
    for s in out.steps:
        print(f"{s.index:3d} {s.kind:10s} {s.object_id:22s} {str(s.target)[:28]:28s} "
              f"ok={s.success!s:5s} {s.traversal_m:6.1f} m found={','.join(s.found) or '-'} {s.reason}")
    u = env.unwrapped
    pos, goal = u.object_positions(), u.goal_positions_now()
    known = {o.object_id for o in runner.wm.objects}
    for o in spec.objects:
        d = float(np.linalg.norm(np.asarray(pos[o.id]) - np.asarray(goal[o.id])))
        if d > 0.1:
            status = runner.wm.object(o.id).status if o.id in known else None
            print(f"not at its goal: {o.id} {d:.2f} m away, at {np.round(pos[o.id], 2)}, "
                  f"goal {np.round(goal[o.id], 2)}, world model: {status}")
    env.close()


if __name__ == "__main__":
    main()
