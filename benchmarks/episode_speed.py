"""Wall seconds of one evaluation episode, and where they go.

Runs a method (default ``ours``: the learned detector, UODM, CEM buffers, DSG-CQL) on benchmark
episodes in this process, one torch thread, and prints per episode the wall seconds and a
profile: exclusive seconds per (phase, section), so the rows add up to the wall time, plus
counts (control steps and physics substeps, rendered views, perceived views, decisions) and the
inclusive seconds of each skill. Phases: ``build`` (episode generation, env build and reset),
``goal exploration`` (Algorithm 1 line 1), ``current state`` (line 2) and ``rearrangement``
(the loop). Sections: physics, rendering, perception, UODM (search candidates), collision
resolution + CEM, planner (DSG + Q-network and the rest of a decision), geodesics, the skills'
own Python (navigate, open/close, pick, place, look) and ``other``.

    .venv/bin/python benchmarks/episode_speed.py [--splits multi-10-po multi-40-po] [--episodes 1] [--seed 7]
    .venv/bin/python benchmarks/episode_speed.py --against /path/to/old/checkout   # ratios old/new
    .venv/bin/python benchmarks/episode_speed.py --navigation physical kinematic --against OLD
    .venv/bin/python benchmarks/episode_speed.py --splits multi-10-po --asset-tiers primitive real   # real / primitive
    .venv/bin/python benchmarks/episode_speed.py --method ours-rgbd --against-method ours --against OLD
        # like for like against a checkout whose ``ours`` perceived with the simulator's labels

``--against DIR`` runs this same script with ``DIR``'s code (``DIR/.venv/bin/python``, whose
editable install imports ``DIR``; a git worktree of an old commit does) episode by episode, alternating with this checkout, so both see
the same machine load, and prints new/old ratios. One process per side keeps the renderer's
one-off pipeline compilation (lavapipe, seconds) out of the episodes: a warm-up env renders
once before the first episode, and its seconds are printed apart. Measure on an otherwise
idle machine: the figures are wall time.
"""

from __future__ import annotations

import argparse
import functools
import importlib
import json
import os
import subprocess
import sys
import time
from collections import Counter, defaultdict

os.environ.setdefault("OMP_NUM_THREADS", "1")

PHASES = ("build", "goal exploration", "current state", "rearrangement")

# (module, attribute path, kind, label): kind "phase" switches the phase, "section" times a
# section. Entries a checkout does not have are skipped, so older code is profiled too.
TARGETS = (
    ("mopor_maniskill.eval.episode_task", "make_env", "section", "env build"),
    ("mopor_maniskill.eval.runner", "make_env", "section", "env build"),
    ("mopor_maniskill.benchmark.generator", "generate_episode", "section", "episode generation"),
    ("mopor_maniskill.eval.runner", "EpisodeRunner.explore_goal", "phase", "goal exploration"),
    ("mopor_maniskill.eval.runner", "EpisodeRunner.observe_current", "phase", "current state"),
    ("mopor_maniskill.eval.runner", "EpisodeRunner.decide", "section", "planner (DSG + Q-network, rest of a decision)"),
    ("mopor_maniskill.eval.resolution", "KnownCollisions.resolve", "section", "collision resolution + CEM"),
    ("mopor_maniskill.eval.runner", "EpisodeRunner._resolve", "section", "collision resolution + CEM"),
    ("mopor_maniskill.eval.searchers", "ReceptacleSearch.candidates", "section", "UODM / search candidates"),
    ("mopor_maniskill.eval.runner", "EpisodeRunner._candidates", "section", "UODM / search candidates"),
    ("mopor_maniskill.skills.primitives", "SkillContext.process", "section", "perception"),
    ("mopor_maniskill.eval.runner", "EpisodeRunner._fused", "section", "perception"),
    ("mopor_maniskill.tasks.envs.rearrange", "MoPORRearrangeEnv.step", "section", "physics"),
    ("mopor_maniskill.tasks.envs.rearrange", "MoPORRearrangeEnv.step_base", "section", "physics"),
    ("mopor_maniskill.tasks.envs.rearrange", "MoPORRearrangeEnv.get_obs", "section", "rendering"),
    ("mopor_maniskill.tasks.envs.rearrange", "MoPORRearrangeEnv.render_view", "section", "rendering"),
    ("mopor_maniskill.tasks.envs.rearrange", "MoPORRearrangeEnv.reset", "section", "env reset"),
    ("mopor_maniskill.core.navgrid.geodesics", "Geodesics.path", "section", "geodesics"),
    ("mopor_maniskill.core.navgrid.geodesics", "Geodesics.distance_matrix", "section", "geodesics"),
    ("mopor_maniskill.skills.primitives", "navigate", "section", "skill: navigate"),
    ("mopor_maniskill.skills.primitives", "open_receptacle", "section", "skill: open/close"),
    ("mopor_maniskill.skills.primitives", "close_receptacle", "section", "skill: open/close"),
    ("mopor_maniskill.skills.primitives", "pick", "section", "skill: pick"),
    ("mopor_maniskill.skills.primitives", "place", "section", "skill: place"),
    ("mopor_maniskill.skills.primitives", "look", "section", "skill: look"),
)


