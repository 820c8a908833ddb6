"""Top-down drawings of an episode (matplotlib): rooms, doorways, receptacles, objects, paths.

Used by ``mopor demo``, the evaluation pictures and the notebooks, so that no notebook carries
plotting logic of its own.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Iterable, Sequence
from typing import Literal

import matplotlib
import numpy as np

if "MPLBACKEND" not in os.environ and "ipykernel" not in sys.modules:
    matplotlib.use("Agg")  # headless by default; a Jupyter kernel keeps its inline backend
import matplotlib.pyplot as plt
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon, Rectangle

from .core.episode import EpisodeSpec

ROOM_COLORS = {
    "living_room": "#f3e6cf", "kitchen": "#e6eef2", "bedroom": "#efe0e6", "bathroom": "#dcecf5",
    "dining_room": "#f0ead9", "office": "#e4e4ee", "hallway": "#ececec", "laundry_room": "#e9f0e9",
    "kids_room": "#f5ecd7", "storage_room": "#e8e8e8",
}

__all__ = ["STEP_COLORS", "color_segmentation", "colorize_depth", "draw_steps", "draw_topdown", "save_steps",
           "save_topdown"]

STEP_COLORS = {"pick-place": "#2a9d8f", "buffer": "#f4a261", "search": "#457b9d"}
"""Path colour of each kind of high-level step (:class:`~mopor_maniskill.eval.runner.StepRecord` ``kind``)."""


def _footprint(rec) -> list[tuple[float, float]]:
    w, d = rec.size[0] / 2, rec.size[1] / 2
    return [rec.pose.transform(x, y) for x, y in ((-w, -d), (w, -d), (w, d), (-w, d))]


def draw_topdown(spec: EpisodeSpec, ax=None, phase: Literal["goal", "current", "both"] = "current",
                 label_receptacles: bool = True, paths: Iterable[Sequence[Sequence[float]]] = (),
                 buffers: Iterable[Sequence[float]] = (), title: str | None = None, objects: bool = True):
    """Draw the apartment of ``spec``; returns the matplotlib Axes. ``objects=False`` draws
    rooms, doorways and furniture only."""
    if ax is None:
        x0, y0, x1, y1 = spec.layout.bounds
        _, ax = plt.subplots(figsize=(max(6, (x1 - x0) * 0.9), max(5, (y1 - y0) * 0.9)))
    for room in spec.layout.rooms:
        ax.add_patch(Rectangle((room.x0, room.y0), room.x1 - room.x0, room.y1 - room.y0,
                               facecolor=ROOM_COLORS.get(room.type, "#eeeeee"), edgecolor="#444444", lw=2))
        ax.text(room.x0 + 0.15, room.y1 - 0.25, room.id.replace("_", " "), fontsize=9, weight="bold", va="top")
    for d in spec.layout.doorways:
        if d.axis == "x":
            ax.plot([d.x - d.width / 2, d.x + d.width / 2], [d.y, d.y], color="white", lw=4)
        else:
            ax.plot([d.x, d.x], [d.y - d.width / 2, d.y + d.width / 2], color="white", lw=4)
    for rec in spec.receptacles:
        ax.add_patch(Polygon(_footprint(rec), closed=True, facecolor="#b9a38a" if not rec.articulated else "#8fb3c9",
                             edgecolor="#555555", lw=1))
        fx, fy = rec.pose.transform(0, -rec.size[1] / 2)
        ax.plot([rec.pose.x, fx], [rec.pose.y, fy], color="#555555", lw=0.8)
        if label_receptacles:
            ax.text(rec.pose.x, rec.pose.y, rec.category.replace("_", " "), fontsize=6, ha="center", va="center")
    marker = {"visible": "o", "po": "s", "fo": "D"}
    for o in spec.objects if objects else ():
        g, c = o.goal.position, o.current.position
        if phase in ("goal", "both"):
            ax.plot(g[0], g[1], marker="*", color="#2a9d3a", ms=7)
        if phase in ("current", "both"):
            ax.plot(c[0], c[1], marker=marker[o.observability], color="#d1495b" if o.misplaced else "#555555", ms=5)
        if phase == "both" and o.misplaced:
            ax.annotate("", xy=(g[0], g[1]), xytext=(c[0], c[1]),
                        arrowprops={"arrowstyle": "->", "color": "#d1495b", "lw": 0.7, "alpha": 0.7})
    s = spec.agent_start
    ax.plot(s.x, s.y, marker="o", color="#1d3557", ms=9)
    ax.arrow(s.x, s.y, 0.5 * math.cos(s.yaw), 0.5 * math.sin(s.yaw), width=0.04, color="#1d3557")
    for path in paths:
        xs = [p[0] for p in path]
        ys = [p[1] for p in path]
        ax.plot(xs, ys, color="#e76f51", lw=1.5, alpha=0.9)
    for b in buffers:
        ax.plot(b[0], b[1], marker="X", color="#f4a261", ms=9)
    ax.set_aspect("equal")
    x0, y0, x1, y1 = spec.layout.bounds
    ax.set_xlim(x0 - 0.3, x1 + 0.3)
    ax.set_ylim(y0 - 0.3, y1 + 0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    what = "goal and current state" if phase == "both" else f"{phase} state"
    ax.set_title(title or f"{spec.episode_id}: {what}  (o visible, s P.O., D F.O., * goal)", fontsize=9)
    return ax


def save_topdown(spec: EpisodeSpec, path, **kwargs) -> str:
    """Draw and save a top-down picture; returns the path."""
    ax = draw_topdown(spec, **kwargs)
    ax.figure.tight_layout()
    ax.figure.savefig(path, dpi=130)
    plt.close(ax.figure)
    return str(path)


def draw_steps(spec: EpisodeSpec, steps: Sequence, ax=None, title: str | None = None, numbers: bool = True):
    """The agent's path over the map, one colour per kind of step (pick-place, buffer move,
    search), each step numbered where it ends; objects' start (red) and goal (green star) as in
    :func:`draw_topdown` ``phase="both"``. ``steps``: objects with ``.path`` (xy waypoints) and
    ``.kind`` (e.g. :class:`~mopor_maniskill.eval.runner.StepRecord`)."""
    ax = draw_topdown(spec, ax=ax, phase="both", label_receptacles=False,
                      title=title or f"{spec.episode_id}: the agent's path ({len(steps)} steps)")
    for k, st in enumerate(steps):
        path = np.asarray(st.path, dtype=float).reshape(-1, 2)
        if len(path) == 0:
            continue
        color = STEP_COLORS.get(st.kind, "#6d597a")
        ax.plot(path[:, 0], path[:, 1], color=color, lw=1.6, alpha=0.9)
        if numbers:
            ax.text(path[-1, 0], path[-1, 1], str(getattr(st, "index", k) + 1), fontsize=7, color="white",
                    ha="center", va="center", bbox={"boxstyle": "circle,pad=0.15", "fc": color, "ec": "none"})
    handles = [Line2D([], [], color=c, lw=2, label=k) for k, c in STEP_COLORS.items()]
    handles += [Line2D([], [], color="#d1495b", marker="o", ls="", label="object start"),
                Line2D([], [], color="#2a9d3a", marker="*", ls="", label="object goal")]
    ax.legend(handles=handles, loc="upper right", fontsize=7, framealpha=0.85)
    return ax


def save_steps(spec: EpisodeSpec, steps: Sequence, path, **kwargs) -> str:
    """Draw :func:`draw_steps` and save it; returns the path."""
    ax = draw_steps(spec, steps, **kwargs)
    ax.figure.tight_layout()
    ax.figure.savefig(path, dpi=130)
    plt.close(ax.figure)
    return str(path)


def colorize_depth(depth_m: np.ndarray) -> np.ndarray:
    """(H, W) depth in metres -> (H, W, 3) uint8 viridis image (0 = no return, scaled to the 99th
    percentile)."""
    d = np.asarray(depth_m, dtype=np.float32)
    valid = d > 0
    top = float(np.percentile(d[valid], 99)) if valid.any() else 1.0
    rgb = matplotlib.colormaps["viridis"](np.clip(d / max(top, 1e-6), 0, 1))[..., :3]
    return (rgb * 255).astype(np.uint8)


def color_segmentation(seg: np.ndarray, seed: int = 0) -> np.ndarray:
    """(H, W) integer segmentation ids -> (H, W, 3) uint8, one fixed random colour per id (0 black)."""
    seg = np.asarray(seg).astype(np.int64)
    rng = np.random.default_rng(seed)
    lut = rng.integers(40, 255, size=(int(seg.max(initial=0)) + 1, 3), dtype=np.uint8)
    lut[0] = 0
    return lut[seg]
