"""Rasterising world shapes (axis-aligned rectangles, convex polygons) onto a grid frame."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["Raster"]


class Raster:
    """Rasterises world shapes onto a grid frame (cells as squares)."""

    def __init__(self, origin, res, shape):
        self.ox, self.oy = origin
        self.res = res
        self.h, self.w = shape

    def _span(self, a0, a1, o, n, touch):
        """Cell index range [i0, i1) along one axis: cells overlapping (a0, a1) when ``touch``,
        else cells whose centre lies in [a0, a1]."""
        if touch:
            i0 = math.floor((a0 - o) / self.res + 1e-9)
            i1 = math.ceil((a1 - o) / self.res - 1e-9)
        else:
            i0 = math.ceil((a0 - o) / self.res - 0.5 - 1e-9)
            i1 = math.floor((a1 - o) / self.res - 0.5 + 1e-9) + 1
        return max(i0, 0), min(i1, n)

    def fill_rect(self, grid, x0, y0, x1, y1, *, touch: bool, value: bool = True):
        j0, j1 = self._span(x0, x1, self.ox, self.w, touch)
        i0, i1 = self._span(y0, y1, self.oy, self.h, touch)
        if j1 > j0 and i1 > i0:
            grid[i0:i1, j0:j1] = value

    def fill_polygon(self, grid, corners: np.ndarray):
        """Mark cells whose square overlaps the convex polygon (separating-axis test)."""
        xs, ys = corners[:, 0], corners[:, 1]
        j0, j1 = self._span(xs.min(), xs.max(), self.ox, self.w, touch=True)
        i0, i1 = self._span(ys.min(), ys.max(), self.oy, self.h, touch=True)
        if j1 <= j0 or i1 <= i0:
            return
        cx = self.ox + (np.arange(j0, j1) + 0.5) * self.res
        cy = self.oy + (np.arange(i0, i1) + 0.5) * self.res
        X, Y = np.meshgrid(cx, cy)
        hit = np.ones(X.shape, dtype=bool)
        half = self.res / 2
        n = len(corners)
        for k in range(n):
            e = corners[(k + 1) % n] - corners[k]
            nrm = np.array([e[1], -e[0]]) / max(np.hypot(*e), 1e-12)   # outward for CCW
            proj_poly = corners @ nrm
            proj_cell = X * nrm[0] + Y * nrm[1]
            reach = half * (abs(nrm[0]) + abs(nrm[1]))
            hit &= (proj_cell - reach < proj_poly.max() - 1e-12) & \
                   (proj_cell + reach > proj_poly.min() + 1e-12)
        grid[i0:i1, j0:j1] |= hit

