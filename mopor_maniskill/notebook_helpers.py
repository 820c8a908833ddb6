"""Tables and pictures for the notebooks (``notebooks/*.ipynb``), so that they hold no logic.

Every function here takes the library's own objects (an env observation, an
:class:`~mopor_maniskill.core.episode.EpisodeSpec`, a runner
:class:`~mopor_maniskill.eval.runner.Decision` or
:class:`~mopor_maniskill.eval.runner.StepRecord`, a
:class:`~mopor_maniskill.core.planning.PlanningState`) and returns a pandas DataFrame or a
matplotlib figure / axes. The top-down drawings themselves live in :mod:`mopor_maniskill.viz`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import pandas as pd

from . import viz
from .core.episode import EpisodeSpec
from .core.planning import QValuePlanner
from .policies.planner.dsg import LENGTH_SCALE_M, build_dsg

plt = viz.plt

__all__ = [
    "camera_images", "candidates_frame", "closed_receptacle_with_objects", "draw_dsg", "draw_ego",
    "draw_goal_and_current", "draw_resolution", "draw_step", "dsg_frame", "q_values", "resolution_frame",
    "segment_frame", "show_image", "state_frame", "steps_frame", "visible_ids",
]


# ------------------------------------------------------------------------ egocentric views
def camera_images(obs, camera: str = "head_camera") -> dict[str, np.ndarray]:
    """The first env's ``rgb`` (H, W, 3 uint8), ``depth_m`` (H, W float, metres) and
    ``segmentation`` (H, W int) of ``camera`` in an observation (``obs_mode`` with rgb, depth and
    segmentation)."""
    cam = obs["sensor_data"][camera]
    out = {}
    if "rgb" in cam:
        out["rgb"] = np.asarray(cam["rgb"][0].cpu().numpy())
    if "depth" in cam:
        out["depth_m"] = cam["depth"][0, ..., 0].cpu().numpy().astype(np.float32) / 1000.0
    if "segmentation" in cam:
        out["segmentation"] = cam["segmentation"][0, ..., 0].cpu().numpy().astype(np.int64)
    return out


def draw_ego(obs, title: str = "", camera: str = "head_camera"):
    """RGB, depth and segmentation of one observation side by side; returns the figure."""
    imgs = camera_images(obs, camera)
    panels = [("RGB", imgs.get("rgb")),
              ("depth [m]", viz.colorize_depth(imgs["depth_m"]) if "depth_m" in imgs else None),
              ("segmentation", viz.color_segmentation(imgs["segmentation"]) if "segmentation" in imgs else None)]
    panels = [(n, im) for n, im in panels if im is not None]
    fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.6), squeeze=False)
    for ax, (name, im) in zip(axes[0], panels):
        ax.imshow(im)
        ax.set_title(name, fontsize=9)
        ax.axis("off")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def show_image(image, title: str = "", size: float = 5.0):
    """One image (H, W, 3) on its own axes, no ticks; returns the axes."""
    _, ax = plt.subplots(figsize=(size, size))
    ax.imshow(np.asarray(image))
    ax.set_title(title, fontsize=9)
    ax.axis("off")
    return ax


def visible_ids(env, obs, kind: str = "object", min_pixels: int = 1, camera: str = "head_camera") -> list[str]:
    """Ids of the ``kind`` ('object', 'receptacle', ...) segments in the egocentric view, most
    pixels first (the env's ``segment_table`` maps segmentation ids to identities)."""
    seg = camera_images(obs, camera)["segmentation"]
    table = env.unwrapped.segment_table
    ids, counts = np.unique(seg, return_counts=True)
    px: dict[str, int] = {}
    for sid, n in zip(ids.tolist(), counts.tolist()):
        info = table.get(int(sid))
        if info is not None and info.kind == kind:
            px[info.id] = px.get(info.id, 0) + int(n)
    return [i for i, n in sorted(px.items(), key=lambda t: -t[1]) if n >= min_pixels]


def segment_frame(env, obs, camera: str = "head_camera"):
    """One row per identity in the egocentric view: kind, id, category, room, pixels."""
    seg = camera_images(obs, camera)["segmentation"]
    table = env.unwrapped.segment_table
    ids, counts = np.unique(seg, return_counts=True)
    rows: dict[tuple, int] = {}
    for sid, n in zip(ids.tolist(), counts.tolist()):
        info = table.get(int(sid))
        if info is None:
            continue
        key = (info.kind, info.id, info.category, info.room)
        rows[key] = rows.get(key, 0) + int(n)
    df = pd.DataFrame([(*k, n) for k, n in rows.items()], columns=["kind", "id", "category", "room", "pixels"])
    return df.sort_values(["kind", "pixels"], ascending=[True, False], ignore_index=True)


def closed_receptacle_with_objects(spec: EpisodeSpec, prefer: Sequence[str] = ("fridge",)) -> tuple[str, list[str]]:
    """An articulated receptacle that holds objects in the current (shuffled) state, and those
    objects (F.O.: invisible until it is opened). Categories in ``prefer`` come first."""
    inside: dict[str, list[str]] = {}
    for o in spec.objects:
        if o.starts_inside_closed:
            inside.setdefault(o.current.receptacle_id, []).append(o.id)
    if not inside:
        raise ValueError(f"{spec.episode_id}: no object starts inside a closed receptacle (use an '-fo' split)")

    def rank(rid: str):
        cat = spec.receptacle(rid).category
        return (prefer.index(cat) if cat in prefer else len(prefer), rid)

    rid = min(inside, key=rank)
    return rid, sorted(inside[rid])


def draw_goal_and_current(spec: EpisodeSpec):
    """The goal (tidy) state and the current (shuffled) state side by side; returns the figure."""
    x0, y0, x1, y1 = spec.layout.bounds
    w = max(5.0, (x1 - x0) * 0.75)
    fig, axes = plt.subplots(1, 2, figsize=(2 * w, max(4.5, (y1 - y0) * 0.75)))
    viz.draw_topdown(spec, ax=axes[0], phase="goal", title="goal state (tidy): * object goals")
    viz.draw_topdown(spec, ax=axes[1], phase="current",
                     title="current state (shuffled): o visible, s P.O., D F.O.; red = misplaced")
    fig.tight_layout()
    return fig


# ------------------------------------------------------------------------ planning decisions
def state_frame(state) -> pd.DataFrame:
    """One row per object of a :class:`~mopor_maniskill.core.planning.PlanningState`."""
    rows = [{"object": o.object_id, "label": o.label, "unseen": o.unseen, "blocked": o.blocked, "buffer": o.buffer,
                 "done": o.done, "source": tuple(round(v, 2) for v in o.source_position),
                 "goal": tuple(round(v, 2) for v in o.goal_position),
                 "candidates": len(o.candidate_receptacles), "occupies_goal_of": ", ".join(o.occupies_goal_of)}
            for o in state.objects]
    return pd.DataFrame(rows)


def candidates_frame(decision, top: int = 5) -> pd.DataFrame:
    """UODM's ranked guesses: for every unseen object, its ``top`` candidate receptacles with
    their scores (``decision.candidates``)."""
    labels = {o.object_id: o.label for o in decision.state.objects}
    rows = []
    for oid, ranked in decision.candidates.items():
        for k, (rid, score) in enumerate(ranked[:top]):
            room, _, rec = rid.partition("/")
            rows.append({"object": oid, "label": labels.get(oid, ""), "rank": k + 1, "room": room, "receptacle": rec or rid,
                             "score": round(float(score), 4)})
    return pd.DataFrame(rows, columns=["object", "label", "rank", "room", "receptacle", "score"])


def resolution_frame(resolution) -> pd.DataFrame:
    """Collision resolution, one row per object: case (none / blocked / swap ...), who blocks
    whom, where it goes next (goal, CEM buffer, or held), the buffer's objective."""
    cols = ["object", "case", "misplaced", "blocked_by", "blocks", "next", "position", "buffer_for",
            "buffer_objective"]
    if resolution is None:
        return pd.DataFrame(columns=cols)
    rows = []
    for r in resolution:
        g = r.resolved_goal
        rows.append({"object": r.object_id, "case": r.case, "misplaced": r.misplaced, "blocked_by": ", ".join(r.blocked_by),
                         "blocks": ", ".join(r.blocks), "next": g.kind, "position": tuple(round(v, 2) for v in g.position),
                         "buffer_for": r.buffer_for or "",
                         "buffer_objective": None if r.buffer_objective is None else round(r.buffer_objective, 3)})
    return pd.DataFrame(rows, columns=cols)


def draw_resolution(spec: EpisodeSpec, resolution, ax=None, title: str | None = None):
    """The current state with the collision cases: swap pairs joined in purple, blocked objects
    ringed red, and for each buffered object an arrow to its CEM buffer (orange X)."""
    if resolution is None:
        return viz.draw_topdown(spec, ax=ax, phase="both", label_receptacles=False, title=title)
    res = list(resolution)
    buffers = [r.resolved_goal.position for r in res if r.is_buffer]
    ax = viz.draw_topdown(spec, ax=ax, phase="both", label_receptacles=False, buffers=buffers,
                          title=title or f"collision resolution: {len(resolution.swaps)} swap(s), "
                                         f"{sum(r.case == 'blocked' for r in res)} blocked, {len(buffers)} buffer(s)")
    pos = {o.id: o.current.position for o in spec.objects}
    for a, b in resolution.swaps:
        if a in pos and b in pos:
            ax.plot([pos[a][0], pos[b][0]], [pos[a][1], pos[b][1]], color="#7b2cbf", lw=2, ls="--")
    for r in res:
        p = pos.get(r.object_id)
        if p is None:
            continue
        if r.case == "blocked" or r.is_static:
            ax.plot(p[0], p[1], marker="o", ms=13, mfc="none", mec="#d00000", mew=1.5)
        if r.is_buffer:
            q = r.resolved_goal.position
            ax.annotate("", xy=(q[0], q[1]), xytext=(p[0], p[1]),
                        arrowprops={"arrowstyle": "->", "color": "#f4a261", "lw": 1.6})
            ax.text(q[0], q[1] + 0.15, r.object_id, fontsize=7, color="#b5651d", ha="center")
    return ax


def q_values(runner, state) -> dict[str, float]:
    """The planner's Q value of every valid action (DSG-CQL; empty for planners without one)."""
    planner = runner.planner()
    return dict(planner.q_values(state)) if isinstance(planner, QValuePlanner) else {}


def dsg_frame(state) -> pd.DataFrame:
    """The DSG's source nodes: object, flags and the two distances a pick-place costs
    (agent -> source, source -> goal, metres), plus whether it is a valid action now."""
    g = build_dsg(state)
    flags = g.x[1: g.n + 1, 5:10]
    rows = [{"object": oid, "unseen": bool(f[0]), "blocked": bool(f[1]), "buffer": bool(f[2]), "occupies_goal": bool(f[4]),
                 "agent_to_source_m": round(float(g.d_agent[k]) * LENGTH_SCALE_M, 2),
                 "source_to_goal_m": round(float(g.carry[k]) * LENGTH_SCALE_M, 2), "valid": bool(g.valid[k])}
            for k, (oid, f) in enumerate(zip(g.object_ids, flags))]
    return pd.DataFrame(rows)


def draw_dsg(state, ax=None, chosen: str | None = None, q: dict[str, float] | None = None,
             spec: EpisodeSpec | None = None, goal_edges: bool = True):
    """The directed state graph of ``state`` drawn at its nodes' positions.

    Agent (navy) -> every source node (dotted); source (circle, hollow when unseen: the predicted
    receptacle) -> its own goal (square; orange when a buffer) with the carry distance; goal ->
    every other source (faint). ``chosen``: the object the planner picked (highlighted);
    ``q``: Q values printed next to the source nodes. With ``spec`` the apartment is drawn below.
    """
    g = build_dsg(state)
    objs = {o.object_id: o for o in state.objects}
    if spec is not None:
        ax = viz.draw_topdown(spec, ax=ax, label_receptacles=False, objects=False)
    elif ax is None:
        _, ax = plt.subplots(figsize=(8, 6))
    a = np.asarray(state.agent_position, dtype=float)
    src = {oid: np.asarray(objs[oid].source_position, dtype=float) for oid in g.object_ids}
    dst = {oid: np.asarray(objs[oid].goal_position, dtype=float) for oid in g.object_ids}
    if goal_edges:
        for i in g.object_ids:
            for j in g.object_ids:
                if i != j:
                    ax.plot([dst[i][0], src[j][0]], [dst[i][1], src[j][1]], color="#999999", lw=0.4, alpha=0.25)
    stacked: dict[tuple[float, float], int] = {}
    for k, oid in enumerate(g.object_ids):
        o = objs[oid]
        s, d = src[oid], dst[oid]
        ax.plot([a[0], s[0]], [a[1], s[1]], color="#1d3557", lw=0.7, ls=":", alpha=0.6)
        color = "#f4a261" if o.buffer else ("#d00000" if o.blocked else "#2a9d8f")
        ax.annotate("", xy=(d[0], d[1]), xytext=(s[0], s[1]),
                    arrowprops={"arrowstyle": "-|>", "color": color, "lw": 2.2 if oid == chosen else 1.2})
        m = (s + d) / 2
        ax.text(m[0], m[1], f"{float(g.carry[k]) * LENGTH_SCALE_M:.1f}", fontsize=6, color=color)
        ax.plot(s[0], s[1], marker="o", ms=8, mec=color, mew=1.5, mfc="white" if o.unseen else color)
        ax.plot(d[0], d[1], marker="s", ms=6, color=color)
        label = oid + (f"  Q={q[oid]:.2f}" if q and oid in q else "") + (" ?" if o.unseen else "")
        key = (round(float(s[0]), 1), round(float(s[1]), 1))  # unseen objects share a predicted receptacle
        stacked[key] = stacked.get(key, -1) + 1
        ax.text(s[0] + 0.08, s[1] + 0.08 + 0.22 * stacked[key], label, fontsize=6.5,
                weight="bold" if oid == chosen else "normal")
        if oid == chosen:
            ax.plot(s[0], s[1], marker="o", ms=16, mfc="none", mec="#e63946", mew=2)
    ax.plot(a[0], a[1], marker="^", ms=11, color="#1d3557")
    ax.set_aspect("equal")
    ax.set_title(f"directed state graph: {g.n} objects, {2 * g.n + 1} nodes, {g.n * (g.n + 1)} edges"
                 + (f"; chosen: {chosen}" if chosen else ""), fontsize=9)
    return ax


# ------------------------------------------------------------------------ executed steps
def steps_frame(steps: Iterable) -> pd.DataFrame:
    """One row per executed :class:`~mopor_maniskill.eval.runner.StepRecord`."""
    rows = [{"step": s.index + 1, "kind": s.kind, "object": s.object_id, "target": s.target, "success": s.success,
                 "metres": round(s.traversal_m, 2), "found": ", ".join(s.found), "searched_empty": ", ".join(s.searched_empty),
                 "reason": s.reason}
            for s in steps]
    return pd.DataFrame(rows, columns=["step", "kind", "object", "target", "success", "metres", "found",
                                       "searched_empty", "reason"])


def draw_step(spec: EpisodeSpec, step, ax=None):
    """One executed step: its path on the map (colour by kind), start and end marked."""
    ax = viz.draw_steps(spec, [step], ax=ax, numbers=False,
                        title=f"step {step.index + 1}: {step.kind} {step.object_id} -> {step.target} "
                              f"({step.traversal_m:.1f} m{', found ' + ', '.join(step.found) if step.found else ''}"
                              f"{'' if step.success else ', FAILED'})")
    path = np.asarray(step.path, dtype=float).reshape(-1, 2)
    if len(path):
        ax.plot(*path[0], marker="o", ms=7, color="#1d3557")
        ax.plot(*path[-1], marker="X", ms=9, color=viz.STEP_COLORS.get(step.kind, "#6d597a"))
    return ax