class Tracer:
    """Exclusive time per (phase, section): a call's time, less that of the traced calls inside it."""

    def __init__(self):
        self.excl: dict[tuple[str, str], float] = defaultdict(float)
        self.incl: dict[str, float] = defaultdict(float)
        self.calls: Counter = Counter()
        self.stack: list[list] = []  # [label, t of last resume]
        self.phase = "build"

    def wrap(self, fn, kind: str, label: str, key: str):
        tracer = self

        @functools.wraps(fn)
        def traced(*a, **k):
            t = time.perf_counter()
            if tracer.stack:
                top = tracer.stack[-1]
                tracer.excl[(tracer.phase, top[0])] += t - top[1]
            if kind == "phase":
                tracer.phase = label
            tracer.stack.append([label if kind == "section" else "other", t])
            tracer.calls[key] += 1
            outermost = all(s[0] != label for s in tracer.stack[:-1])
            try:
                return fn(*a, **k)
            finally:
                t2 = time.perf_counter()
                lab, ts = tracer.stack.pop()
                tracer.excl[(tracer.phase, lab)] += t2 - ts
                if outermost:
                    tracer.incl[label] += t2 - t
                if kind == "phase":  # the phases follow each other: the next one starts
                    tracer.phase = PHASES[min(PHASES.index(label) + 1, len(PHASES) - 1)]
                if tracer.stack:
                    tracer.stack[-1][1] = t2

        return traced

    def install(self) -> list[str]:
        """Patch every target this checkout has (in each module that imported it by name)."""
        done = []
        for mod_name, path, kind, label in TARGETS:
            try:
                mod = importlib.import_module(mod_name)
            except ImportError:
                continue
            owner, *rest = path.split(".")
            obj = getattr(mod, owner, None)
            if obj is None or (rest and not hasattr(obj, rest[0])):
                continue
            if rest:
                fn = obj.__dict__.get(rest[0]) or getattr(obj, rest[0])
                setattr(obj, rest[0], self.wrap(fn, kind, label, path))
            else:
                wrapped = self.wrap(obj, kind, label, path)
                for m in list(sys.modules.values()):  # `from x import f` copies too
                    if getattr(m, "__name__", "").startswith("mopor_maniskill") and getattr(m, owner, None) is obj:
                        setattr(m, owner, wrapped)
            done.append(f"{mod_name}.{path}")
        return done


def _counts(env_cls) -> dict:
    return {k: getattr(env_cls, "_bench_" + k, 0) for k in ("control_steps", "substeps", "views")}


def _count_sim(env_cls) -> None:
    """Count control steps, physics substeps and rendered views on the env class."""
    for k in ("control_steps", "substeps", "views"):
        setattr(env_cls, "_bench_" + k, 0)
    step, sensor_data = env_cls.step, env_cls._get_obs_sensor_data
    lean = env_cls.__dict__.get("step_base")

    def counted_step(self, *a, **k):
        env_cls._bench_control_steps += 1
        env_cls._bench_substeps += self._sim_steps_per_control
        return step(self, *a, **k)

    def counted_sensor_data(self, *a, **k):  # a rendered view, by get_obs or the lean render_view
        env_cls._bench_views += 1
        return sensor_data(self, *a, **k)

    env_cls.step, env_cls._get_obs_sensor_data = counted_step, counted_sensor_data
    if lean is not None:
        def counted_lean(self, *a, **k):
            took = lean(self, *a, **k)
            if took:
                env_cls._bench_control_steps += 1
                env_cls._bench_substeps += self._sim_steps_per_control
            return took
        env_cls.step_base = counted_lean


