"""The agent's perceived maps against the spec's, after the goal-state exploration.

    python benchmarks/perceived_maps.py --split multi-10-po --seed 61 --episodes 3

Per episode (``EvalConfig(maps="perceived")``, the runner's exploration): ``M^2D`` from depth
against ``M2D.from_episode`` rasterised on the same lattice (cells of the apartment's drivable
floor the perceived map blocks or frees, for unknown cells counted as occupied, the default,
and as free), geodesic distances between the agent's start, every receptacle centre and every
goal position on the two maps (the agent's own map on its own lattice), the fitted receptacles
(heading, centre and size errors, resting-surface centre and height errors by surface id) and
the goal supports (the spec's goal receptacle and surface).
docs/design.md, "Agent side and skills".
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.core.navgrid import M2D, GeodesicDistance
from mopor_maniskill.eval.config import EvalConfig
from mopor_maniskill.eval.episode_task import make_env
from mopor_maniskill.eval.runner import EpisodeRunner


def map_cells(floor, ref: M2D, unknown_is_occupied: bool) -> dict:
    m = floor.to_m2d(ref.bounds, unknown_is_occupied=unknown_is_occupied)
    main = ref.geodesics.labels == ref.geodesics.main_component
    return {"drivable": int(main.sum()), "blocked": int((main & ~m.free).sum()),
            "freed": int((m.free & ~ref.free).sum()),
            "occ_differ_inside": int(((m.occupied != ref.occupied) & (main | ref.inflated & ~ref.occupied | m.occupied)).sum())}


def geodesic_errors(spec, agent_map: M2D, ref: M2D) -> dict:
    pts = [(spec.agent_start.x, spec.agent_start.y)] + [(r.pose.x, r.pose.y) for r in spec.receptacles]
    pts += [tuple(o.goal.position[:2]) for o in spec.objects]
    a = GeodesicDistance(ref).precompute(pts)
    b = GeodesicDistance(agent_map).precompute(pts)
    iu = np.triu_indices(len(pts), 1)
    a, b = a[iu], b[iu]
    fin = np.isfinite(a) & np.isfinite(b)
    d = np.abs(b[fin] - a[fin])
    rel = d / np.maximum(a[fin], 0.5)
    return {"pairs": len(a), "inf_only_perceived": int((np.isfinite(a) & ~np.isfinite(b)).sum()),
            "inf_only_spec": int((~np.isfinite(a) & np.isfinite(b)).sum()), "mean_abs_m": float(d.mean()),
            "median_rel": float(np.median(rel)), "p95_rel": float(np.percentile(rel, 95)), "max_abs_m": float(d.max()),
            "mean_signed_m": float((b[fin] - a[fin]).mean())}


def receptacle_errors(spec, agent) -> dict:
    yaw_ok, dc, ds, sxy, sz, n_s, missing = 0, [], [], [], [], 0, 0
    for m in agent.models:
        r = spec.receptacle(m.receptacle_id)
        dyaw = (m.pose.yaw - r.pose.yaw + math.pi) % (2 * math.pi) - math.pi
        yaw_ok += abs(dyaw) < 0.1
        dc.append(math.hypot(m.pose.x - r.pose.x, m.pose.y - r.pose.y))
        ds.append(float(np.max(np.abs(np.array(m.size) - np.array(r.size)))))
        for s in r.surfaces:
            n_s += 1
            try:
                ps = m.surface(s.id)
            except KeyError:
                missing += 1
                continue
            wx, wy = r.pose.transform(s.cx, s.cy)
            sxy.append(math.hypot(ps.center_xy[0] - wx, ps.center_xy[1] - wy))
            sz.append(abs(ps.z - s.z))
    return {"n": len(agent.models), "n_spec": len(spec.receptacles), "yaw_ok": yaw_ok,
            "centre_mean_m": float(np.mean(dc)), "centre_max_m": float(np.max(dc)),
            "size_max_mean_m": float(np.mean(ds)), "size_max_max_m": float(np.max(ds)),
            "surfaces": n_s, "surfaces_missing": missing, "surface_xy_mean_m": float(np.mean(sxy)),
            "surface_xy_max_m": float(np.max(sxy)), "surface_z_mean_m": float(np.mean(sz)), "surface_z_max_m": float(np.max(sz))}


def support_accuracy(spec, agent) -> dict:
    n = same_rec = same = 0
    for o in agent.objects:
        g = spec.object(o.object_id).goal
        n += 1
        s = agent.goal_support.get(o.object_id)
        same_rec += s is not None and s[0] == g.receptacle_id
        same += s == (g.receptacle_id, g.surface_id)
    return {"objects": n, "receptacle_ok": same_rec, "surface_ok": same}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--split", default="multi-10-po")
    ap.add_argument("--seed", type=int, default=61)
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--method", default="ours")
    args = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    cfg = EvalConfig(maps="perceived")
    for i in range(args.first, args.first + args.episodes):
        spec = generate_episode(args.split, args.seed, i)
        env = make_env(spec, cfg)
        env.reset()
        t = time.perf_counter()
        runner = EpisodeRunner(env, args.method, cfg, seed=args.seed * 1000 + i)
        runner.explore_goal()
        ref = M2D.from_episode(spec)
        floor = runner.goal_perceiver.floor
        print(f"## {spec.episode_id} ({floor.n_frames} frames, {time.perf_counter() - t:.0f} s)")
        for unknown in (True, False):
            print(f"cells, unknown {'occupied' if unknown else 'free'}:", map_cells(floor, ref, unknown))
        print("geodesics (agent map vs spec map):", {k: round(v, 3) if isinstance(v, float) else v
                                                     for k, v in geodesic_errors(spec, runner.agent.occupancy, ref).items()})
        print("receptacles:", {k: round(v, 3) if isinstance(v, float) else v
                               for k, v in receptacle_errors(spec, runner.agent).items()})
        print("goal supports:", support_accuracy(spec, runner.agent))
        env.close()


if __name__ == "__main__":
    main()
