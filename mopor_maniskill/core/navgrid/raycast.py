"""Line of sight on a blocked grid: which cells a closed segment touches, and whether it
touches only free ones (the plain reference test and the coarse-grid accelerated one)."""

from __future__ import annotations

import math

import numpy as np

from .errors import NavGridError

__all__ = ["LineOfSight", "point_clear", "segment_cells", "segments_clear"]

_EPS = 1e-9          # cell units; makes segment tests closed (touching a corner counts)
_LOS_BATCH = 1 << 21  # columns per vectorised line-of-sight batch (memory bound)
_RECT_PAIRS_AT_ONCE = 1 << 14  # segment-rectangle pairs tested in one go by LineOfSight._hits_rects
_PLAIN_WALK_UP_TO = 128  # LineOfSight.clear walks this many segments or fewer cell by cell (segments_clear)


def segment_cells(a_rc, b_rc) -> np.ndarray:
    """Every cell ``(row, col)`` that the closed segment between two grid points touches
    (integers are cell centres). Used to check a path cell by cell."""
    a = np.asarray(a_rc, dtype=float).reshape(1, 2)
    b = np.asarray(b_rc, dtype=float).reshape(1, 2)
    rows, cols, _ = _touched(a, b)
    cells = np.unique(np.stack([rows, cols], axis=1), axis=0)
    return cells


def _walk(a: np.ndarray, b: np.ndarray):
    """Walk segments a[k] -> b[k] (fractional row/col, integers = cell centres) along their
    major axis one column at a time. With |slope| <= 1 the closed segment meets at most three
    rows in a column. Yields, per group (shallow, then steep): the segment indices ``sel``,
    ``steep``, and per sample its segment position ``idx`` into ``sel``, its major-axis column
    ``c`` and the minor-axis row range ``r0 <= r <= r1``. Samples of one segment are
    contiguous."""
    d = b - a
    steep_all = np.abs(d[:, 0]) > np.abs(d[:, 1])
    for steep in (False, True):
        sel = np.flatnonzero(steep_all == steep)
        if len(sel) == 0:
            continue
        ui, vi = (0, 1) if steep else (1, 0)
        ua, va, ub, vb = a[sel, ui], a[sel, vi], b[sel, ui], b[sel, vi]
        swap = ub < ua
        ua, ub = np.where(swap, ub, ua), np.where(swap, ua, ub)
        va, vb = np.where(swap, vb, va), np.where(swap, va, vb)
        du = ub - ua
        slope = np.divide(vb - va, du, out=np.zeros_like(du), where=du > 0)
        u0 = np.ceil(ua - 0.5 - _EPS).astype(np.int64)
        u1 = np.floor(ub + 0.5 + _EPS).astype(np.int64)
        n = u1 - u0 + 1
        idx = np.repeat(np.arange(len(sel)), n)
        start = np.cumsum(n) - n
        c = np.arange(idx.size) - (start - u0)[idx]
        ua_i = ua[idx]
        lo = np.maximum(c - 0.5, ua_i)
        hi = np.minimum(c + 0.5, ub[idx])
        base = va - ua * slope          # v = base + u * slope
        s_i, b_i = slope[idx], base[idx]
        vlo = b_i + lo * s_i
        vhi = b_i + hi * s_i
        vmin = np.minimum(vlo, vhi)
        vmax = np.maximum(vlo, vhi)
        r0 = np.ceil(vmin - 0.5 - _EPS).astype(np.int64)
        r1 = np.floor(vmax + 0.5 + _EPS).astype(np.int64)
        yield sel, steep, idx, start, c, r0, r1


def _touched(a: np.ndarray, b: np.ndarray):
    """Cells touched by closed segments a[k] -> b[k]: (rows, cols, segment index), repeats
    allowed. The reference form of :func:`_walk` (used by :func:`segment_cells`)."""
    rows_out, cols_out, seg_out = [], [], []
    for sel, steep, idx, _, c, r0, r1 in _walk(a, b):
        for k in range(3):
            m = r0 + k <= r1
            rr, cc = (r0 + k)[m], c[m]
            if steep:
                rr, cc = cc, rr
            rows_out.append(rr)
            cols_out.append(cc)
            seg_out.append(sel[idx[m]])
    if not rows_out:
        z = np.zeros(0, dtype=np.int64)
        return z, z, z
    return np.concatenate(rows_out), np.concatenate(cols_out), np.concatenate(seg_out)