def run_one(split: str, seed: int, index: int, method: str, camera: int, state: dict,
            navigation: str = "physical", asset_tier: str = "primitive") -> dict:
    """One episode, profiled; ``state`` holds the tracer and the env class across episodes."""
    from mopor_maniskill.eval.task import EvalConfig, EvalTask, run_task

    extra = {} if navigation == "physical" else {"navigation": navigation}  # older code: physical only
    if asset_tier != "primitive":
        extra["asset_tier"] = asset_tier

    tr: Tracer = state["tracer"]
    env_cls = state["env_cls"]
    tr.excl.clear(), tr.incl.clear(), tr.calls.clear()
    tr.phase = "build"
    before = _counts(env_cls)
    t = time.perf_counter()
    row = run_task(EvalTask(split, seed, index, method, EvalConfig(camera=camera, **extra)))
    wall = time.perf_counter() - t
    after = _counts(env_cls)
    counts = {k: after[k] - before[k] for k in after}
    counts["perceived views"] = tr.calls["SkillContext.process"]
    counts["decisions"] = tr.calls["EpisodeRunner.decide"]
    traced = sum(tr.excl.values())
    prof = {f"{p} | {s}": v for (p, s), v in tr.excl.items()}
    prof["build | other"] = prof.get("build | other", 0.0) + (wall - traced)
    return {"episode": row.episode_id, "success": bool(row.success), "steps": int(row.n_steps),
            "ttl_m": float(row.ttl_m), "wall_s": wall, "error": row.error[:200], "profile": prof,
            "skills_incl": {k: v for k, v in tr.incl.items() if k.startswith("skill:")}, "counts": counts}


def warm_up(state: dict, asset_tier: str = "primitive") -> float:
    """Build one env and render it once (the renderer's pipelines are compiled once per process),
    and load UODM's encoder and networks (an evaluation worker loads them once, then keeps them).
    The real tier's converted meshes are cached once per machine, on disk, not here."""
    import gymnasium as gym

    t = time.perf_counter()
    tier = {} if asset_tier == "primitive" else {"asset_tier": asset_tier}
    env = gym.make("MoPOR-Rearrange-v1", obs_mode="rgb+depth+segmentation", control_mode="pd_base_pos", **tier)
    env.reset()
    env.close()
    shared = None
    for mod_name, attr in (("mopor_maniskill.eval.searchers", "shared_uodm"), ("mopor_maniskill.eval.runner", "_uodm")):
        try:
            shared = getattr(importlib.import_module(mod_name), attr, None)
        except ImportError:  # an older checkout's layout
            continue
        if shared is not None:
            break
    if shared is not None:
        from mopor_maniskill.policies.uodm import ReceptacleCandidate

        shared().rank_receptacles_batch(["warm-up"], [ReceptacleCandidate("kitchen", "counter", "warm-up")])
    return time.perf_counter() - t


def serve(args) -> None:
    """Worker mode (``--serve``): read 'split seed index' lines, answer one JSON line each."""
    state = setup(args.method)
    print(json.dumps({"warm_up_s": warm_up(state, args.asset_tiers), "patched": state["patched"]}), flush=True)
    for line in sys.stdin:
        split, seed, index = line.split()
        print(json.dumps(run_one(split, int(seed), int(index), args.method, args.camera, state, args.navigation,
                                 args.asset_tiers)), flush=True)


def setup(method: str) -> dict:
    import torch

    torch.set_num_threads(1)
    from mopor_maniskill.tasks.envs.rearrange import MoPORRearrangeEnv

    import mopor_maniskill.eval.task  # noqa: F401  (imports the runner and the simulator)

    _count_sim(MoPORRearrangeEnv)
    tr = Tracer()
    return {"tracer": tr, "patched": tr.install(), "env_cls": MoPORRearrangeEnv}


