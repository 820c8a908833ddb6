"""Wall segments of a layout, with doorway openings cut out (pure geometry)."""

from __future__ import annotations

from dataclasses import dataclass

from .episode import Layout

__all__ = ["WallSegment", "wall_segments"]


@dataclass(frozen=True)
class WallSegment:
    """A straight wall piece along ``axis`` at ``coord`` from ``lo`` to ``hi`` (centre line)."""

    axis: str  # "x": runs along x at y = coord; "y": runs along y at x = coord
    coord: float
    lo: float
    hi: float


def _merge(intervals):
    out = []
    for lo, hi in sorted(intervals):
        if out and lo <= out[-1][1] + 1e-9:
            out[-1][1] = max(out[-1][1], hi)
        else:
            out.append([lo, hi])
    return out


def _subtract(intervals, holes):
    out = []
    for lo, hi in intervals:
        pieces = [(lo, hi)]
        for hlo, hhi in holes:
            nxt = []
            for a, b in pieces:
                if hhi <= a or hlo >= b:
                    nxt.append((a, b))
                    continue
                if hlo > a:
                    nxt.append((a, hlo))
                if hhi < b:
                    nxt.append((hhi, b))
            pieces = nxt
        out.extend(p for p in pieces if p[1] - p[0] > 1e-3)
    return out


def wall_segments(layout: Layout) -> list[WallSegment]:
    """All wall pieces: room outlines merged where rooms share walls, doorways removed."""
    lines: dict[tuple[str, float], list[tuple[float, float]]] = {}
    for r in layout.rooms:
        lines.setdefault(("x", round(r.y0, 6)), []).append((r.x0, r.x1))
        lines.setdefault(("x", round(r.y1, 6)), []).append((r.x0, r.x1))
        lines.setdefault(("y", round(r.x0, 6)), []).append((r.y0, r.y1))
        lines.setdefault(("y", round(r.x1, 6)), []).append((r.y0, r.y1))
    segs = []
    t = layout.wall_thickness / 2
    for (axis, coord), ivs in sorted(lines.items()):
        holes = []
        for d in layout.doorways:
            if d.axis == axis and abs((d.y if axis == "x" else d.x) - coord) < 1e-6:
                c = d.x if axis == "x" else d.y
                holes.append((c - d.width / 2, c + d.width / 2))
        # extend each run by half a thickness so corners close
        merged = [(lo - t, hi + t) for lo, hi in _merge(ivs)]
        for lo, hi in _subtract(merged, holes):
            segs.append(WallSegment(axis, coord, lo, hi))
    return segs