class _PaddedGrid:
    """A small-integer grid and its transpose, padded by ``pad`` cells of ``fill`` so that
    samples just outside the grid read ``fill`` (clipped further out)."""

    PAD = 2

    def __init__(self, values: np.ndarray, fill):
        p = self.PAD
        g = np.pad(values, p, constant_values=fill)
        self.g = (g, np.ascontiguousarray(g.T))
        self.shape = values.shape

    def sample(self, steep: bool, c, r0, r1):
        """Max over the (<= 3) cells of each sample; rows beyond ``r1`` read as 0."""
        p = self.PAD
        g = self.g[1 if steep else 0]
        hv, hu = g.shape
        cc = np.clip(c + p, 0, hu - 1)
        out = g[np.clip(r0 + p, 0, hv - 1), cc]
        for k in (1, 2):
            m = r0 + k <= r1
            if m.any():
                v = g[np.clip(r0 + k + p, 0, hv - 1), cc]
                out = np.maximum(out, np.where(m, v, 0))
        return out


def _batches(a: np.ndarray, b: np.ndarray, scale: float = 1.0):
    """Slices of the segment list whose walks stay under ``_LOS_BATCH`` columns each."""
    cum = np.cumsum(np.abs(b - a).max(axis=1) / scale + 3)
    begin = 0
    while begin < len(a):
        base = cum[begin - 1] if begin else 0.0
        end = max(int(np.searchsorted(cum, base + _LOS_BATCH, side="right")), begin + 1)
        yield slice(begin, end)
        begin = end


def segments_clear(blocked: np.ndarray, a_rc, b_rc) -> np.ndarray:
    """For each segment a[k] -> b[k] (fractional row/col, integers = cell centres), whether
    every cell it touches (closed: passing a cell's corner counts) is inside the grid and not
    ``blocked``. The plain reference test; :class:`Geodesics` uses a faster equivalent."""
    a = np.asarray(a_rc, dtype=float).reshape(-1, 2)
    b = np.asarray(b_rc, dtype=float).reshape(-1, 2)
    if len(a) != len(b):
        raise NavGridError(f"segments_clear got {len(a)} start points and {len(b)} end points")
    out = np.ones(len(a), dtype=bool)
    for sl in _batches(a, b):
        out[sl] = _clear_batch(blocked, a[sl], b[sl])
    return out


def point_clear(blocked: np.ndarray, rc) -> bool:
    """Whether the cells a grid point ``(row, col)`` touches (its own, and those whose border it
    lies on) are all inside the grid and free: :func:`segments_clear` of the zero-length
    segment from the point to itself, without the walk."""
    r, c = float(rc[0]), float(rc[1])
    r0, r1 = math.ceil(r - 0.5 - _EPS), math.floor(r + 0.5 + _EPS)
    c0, c1 = math.ceil(c - 0.5 - _EPS), math.floor(c + 0.5 + _EPS)
    h, w = blocked.shape
    if r0 < 0 or c0 < 0 or r1 >= h or c1 >= w:
        return False
    return not blocked[r0:r1 + 1, c0:c1 + 1].any()


def _clear_batch(blocked, a, b):
    h, w = blocked.shape
    rows, cols, seg = _touched(a, b)
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    hit = ~inside
    hit[inside] = blocked[rows[inside], cols[inside]]
    bad = np.zeros(len(a), dtype=bool)
    bad[seg[hit]] = True
    return ~bad


