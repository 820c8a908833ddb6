"""Top-down drawings of an episode (matplotlib): rooms, doorways, receptacles, objects, paths.

Used by ``mopor demo``, the evaluation pictures and the notebooks, so that no notebook carries
plotting logic of its own.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Literal

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import Polygon, Rectangle

from .core.episode import EpisodeSpec

ROOM_COLORS = {
    "living_room": "#f3e6cf", "kitchen": "#e6eef2", "bedroom": "#efe0e6", "bathroom": "#dcecf5",
    "dining_room": "#f0ead9", "office": "#e4e4ee", "hallway": "#ececec", "laundry_room": "#e9f0e9",
    "kids_room": "#f5ecd7", "storage_room": "#e8e8e8",
}

__all__ = ["draw_topdown", "save_topdown"]


def _footprint(rec) -> list[tuple[float, float]]:
    w, d = rec.size[0] / 2, rec.size[1] / 2
    return [rec.pose.transform(x, y) for x, y in ((-w, -d), (w, -d), (w, d), (-w, d))]


def draw_topdown(spec: EpisodeSpec, ax=None, phase: Literal["goal", "current", "both"] = "current",
                 label_receptacles: bool = True, paths: Iterable[Sequence[Sequence[float]]] = (),
                 buffers: Iterable[Sequence[float]] = (), title: str | None = None):
    """Draw the apartment of ``spec``; returns the matplotlib Axes."""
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
    for o in spec.objects:
        g, c = o.goal.position, o.current.position
        if phase in ("goal", "both"):
            ax.plot(g[0], g[1], marker="*", color="#2a9d3a", ms=7)
        if phase in ("current", "both"):
            ax.plot(c[0], c[1], marker=marker[o.observability], color="#d1495b" if o.misplaced else "#555555", ms=5)
        if phase == "both" and o.misplaced:
            ax.annotate("", xy=(g[0], g[1]), xytext=(c[0], c[1]),
                        arrowprops=dict(arrowstyle="->", color="#d1495b", lw=0.7, alpha=0.7))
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
    ax.set_title(title or f"{spec.episode_id}: {phase} state  (o visible, s P.O., D F.O., * goal)", fontsize=9)
    return ax


def save_topdown(spec: EpisodeSpec, path, **kwargs) -> str:
    """Draw and save a top-down picture; returns the path."""
    ax = draw_topdown(spec, **kwargs)
    ax.figure.tight_layout()
    ax.figure.savefig(path, dpi=130)
    plt.close(ax.figure)
    return str(path)