class Side:
    """One checkout served in a subprocess."""

    def __init__(self, name: str, root: str, args, navigation: str = "physical", asset_tier: str = "primitive",
                 method: str = ""):
        py = os.path.join(root, ".venv", "bin", "python")
        self.name = name
        tier = [] if asset_tier == "primitive" else ["--asset-tiers", asset_tier]  # an old script has no such flag
        self.p = subprocess.Popen([py, os.path.abspath(__file__), "--serve", "--method", method or args.method,
                                   "--camera", str(args.camera), "--navigation", navigation, *tier], cwd=root,
                                  text=True, stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        hello = json.loads(self.p.stdout.readline())
        self.warm_up_s = hello["warm_up_s"]

    def run(self, split, seed, index) -> dict:
        self.p.stdin.write(f"{split} {seed} {index}\n")
        self.p.stdin.flush()
        return json.loads(self.p.stdout.readline())

    def close(self):
        self.p.stdin.close()
        self.p.wait()


def print_profile(r: dict, title: str) -> None:
    print(f"  {title}: {r['episode']} success={r['success']} steps={r['steps']} ttl={r['ttl_m']:.2f} m "
          f"wall={r['wall_s']:.1f} s")
    rows = sorted(r["profile"].items(), key=lambda kv: (PHASES.index(kv[0].split(" | ")[0]), -kv[1]))
    for k, v in rows:
        if v >= 0.05:
            print(f"    {k:70s} {v:7.2f} s {100 * v / r['wall_s']:5.1f}%")
    print("    counts: " + ", ".join(f"{k} {v}" for k, v in r["counts"].items()))
    print("    skills, inclusive: " + ", ".join(f"{k[7:]} {v:.1f} s" for k, v in sorted(r["skills_incl"].items())))
    if r["error"]:
        print(f"    error: {r['error']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--splits", nargs="+", default=["multi-10-po", "multi-40-po"])
    ap.add_argument("--episodes", type=int, default=1, help="episodes per split")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--method", default="ours")
    ap.add_argument("--camera", type=int, default=128)
    ap.add_argument("--navigation", nargs="+", default=["physical"], choices=("physical", "kinematic"),
                    help="this checkout's navigation mode(s), one process each (the --against side drives physically)")
    ap.add_argument("--asset-tiers", nargs="+", default=["primitive"], choices=("primitive", "real"),
                    help="this checkout's asset tier(s), one process each per navigation mode; with both, "
                         "real/primitive ratios are printed")
    ap.add_argument("--against", default="", help="an old checkout (with .venv) to measure against")
    ap.add_argument("--against-method", default="", help="the old checkout's method (default: --method); e.g. "
                    "'ours' of a checkout from before the learned detector against this one's 'ours-rgbd'")
    ap.add_argument("--json", default="", help="also write every result here")
    ap.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.serve:
        a.navigation, a.asset_tiers = a.navigation[0], a.asset_tiers[0]
        serve(a)
        return
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    tiers = a.asset_tiers
    sides = [Side(f"new {nav}" + (f" {tier}" if len(tiers) > 1 or tier != "primitive" else ""), here, a, nav, tier)
             for nav in a.navigation for tier in tiers]
    if a.against:
        sides.append(Side("old", os.path.abspath(a.against), a, method=a.against_method))
    print(f"method={a.method} seed={a.seed} camera={a.camera} torch_threads=1; warm-up (renderer, UODM: once per "
          "process, not in the episodes): " + ", ".join(f"{s.name} {s.warm_up_s:.1f} s" for s in sides))
    results = []
    for split in a.splits:
        for i in range(a.episodes):
            rs = {s.name: s.run(split, a.seed, i) for s in (sides if i % 2 == 0 else sides[::-1])}
            results.append({"split": split, "index": i, **rs})
            for s in sides:
                print_profile(rs[s.name], s.name)
            for name in (n for n in rs if n != "old" and "old" in rs):
                o, n = rs["old"], rs[name]
                same = o["success"] == n["success"]
                print(f"  {split} #{i}: {name}/old wall {n['wall_s'] / o['wall_s']:.3f} "
                      f"({n['wall_s']:.1f} / {o['wall_s']:.1f} s); success {'same' if same else 'DIFFERS'}; "
                      f"TTL {n['ttl_m']:.3f} vs {o['ttl_m']:.3f} m")
            for nav in a.navigation if "real" in tiers and "primitive" in tiers else ():
                r, p = rs[f"new {nav} real"], rs[f"new {nav} primitive"]
                print(f"  {split} #{i}: {nav} real/primitive wall {r['wall_s'] / p['wall_s']:.3f} "
                      f"({r['wall_s']:.1f} / {p['wall_s']:.1f} s); success "
                      f"{'same' if r['success'] == p['success'] else 'DIFFERS'}; "
                      f"TTL {r['ttl_m']:.3f} vs {p['ttl_m']:.3f} m")
    for s in sides:
        s.close()
    for split in a.splits:
        rs = [r for r in results if r["split"] == split]
        mean = {s.name: sum(r[s.name]["wall_s"] for r in rs) / len(rs) for s in sides}
        line = f"{split}: mean wall " + ", ".join(f"{k} {v:.1f} s" for k, v in mean.items())
        if a.against:
            line += "; ratio to old " + ", ".join(f"{k} {v / mean['old']:.3f}" for k, v in mean.items() if k != "old")
        if "real" in tiers and "primitive" in tiers:
            line += "; real/primitive " + ", ".join(
                f"{nav} {mean[f'new {nav} real'] / mean[f'new {nav} primitive']:.3f}" for nav in a.navigation)
        print(line)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
