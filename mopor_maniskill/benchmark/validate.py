"""Re-check a generated episode: schema, tags, observability, reachability and (optionally) physics."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.default_episode import collision_tags
from ..core.episode import EpisodeSpec, EpisodeSpecError, load_episode
from ..core.navgrid import M2D, Geodesics
from ..core.status import ProblemCode, tagged
from ..core.visibility import VisibilityConfig, object_visibility
from .splits import SPLITS

__all__ = ["Problem", "check_episode", "check_physics", "validate_paths"]


@dataclass(frozen=True)
class Problem:
    """One thing wrong with one episode file: where, what kind (rules key on ``code``), and a
    message for people."""

    source: str
    code: ProblemCode
    what: str

    def __str__(self) -> str:
        return f"{self.source}: {tagged(self.code, self.what)}"


def _visibility_px(spec: EpisodeSpec) -> int:
    info = spec.generator.get("visibility", "")
    if "@" in info and info.endswith("px"):
        return int(info.rsplit("@", 1)[1][:-2])
    return SPLITS[spec.split].visibility_px if spec.split in SPLITS else 128


def check_episode(spec: EpisodeSpec, source: str = "<episode>") -> list[Problem]:
    """Geometric checks (no simulator): tags, observability labels, swaps/blocked, reachability."""
    out: list[Problem] = []
    t = spec.tags
    objs = spec.objects
    if t.n_objects != len(objs):
        out.append(Problem(source, ProblemCode.TAG_MISMATCH, f"tag n_objects={t.n_objects} but the episode has {len(objs)} objects"))
    counts = {k: sum(o.observability == k for o in objs) for k in ("visible", "po", "fo")}
    for k, tag in (("visible", t.n_visible), ("po", t.n_po), ("fo", t.n_fo)):
        if counts[k] != tag:
            out.append(Problem(source, ProblemCode.TAG_MISMATCH, f"tag n_{k}={tag} but {counts[k]} objects are labelled {k}"))
    for o in objs:
        surf = spec.receptacle(o.current.receptacle_id).surface(o.current.surface_id)
        if (o.observability == "fo") != surf.enclosed:
            out.append(Problem(source, ProblemCode.TAG_MISMATCH,
                               f"{o.id} is labelled {o.observability} but its current surface "
                               f"{'is' if surf.enclosed else 'is not'} inside a closed receptacle"))
    px = _visibility_px(spec)
    vis = object_visibility(spec, "current", cfg=VisibilityConfig(width=px, height=px))
    for o in objs:
        label = vis[o.id].label
        if o.observability == "visible" and label != "visible":
            out.append(Problem(source, ProblemCode.TAG_MISMATCH, f"{o.id} is tagged visible but the first view test says {label}"))
        if o.observability in ("po", "fo") and label != "hidden":
            out.append(Problem(source, ProblemCode.TAG_MISMATCH, f"{o.id} is tagged {o.observability} (unseen) but the first view test says {label}"))
    n_swap, n_blocked = collision_tags(objs)
    if n_swap != t.n_swap_pairs:
        out.append(Problem(source, ProblemCode.TAG_MISMATCH, f"tag n_swap_pairs={t.n_swap_pairs} but the placements make {n_swap}"))
    if n_blocked != t.n_blocked:
        out.append(Problem(source, ProblemCode.TAG_MISMATCH, f"tag n_blocked={t.n_blocked} but the placements make {n_blocked}"))
    geo = Geodesics(M2D.from_episode(spec))
    start = np.array([spec.agent_start.x, spec.agent_start.y])
    a = geo.approach(start)
    if not a.ok or a.snapped:
        out.append(Problem(source, ProblemCode.START_NOT_FREE, f"the agent start {tuple(start)} is not on free floor ({a.reason or 'inside an obstacle'})"))
    targets = [(f"receptacle {r.id}", (r.pose.x, r.pose.y)) for r in spec.receptacles]
    targets += [(f"object {o.id} current", o.current.position[:2]) for o in objs]
    targets += [(f"object {o.id} goal", o.goal.position[:2]) for o in objs]
    d = geo.distances_from(start, np.array([p for _, p in targets]))
    for (name, _), dist in zip(targets, d):
        if not np.isfinite(dist):
            out.append(Problem(source, ProblemCode.UNREACHABLE, f"{name} is not reachable from the agent start"))
    return out


def check_physics(spec: EpisodeSpec, source: str, env=None, tolerance_m: float = 0.02) -> list[Problem]:
    """Objects must rest within ``tolerance_m`` after 1 s of physics, in both phases (simulator)."""
    import gymnasium as gym

    import mopor_maniskill.tasks  # noqa: F401  (registers the env)

    own = env is None
    if own:
        env = gym.make("MoPOR-Rearrange-v1", episode=spec.to_dict(), obs_mode="state_dict")
    out = []
    try:
        for phase in ("goal", "current"):
            env.reset(options={"episode": spec, "phase": phase})
            u = env.unwrapped
            start = u.object_positions()
            zero = np.zeros(env.action_space.shape, dtype=np.float32)
            for _ in range(int(u.control_freq)):
                env.step(zero)
            end = u.object_positions()
            for oid, p in start.items():
                moved = float(np.linalg.norm(end[oid] - p))
                if moved > tolerance_m:
                    out.append(Problem(source, ProblemCode.UNSTABLE, f"{oid} moved {moved * 100:.1f} cm in 1 s ({phase} state)"))
    finally:
        if own:
            env.close()
    return out


def validate_paths(paths, physics: bool = True) -> list[Problem]:
    """Validate episode files (or folders of them); returns every problem found."""
    from pathlib import Path

    files = []
    for p in map(Path, paths):
        if p.is_dir():
            files += sorted(f for f in p.glob("*.json") if f.name != "index.json")
        else:
            files.append(p)
    problems: list[Problem] = []
    env = None
    try:
        for f in files:
            try:
                spec = load_episode(f)
            except EpisodeSpecError as exc:
                problems.append(Problem(str(f), ProblemCode.SCHEMA, str(exc)))
                continue
            problems += check_episode(spec, str(f))
            if physics:
                if env is None:
                    import gymnasium as gym

                    import mopor_maniskill.tasks  # noqa: F401  (registers the env)
                    env = gym.make("MoPOR-Rearrange-v1", episode=spec.to_dict(), obs_mode="state_dict")
                problems += check_physics(spec, str(f), env)
    finally:
        if env is not None:
            env.close()
    if not files:
        problems.append(Problem(",".join(map(str, paths)), ProblemCode.NO_FILES, "no episode files found"))
    return problems