class LineOfSight:
    """Exact segment tests against a blocked grid, sped up by a coarse grid of ``factor`` x
    ``factor`` blocks: a segment touching a fully blocked block is blocked, blocks that are
    fully free need no look, and only the part of a segment inside a mixed block is checked
    cell by cell (the segment clipped to that block). Same answers as :func:`segments_clear`,
    which a batch of few segments left by the rectangle test gets (less set-up than the blocks)."""

    CLEAN, MIXED, SOLID = 0, 1, 2

    def __init__(self, blocked: np.ndarray, factor: int = 4):
        self.f = int(factor)
        self.blocked = np.asarray(blocked, dtype=bool)
        h, w = blocked.shape
        H, W = -(-h // self.f), -(-w // self.f)
        P = np.ones((H * self.f, W * self.f), dtype=bool)   # outside the grid counts as blocked
        P[:h, :w] = blocked
        n = P.reshape(H, self.f, W, self.f).sum(axis=(1, 3))
        cls = np.full((H, W), self.MIXED, dtype=np.int8)
        cls[n == 0] = self.CLEAN
        cls[n == self.f * self.f] = self.SOLID
        self.coarse = _PaddedGrid(cls, self.SOLID)
        self.fine = _PaddedGrid(blocked.astype(np.int8), 1)
        self.rects = self._solid_rects(cls == self.SOLID)

    def _solid_rects(self, solid: np.ndarray, min_cells: int = 3) -> np.ndarray:
        """Cover the solid blocks greedily with rectangles; keep those at least ``min_cells``
        long (walls, big furniture) as closed boxes in fine (row, col) coordinates:
        (M, 4) = row_lo, row_hi, col_lo, col_hi."""
        f = self.f
        todo = solid.copy()
        H, W = todo.shape
        out = []
        for i, j in np.argwhere(todo):
            if not todo[i, j]:
                continue
            j1 = j
            while j1 + 1 < W and todo[i, j1 + 1]:
                j1 += 1
            i1 = i
            while i1 + 1 < H and todo[i1 + 1, j:j1 + 1].all():
                i1 += 1
            todo[i:i1 + 1, j:j1 + 1] = False
            if max(i1 - i, j1 - j) + 1 >= min_cells:
                out.append((i * f - 0.5, (i1 + 1) * f - 0.5, j * f - 0.5, (j1 + 1) * f - 0.5))
        R = np.array(out, dtype=float).reshape(-1, 4)
        area = (R[:, 1] - R[:, 0]) * (R[:, 3] - R[:, 2])
        return R[np.argsort(-area, kind="stable")]

    def _hits_rects(self, a, b) -> np.ndarray:
        """Segments that touch one of the solid rectangles (so are blocked). Separating-axis
        test (x, y and the segment's normal); biggest rectangles first, each one tested only
        against segments not rejected yet."""
        hit = np.zeros(len(a), dtype=bool)
        if len(self.rects) == 0 or len(a) == 0:
            return hit
        ymin, ymax = np.minimum(a[:, 0], b[:, 0]), np.maximum(a[:, 0], b[:, 0])
        xmin, xmax = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
        dy, dx = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
        ady, adx = np.abs(dy), np.abs(dx)
        if len(a) * len(self.rects) <= _RECT_PAIRS_AT_ONCE:
            # few segments (a path's or a distance query's own segment): every rectangle at
            # once, the same tests on the same numbers as the loop below
            R = self.rects
            cy, cx, hy, hx = (R[:, 0] + R[:, 1]) / 2, (R[:, 2] + R[:, 3]) / 2, (R[:, 1] - R[:, 0]) / 2, \
                (R[:, 3] - R[:, 2]) / 2
            near = (ymin[None, :] <= R[:, 1, None]) & (ymax[None, :] >= R[:, 0, None]) \
                & (xmin[None, :] <= R[:, 3, None]) & (xmax[None, :] >= R[:, 2, None])
            ri, si = np.nonzero(near)
            cross = np.abs(dx[si] * (cy[ri] - a[si, 0]) - dy[si] * (cx[ri] - a[si, 1]))
            hit[si[cross <= hy[ri] * adx[si] + hx[ri] * ady[si] + 1e-9]] = True
            return hit
        live = np.arange(len(a))
        for r0, r1, c0, c1 in self.rects:
            cy, cx, hy, hx = (r0 + r1) / 2, (c0 + c1) / 2, (r1 - r0) / 2, (c1 - c0) / 2
            L = live
            h = (ymin[L] <= r1) & (ymax[L] >= r0) & (xmin[L] <= c1) & (xmax[L] >= c0)
            L = L[h]
            cross = np.abs(dx[L] * (cy - a[L, 0]) - dy[L] * (cx - a[L, 1]))
            L = L[cross <= hy * adx[L] + hx * ady[L] + 1e-9]
            if len(L):
                hit[L] = True
                live = live[~hit[live]]
                if len(live) == 0:
                    break
        return hit

    def _clear_walk(self, a, b) -> np.ndarray:
        out = np.ones(len(a), dtype=bool)
        for sl in _batches(a, b, self.f):
            out[sl] = self._clear(a[sl], b[sl])
        return out

    def clear(self, a_rc, b_rc) -> np.ndarray:
        """For each segment a[k] -> b[k], whether it touches only free cells."""
        a = np.asarray(a_rc, dtype=float).reshape(-1, 2)
        b = np.asarray(b_rc, dtype=float).reshape(-1, 2)
        out = ~self._hits_rects(a, b)
        live = np.flatnonzero(out)
        if len(live) <= _PLAIN_WALK_UP_TO:  # few segments: the plain walk costs less set-up
            out[live] = segments_clear(self.blocked, a[live], b[live])
        else:
            out[live] = self._clear_walk(a[live], b[live])
        return out

    def _clear(self, a, b):
        f = self.f
        off = (f - 1) / 2
        bad = np.zeros(len(a), dtype=bool)
        pieces = []
        for sel, steep, idx, start, c, r0, r1 in _walk((a - off) / f, (b - off) / f):
            cls = self.coarse.sample(steep, c, r0, r1)
            bad[sel[np.maximum.reduceat(cls, start) == self.SOLID]] = True
            # the mixed blocks of segments not yet known to be blocked
            live = ~bad[sel[idx]]
            for k in range(3):
                rr = r0 + k
                m = live & (rr <= r1)
                mi = np.flatnonzero(m)
                v = self.coarse.sample(steep, c[mi], rr[mi], rr[mi])
                mi = mi[v == self.MIXED]
                row, col = (c[mi], rr[mi]) if steep else (rr[mi], c[mi])
                pieces.append((sel[idx[mi]], row, col))
        seg = np.concatenate([p[0] for p in pieces]) if pieces else np.zeros(0, np.int64)
        if len(seg) == 0:
            return ~bad
        rows = np.concatenate([p[1] for p in pieces])
        cols = np.concatenate([p[2] for p in pieces])
        # clip each segment to its mixed block (Liang-Barsky), then walk the piece cell by cell
        pa = a[seg]
        d = b[seg] - pa
        lo = np.stack([rows * f - 0.5, cols * f - 0.5], axis=1) - 1e-7
        hi = lo + f + 2e-7
        t0 = np.zeros(len(seg))
        t1 = np.ones(len(seg))
        for ax in (0, 1):
            dd = d[:, ax]
            nz = dd != 0
            inv = 1.0 / np.where(nz, dd, 1.0)
            ta = np.where(nz, (lo[:, ax] - pa[:, ax]) * inv, -np.inf)
            tb = np.where(nz, (hi[:, ax] - pa[:, ax]) * inv, np.inf)
            t0 = np.maximum(t0, np.minimum(ta, tb))
            t1 = np.minimum(t1, np.maximum(ta, tb))
            outside = ~nz & ((pa[:, ax] < lo[:, ax]) | (pa[:, ax] > hi[:, ax]))
            t1 = np.where(outside, -1.0, t1)
        keep = t1 >= t0
        seg, pa, d, t0, t1 = seg[keep], pa[keep], d[keep], t0[keep], t1[keep]
        pa, pb = pa + t0[:, None] * d, pa + t1[:, None] * d
        for sel, steep, idx, start, c, r0, r1 in _walk(pa, pb):
            hit = np.maximum.reduceat(self.fine.sample(steep, c, r0, r1), start)
            bad[seg[sel[hit > 0]]] = True
        return ~bad
