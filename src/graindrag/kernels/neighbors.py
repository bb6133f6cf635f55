"""Cell list, spatial re-sort and half Verlet list (each pair stored once, j > i).

At each rebuild the grains are re-sorted by cell (row-major), so neighbours in space are
neighbours in memory; then a half list with skin is built in parallel over fixed chunks of
grains, as a flat list of pairs (i, j) per chunk (no write races: a chunk writes only its
own region). The force loop runs over that flat list: one loop over all pairs has no
per-row loop exits to mispredict and can be split into SIMD-friendly blocks. The list
reports overflow of its capacity instead of truncating; the caller grows it and rebuilds.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .layout import G_R, G_X, G_Y, I_DISP0, I_X, I_XREF, I_Y, I_YREF, N_G, S_INTRUDER_REBUILDS


@nb.njit(cache=True)
def chunk_bounds(n: int, nchunk: int) -> np.ndarray:
    """Split range(n) into ``nchunk`` contiguous, nearly equal chunks (static schedule)."""
    bounds = np.empty(nchunk + 1, dtype=np.int64)
    for c in range(nchunk + 1):
        bounds[c] = (n * c) // nchunk
    return bounds


@nb.njit(cache=True)
def cell_grid(gr: np.ndarray, n: int, cell_min: float):
    """Bounding box of the grains and a grid of square-ish cells no smaller than ``cell_min``."""
    x = gr[:, G_X]
    y = gr[:, G_Y]
    xmin = x[0]
    xmax = x[0]
    ymin = y[0]
    ymax = y[0]
    for i in range(1, n):
        xi = x[i]
        yi = y[i]
        if xi < xmin:
            xmin = xi
        if xi > xmax:
            xmax = xi
        if yi < ymin:
            ymin = yi
        if yi > ymax:
            ymax = yi
    nx = max(1, int((xmax - xmin) / cell_min))
    ny = max(1, int((ymax - ymin) / cell_min))
    csx = max((xmax - xmin) / nx, cell_min)
    csy = max((ymax - ymin) / ny, cell_min)
    return xmin, ymin, csx, csy, nx, ny


@nb.njit(cache=True, inline="always")
def cell_of(xi: float, yi: float, x0: float, y0: float, csx: float, csy: float, nx: int, ny: int):
    """Cell coordinates of a point, clamped to the grid."""
    cx = int((xi - x0) / csx)
    cy = int((yi - y0) / csy)
    if cx < 0:
        cx = 0
    elif cx >= nx:
        cx = nx - 1
    if cy < 0:
        cy = 0
    elif cy >= ny:
        cy = ny - 1
    return cx, cy


@nb.njit(cache=True)
def _cell_permutation(gr, n, x0, y0, csx, csy, nx, ny):
    """Stable counting sort of the grains by cell: (perm, cell starts)."""
    ncell = nx * ny
    cell = np.empty(n, dtype=np.int64)
    x = gr[:, G_X]
    y = gr[:, G_Y]
    start = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(n):
        cx, cy = cell_of(x[i], y[i], x0, y0, csx, csy, nx, ny)
        c = cy * nx + cx
        cell[i] = c
        start[c + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    perm = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cell[i]
        perm[fill[c]] = i
        fill[c] += 1
    return perm, start


@nb.njit(cache=True, parallel=True)
def _permute_rows(gr, perm, n, nchunk):
    """Apply ``perm`` to the grain rows (gather into a scratch copy, then copy back)."""
    scratch = np.empty((n, N_G))
    bounds = chunk_bounds(n, nchunk)
    for ch in nb.prange(nchunk):
        for k in range(bounds[ch], bounds[ch + 1]):
            src = perm[k]
            for f in range(N_G):
                scratch[k, f] = gr[src, f]
    for ch in nb.prange(nchunk):
        for k in range(bounds[ch], bounds[ch + 1]):
            for f in range(N_G):
                gr[k, f] = scratch[k, f]


@nb.njit(cache=True)
def sort_by_cell(gr, ids, n, x0, y0, csx, csy, nx, ny, nchunk):
    """Counting-sort the grains by cell (stable), permute their rows; return cell starts."""
    perm, start = _cell_permutation(gr, n, x0, y0, csx, csy, nx, ny)
    _permute_rows(gr, perm, n, nchunk)
    tmp_id = ids[perm]
    ids[:n] = tmp_id
    return start


@nb.njit(cache=True, parallel=True)
def build_pairs(gr, n, start, x0, y0, csx, csy, nx, ny, skin, pairs, seg, nchunk):
    """Fill the flat half list: pairs (i, j > i) within r_i + r_j + skin, by chunk of grains.

    Chunk c (grains ``bounds[c]:bounds[c+1]``) owns the slots from ``bounds[c] * per`` with
    ``per = pairs.shape[1] // n`` slots per grain, and writes its pairs there in order of i;
    ``seg[c] = (first, end)``. Requires grains sorted by :func:`sort_by_cell`. Returns the
    slots per grain the fullest chunk needed; if that exceeds ``per`` the list is incomplete
    and the caller must grow ``pairs`` and retry.
    """
    per = pairs.shape[1] // max(n, 1)
    x = gr[:, G_X]
    y = gr[:, G_Y]
    r = gr[:, G_R]
    bounds = chunk_bounds(n, nchunk)
    need = np.zeros(nchunk, dtype=np.int64)
    for ch in nb.prange(nchunk):
        lo = bounds[ch]
        hi = bounds[ch + 1]
        first = lo * per
        last = hi * per - 1  # scratch slot for the branch-free writes
        pos = first
        for i in range(lo, hi):
            xi = x[i]
            yi = y[i]
            ri = r[i]
            cx, cy = cell_of(xi, yi, x0, y0, csx, csy, nx, ny)
            ex0 = max(cx - 1, 0)
            ex1 = min(cx + 1, nx - 1)
            # Cells are sorted row-major, so the partners j > i are the rest of i's row
            # (cells cx..cx+1 after i) and the row above (cells cx-1..cx+1): two index
            # ranges, walked as one loop (one loop exit per grain to mispredict, not three).
            row = cy * nx
            a1 = i + 1
            n1 = max(start[row + ex1 + 1] - a1, 0)
            a2 = 0
            n2 = 0
            if cy + 1 < ny:
                a2 = start[row + nx + ex0]
                n2 = start[row + nx + ex1 + 1] - a2
            for t in range(n1 + n2):
                j = a1 + t if t < n1 else a2 + (t - n1)
                dx = xi - x[j]
                dy = yi - y[j]
                cut = ri + r[j] + skin
                # branch-free: always write, advance only when j is inside the cut
                slot = min(pos, last)
                pairs[0, slot] = i
                pairs[1, slot] = j
                pos += dx * dx + dy * dy < cut * cut
        seg[ch, 0] = first
        seg[ch, 1] = min(pos, last)
        need[ch] = (pos - first + 1 + (hi - lo) - 1) // max(hi - lo, 1)
    return need.max()


@nb.njit(cache=True)
def rebuild_grain_list(gr, ids, ref, n, r_max, skin, pairs, seg, nchunk):
    """Re-sort by cell and rebuild the flat half list; returns ``pairs``, grown if needed."""
    cell_min = 2.0 * r_max + skin
    x0, y0, csx, csy, nx, ny = cell_grid(gr, n, cell_min)
    start = sort_by_cell(gr, ids, n, x0, y0, csx, csy, nx, ny, nchunk)
    need = build_pairs(gr, n, start, x0, y0, csx, csy, nx, ny, skin, pairs, seg, nchunk)
    while need > pairs.shape[1] // max(n, 1):
        pairs = np.empty((2, max(n, 1) * int(math.ceil(need * 1.25))), dtype=pairs.dtype)
        need = build_pairs(gr, n, start, x0, y0, csx, csy, nx, ny, skin, pairs, seg, nchunk)
    ref[0, :n] = gr[:n, G_X]
    ref[1, :n] = gr[:n, G_Y]
    return pairs


@nb.njit(cache=True)
def build_intruder_list(gr, n, ix, iy, reach, skin):
    """Grains whose centre lies within ``reach + r_i + skin`` of the intruder reference point."""
    x = gr[:, G_X]
    y = gr[:, G_Y]
    r = gr[:, G_R]
    count = 0
    for i in range(n):
        cut = reach + r[i] + skin
        dx = x[i] - ix
        dy = y[i] - iy
        if dx * dx + dy * dy < cut * cut:
            count += 1
    out = np.empty(count, dtype=np.int64)
    k = 0
    for i in range(n):
        cut = reach + r[i] + skin
        dx = x[i] - ix
        dy = y[i] - iy
        if dx * dx + dy * dy < cut * cut:
            out[k] = i
            k += 1
    return out


@nb.njit(cache=True)
def intruder_candidates(gr, ist, stats, reach, iskin, maxdisp):
    """Rebuild a body's candidate list (state ``ist``, bounding radius ``reach``); remember
    where it was and how far the grains had moved."""
    n = gr.shape[0]
    ilist = build_intruder_list(gr, n, ist[I_X], ist[I_Y], reach, iskin)
    ist[I_XREF] = ist[I_X]
    ist[I_YREF] = ist[I_Y]
    ist[I_DISP0] = maxdisp
    stats[S_INTRUDER_REBUILDS] += 1
    return ilist


@nb.njit(cache=True)
def candidates_stale(ist, maxdisp, iskin):
    """Whether a body's candidate list may miss a grain: its own displacement plus the grains'
    since the list was built exceed the intruder skin."""
    moved = math.hypot(ist[I_X] - ist[I_XREF], ist[I_Y] - ist[I_YREF])
    return moved + maxdisp + ist[I_DISP0] > iskin
