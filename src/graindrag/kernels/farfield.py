"""The frozen far field: quiescent grains far from the intruder held in place, woken on demand.

A *frozen* grain is not integrated (it keeps its position, its velocity and spin are zero) and
its contacts with other frozen grains are not computed. To a moving grain it is a fixed body:
a moving-frozen contact is computed with the full contact law, and its reaction is summed on
the frozen grain (third law on both sides). Memory holds the moving grains first, ``[0, nm)``,
then the frozen ones, ``[nm, n)``, each part sorted by cell; the pair list holds only pairs
with a moving first member, so the force loop, the integration and the list build scale with
the moving grains.

The rules (parameters in ``Numerics``; indices ``PAR_FZ_*`` of the engine's ``par``):

* **Freeze** (at a *freeze check*, every ``freeze_every`` steps, always at a list rebuild): a
  moving grain freezes when (a) its centre is farther than ``frozen_radius + 2 iskin`` from
  the intruder's reference point, (b) its speed and its mean speed since the last check are
  below ``freeze_speed`` (and its spin speed ``r |w|`` too), and (c) it is in equilibrium:
  ``|F_contact - m g e_y| < wake_fraction * S`` with the load scale
  ``S = m g + sum of its elastic contact forces`` (a grain in flight has ``|F - m g| = m g``
  and never freezes).
* **Held force.** The net contact force on a frozen grain is ``T = H + L``: ``L`` the forces
  of its moving neighbours (computed every step), ``H`` the elastic (Hertz) forces of its
  frozen neighbours and walls, exactly constant while the grains are at rest and recomputed
  at each rebuild. Its reference ``R`` is ``T`` at the first force evaluation after freezing.
* **Wake** (every step, for the frozen grains touching the moving set): when
  ``|T - R| > wake_fraction * S`` (``S`` taken when it froze), the grain wakes in the same
  step: the lists are rebuilt and the forces recomputed before the second half kick, so its
  motion starts from that step exactly. A frozen grain within ``frozen_radius + iskin`` of the
  intruder wakes at the intruder's candidate rebuild (done every ``iskin`` of relative travel),
  so no frozen grain is ever within ``frozen_radius`` of it.

Moving a contact from ``H`` to ``L`` when a neighbour wakes changes ``T`` only by that contact's
damping and friction (at most ``mu F_n``), and the friction of resting contacts chatters by up
to ``2 mu F_n``; so ``wake_fraction`` must exceed ``2 mu``. The default 0.25 lets a frozen
pile collapse as the live one does (0.5 leaves part of the heap frozen); in a drag it
wakes the edge of the frozen region so often that the rebuilds cost what freezing saves
(docs/performance/far-field.md).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .contact import GRAIN_GRAIN, GRAIN_WALL, KAPPA, SIGMA, normal_force
from .layout import (
    FX,
    FY,
    FZ_FLAG,
    FZ_HX,
    FZ_HY,
    FZ_PX,
    FZ_PY,
    FZ_RX,
    FZ_RY,
    FZ_S,
    G_INV_M,
    G_R,
    G_VX,
    G_VY,
    G_W,
    G_X,
    G_Y,
    N_FZ,
    N_G,
)
from .neighbors import cell_grid, cell_of, chunk_bounds

MOVING = 0.0
FROZEN = 1.0
PENDING = 2.0  # frozen, reference force still to be taken at the next force evaluation
FRESH = 3.0  # frozen at this check (becomes PENDING once H and S are known)
_EDGE = 4.0  # PENDING and touching the moving set (reference at the next evaluation)


@nb.njit(cache=True)
def freeze_check(gr, fz, frc, n, ix, iy, radius, vmax, g, interval, first):
    """Mark the moving grains that freeze now (FRESH); returns how many.

    ``interval``: time since the last check (the mean speed is the displacement since then
    over it); ``first``: no earlier check, so only the positions are recorded.
    """
    count = 0
    vmax2 = vmax * vmax
    r2 = radius * radius
    for i in range(n):
        if fz[i, FZ_FLAG] != MOVING:
            continue
        x = gr[i, G_X]
        y = gr[i, G_Y]
        if not first:
            dx = x - ix
            dy = y - iy
            ri = gr[i, G_R]
            v2 = gr[i, G_VX] ** 2 + gr[i, G_VY] ** 2
            w2 = (ri * gr[i, G_W]) ** 2
            px = x - fz[i, FZ_PX]
            py = y - fz[i, FZ_PY]
            mean2 = (px * px + py * py) / (interval * interval)
            if dx * dx + dy * dy > r2 and v2 < vmax2 and w2 < vmax2 and mean2 < vmax2:
                m = 1.0 / gr[i, G_INV_M]
                ex = frc[FX, i]
                ey = frc[FY, i] - m * g
                fz[i, FZ_S] = m * g  # the load scale is completed in held_forces
                fz[i, FZ_FLAG] = FRESH
                fz[i, FZ_HX] = ex  # the residual, tested against S once S is known
                fz[i, FZ_HY] = ey
                count += 1
        fz[i, FZ_PX] = x
        fz[i, FZ_PY] = y
    return count


@nb.njit(cache=True)
def erode_candidates(fz, pairs, seg, layers):
    """Keep only candidates whose listed neighbours are candidates or frozen, ``layers``
    times over: the edge of a quiet region next to moving grains stays moving (it would be
    woken again at once by their fluctuating forces). Returns how many were dropped."""
    dropped = 0
    for _ in range(layers):
        drop = np.zeros(fz.shape[0], dtype=np.bool_)
        for ch in range(seg.shape[0]):
            for p in range(seg[ch, 0], seg[ch, 1]):
                i = pairs[0, p]
                j = pairs[1, p]
                fi = fz[i, FZ_FLAG]
                fj = fz[j, FZ_FLAG]
                if fi == FRESH and fj == MOVING:
                    drop[i] = True
                elif fj == FRESH and fi == MOVING:
                    drop[j] = True
        for i in range(fz.shape[0]):
            if drop[i]:
                fz[i, FZ_FLAG] = MOVING
                dropped += 1
    return dropped


@nb.njit(cache=True)
def partition_sort(gr, fz, ids, n, x0, y0, csx, csy, nx, ny, work, iwork):
    """Stable counting sort by (frozen, cell): moving grains first; returns (cell starts, nm).

    ``start`` has ``2 nx ny + 1`` entries: moving cells, then frozen cells. Only the rows
    that change place are copied (the frozen part mostly stays put); ``work`` (n, N_G + N_FZ)
    and ``iwork`` (3, n) are scratch space reused across rebuilds.
    """
    ncell = nx * ny
    key = iwork[0]
    start = np.zeros(2 * ncell + 1, dtype=np.int64)
    for i in range(n):
        cx, cy = cell_of(gr[i, G_X], gr[i, G_Y], x0, y0, csx, csy, nx, ny)
        c = cy * nx + cx
        if fz[i, FZ_FLAG] != MOVING:
            c += ncell
        key[i] = c
        start[c + 1] += 1
    for c in range(2 * ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    perm = iwork[1]
    for i in range(n):
        c = key[i]
        perm[fill[c]] = i
        fill[c] += 1
    moved = iwork[2]
    count = 0
    for k in range(n):
        src = perm[k]
        if src == k:
            continue
        moved[count] = k
        for f in range(N_G):
            work[count, f] = gr[src, f]
        for f in range(N_FZ):
            work[count, N_G + f] = fz[src, f]
        work[count, N_G + N_FZ] = ids[src]
        count += 1
    for m in range(count):
        k = moved[m]
        for f in range(N_G):
            gr[k, f] = work[m, f]
        for f in range(N_FZ):
            fz[k, f] = work[m, N_G + f]
        ids[k] = int(work[m, N_G + N_FZ])
    return start, start[ncell]


@nb.njit(cache=True, inline="always")
def _list_near(i, xi, yi, ri, a, b, x, y, r, skin, pairs, pos, last):
    """Append the pairs (i, j), j in ``a:b``, within ``r_i + r_j + skin``; the next slot."""
    for j in range(a, b):
        dx = xi - x[j]
        dy = yi - y[j]
        cut = ri + r[j] + skin
        if dx * dx + dy * dy < cut * cut:
            slot = min(pos, last)
            pairs[0, slot] = i
            pairs[1, slot] = j
            pos += 1
    return pos


@nb.njit(cache=True, parallel=True)
def build_pairs_partitioned(gr, nm, start, x0, y0, csx, csy, nx, ny, skin, pairs, seg, nchunk):
    """Flat list of the pairs with a moving first member: moving-moving (i < j, half stencil)
    and moving-frozen (full stencil over the frozen cells; j >= nm > i).

    Same contract as :func:`neighbors.build_pairs` with chunks over the moving grains.
    """
    ncell = nx * ny
    per = pairs.shape[1] // max(nm, 1)
    x = gr[:, G_X]
    y = gr[:, G_Y]
    r = gr[:, G_R]
    bounds = chunk_bounds(nm, nchunk)
    need = np.zeros(nchunk, dtype=np.int64)
    for ch in nb.prange(nchunk):
        lo = bounds[ch]
        hi = bounds[ch + 1]
        first = lo * per
        last = max(hi * per - 1, first)
        pos = first
        for i in range(lo, hi):
            xi = x[i]
            yi = y[i]
            ri = r[i]
            cx, cy = cell_of(xi, yi, x0, y0, csx, csy, nx, ny)
            ex0 = max(cx - 1, 0)
            ex1 = min(cx + 1, nx - 1)
            row = cy * nx
            # moving partners j > i: the rest of i's row, then the row above
            for band in range(2):
                if band == 0:
                    a = i + 1
                    b = start[row + ex1 + 1]
                elif cy + 1 < ny:
                    a = start[row + nx + ex0]
                    b = start[row + nx + ex1 + 1]
                else:
                    a = 0
                    b = 0
                pos = _list_near(i, xi, yi, ri, a, b, x, y, r, skin, pairs, pos, last)
            # frozen partners: the three rows around i
            for ry in range(max(cy - 1, 0), min(cy + 2, ny)):
                a = start[ncell + ry * nx + ex0]
                b = start[ncell + ry * nx + ex1 + 1]
                pos = _list_near(i, xi, yi, ri, a, b, x, y, r, skin, pairs, pos, last)
        seg[ch, 0] = first
        seg[ch, 1] = min(pos, last)
        need[ch] = (pos - first + 1 + (hi - lo) - 1) // max(hi - lo, 1)
    return need.max()


@nb.njit(cache=True)
def boundary_list(pairs, seg, n, nm):
    """The frozen grains that have a listed pair (a moving neighbour), in index order."""
    mark = np.zeros(n - nm, dtype=np.bool_)
    for ch in range(seg.shape[0]):
        for p in range(seg[ch, 0], seg[ch, 1]):
            j = pairs[1, p]
            if j >= nm:
                mark[j - nm] = True
    count = 0
    for k in range(n - nm):
        count += mark[k]
    out = np.empty(count, dtype=np.int64)
    c = 0
    for k in range(n - nm):
        if mark[k]:
            out[c] = k + nm
            c += 1
    return out


@nb.njit(cache=True)
def _elastic_sum(gr, j, lo_bin, start, x0, y0, csx, csy, nx, ny, kappa, sigma, clamp):
    """Elastic contact forces on grain j from the grains of the cells around it whose bins
    start at ``lo_bin`` (0: moving cells, nx*ny: frozen cells): (fx, fy, sum of |F|)."""
    xj = gr[j, G_X]
    yj = gr[j, G_Y]
    rj = gr[j, G_R]
    cx, cy = cell_of(xj, yj, x0, y0, csx, csy, nx, ny)
    ex0 = max(cx - 1, 0)
    ex1 = min(cx + 1, nx - 1)
    fx = 0.0
    fy = 0.0
    mag = 0.0
    for ry in range(max(cy - 1, 0), min(cy + 2, ny)):
        a = start[lo_bin + ry * nx + ex0]
        b = start[lo_bin + ry * nx + ex1 + 1]
        for k in range(a, b):
            if k == j:
                continue
            dx = xj - gr[k, G_X]
            dy = yj - gr[k, G_Y]
            dist = math.sqrt(dx * dx + dy * dy)
            delta = rj + gr[k, G_R] - dist
            if delta > 0.0 and dist > 0.0:
                fn = normal_force(delta, 0.0, kappa, sigma, clamp)
                fx += fn * dx / dist
                fy += fn * dy / dist
                mag += abs(fn)
    return fx, fy, mag


@nb.njit(cache=True)
def _wall_elastic(gr, j, width, walls, kappa, sigma, clamp):
    """Elastic forces of the floor and side walls on grain j: (fx, fy, sum of |F|)."""
    fx = 0.0
    fy = 0.0
    mag = 0.0
    if not walls:
        return fx, fy, mag
    r = gr[j, G_R]
    d = r - gr[j, G_Y]
    if d > 0.0:
        f = normal_force(d, 0.0, kappa, sigma, clamp)
        fy += f
        mag += abs(f)
    d = r - gr[j, G_X]
    if d > 0.0:
        f = normal_force(d, 0.0, kappa, sigma, clamp)
        fx += f
        mag += abs(f)
    d = r - (width - gr[j, G_X])
    if d > 0.0:
        f = normal_force(d, 0.0, kappa, sigma, clamp)
        fx -= f
        mag += abs(f)
    return fx, fy, mag


@nb.njit(cache=True)
def held_forces(gr, fz, bnd, n, nm, start, x0, y0, csx, csy, nx, ny, cp, clamp, width, walls,
                wake_fraction, g, recheck):  # fmt: skip
    """After a partitioned rebuild: the held force H of the boundary and newly frozen grains,
    the load scale S of the newly frozen; a newly frozen grain out of equilibrium is moved
    back to the moving set (returns how many: the caller re-sorts if any).

    ``recheck`` (after a change of the state from outside): H of every frozen grain is
    recomputed and those whose held force departed from their reference wake (counted in the
    return value too).
    """
    ncell = nx * ny
    kappa = cp[GRAIN_GRAIN, KAPPA]
    sigma = cp[GRAIN_GRAIN, SIGMA]
    kw = cp[GRAIN_WALL, KAPPA]
    sw = cp[GRAIN_WALL, SIGMA]
    unfrozen = 0
    # newly frozen grains: complete S (all neighbours), test equilibrium, then H
    for j in range(nm, n):
        if fz[j, FZ_FLAG] != FRESH:
            continue
        fxm, fym, magm = _elastic_sum(gr, j, 0, start, x0, y0, csx, csy, nx, ny, kappa, sigma,
                                      clamp)  # fmt: skip
        fxf, fyf, magf = _elastic_sum(gr, j, ncell, start, x0, y0, csx, csy, nx, ny, kappa,
                                      sigma, clamp)  # fmt: skip
        fxw, fyw, magw = _wall_elastic(gr, j, width, walls, kw, sw, clamp)
        scale = fz[j, FZ_S] + magm + magf + magw
        residual = math.hypot(fz[j, FZ_HX], fz[j, FZ_HY])
        if residual > wake_fraction * scale:
            fz[j, FZ_FLAG] = MOVING
            unfrozen += 1
            continue
        fz[j, FZ_S] = scale
        fz[j, FZ_HX] = fxf + fxw
        fz[j, FZ_HY] = fyf + fyw
        fz[j, FZ_FLAG] = PENDING
        gr[j, G_VX] = 0.0
        gr[j, G_VY] = 0.0
        gr[j, G_W] = 0.0
    if recheck:
        for j in range(nm, n):
            if fz[j, FZ_FLAG] != FROZEN:
                continue
            fxf, fyf, _ = _elastic_sum(gr, j, ncell, start, x0, y0, csx, csy, nx, ny, kappa,
                                       sigma, clamp)  # fmt: skip
            fxw, fyw, _ = _wall_elastic(gr, j, width, walls, kw, sw, clamp)
            hx = fxf + fxw
            hy = fyf + fyw
            fz[j, FZ_HX] = hx
            fz[j, FZ_HY] = hy
            # H is elastic only (no friction chatter): the scale is the grain's weight, so a
            # removed support (a wall moved away) wakes it even where it carried a small part
            # of the load (floor 1e-12 N: without gravity any change wakes)
            weight = max(g / gr[j, G_INV_M], 1e-12)
            if math.hypot(hx - fz[j, FZ_RX], hy - fz[j, FZ_RY]) > wake_fraction * weight:
                fz[j, FZ_FLAG] = MOVING
                unfrozen += 1
    if unfrozen > 0:
        return unfrozen
    for m in range(bnd.shape[0]):
        j = bnd[m]
        fxf, fyf, _ = _elastic_sum(gr, j, ncell, start, x0, y0, csx, csy, nx, ny, kappa, sigma,
                                   clamp)  # fmt: skip
        fxw, fyw, _ = _wall_elastic(gr, j, width, walls, kw, sw, clamp)
        fz[j, FZ_HX] = fxf + fxw
        fz[j, FZ_HY] = fyf + fyw
        if fz[j, FZ_FLAG] == PENDING:
            fz[j, FZ_FLAG] = _EDGE
    # newly frozen grains without a moving neighbour take their reference now (L = 0)
    for j in range(nm, n):
        flag = fz[j, FZ_FLAG]
        if flag == PENDING:
            fz[j, FZ_RX] = fz[j, FZ_HX]
            fz[j, FZ_RY] = fz[j, FZ_HY]
            fz[j, FZ_FLAG] = FROZEN
        elif flag == _EDGE:
            fz[j, FZ_FLAG] = PENDING
    return 0


@nb.njit(cache=True)
def wake_check(frc, fz, bnd, wake_fraction):
    """Compare the net contact force of each boundary grain with its reference; wake those
    that departed (flag MOVING). Returns how many woke."""
    woke = 0
    for m in range(bnd.shape[0]):
        j = bnd[m]
        tx = fz[j, FZ_HX] + frc[FX, j]
        ty = fz[j, FZ_HY] + frc[FY, j]
        flag = fz[j, FZ_FLAG]
        if flag == PENDING:
            fz[j, FZ_RX] = tx
            fz[j, FZ_RY] = ty
            fz[j, FZ_FLAG] = FROZEN
        elif flag == FROZEN and (
            math.hypot(tx - fz[j, FZ_RX], ty - fz[j, FZ_RY]) > wake_fraction * fz[j, FZ_S]
        ):
            fz[j, FZ_FLAG] = MOVING
            fz[j, FZ_PX] = np.nan  # no mean speed until the next check: it cannot refreeze then
            woke += 1
    return woke


@nb.njit(cache=True)
def wake_near(gr, fz, n, nm, ix, iy, radius):
    """Wake the frozen grains whose centre is within ``radius`` of (ix, iy); how many."""
    woke = 0
    r2 = radius * radius
    for j in range(nm, n):
        dx = gr[j, G_X] - ix
        dy = gr[j, G_Y] - iy
        if dx * dx + dy * dy < r2 and fz[j, FZ_FLAG] != MOVING:
            fz[j, FZ_FLAG] = MOVING
            woke += 1
    return woke


@nb.njit(cache=True)
def rebuild_partitioned(gr, fz, ids, ref, n, r_max, skin, pairs, seg, nchunk, work, iwork):
    """Partition (moving first), re-sort by cell, build the pair list of the moving grains.

    Returns ``(pairs, nm, start, grid)`` with ``grid = (x0, y0, csx, csy)`` and the cell
    counts in ``shape``; ``pairs`` is grown if needed.
    """
    cell_min = 2.0 * r_max + skin
    x0, y0, csx, csy, nx, ny = cell_grid(gr, n, cell_min)
    start, nm = partition_sort(gr, fz, ids, n, x0, y0, csx, csy, nx, ny, work, iwork)
    need = build_pairs_partitioned(gr, nm, start, x0, y0, csx, csy, nx, ny, skin, pairs, seg,
                                   nchunk)  # fmt: skip
    while need > pairs.shape[1] // max(nm, 1):
        pairs = np.empty((2, max(nm, 1) * int(math.ceil(need * 1.25))), dtype=pairs.dtype)
        need = build_pairs_partitioned(gr, nm, start, x0, y0, csx, csy, nx, ny, skin, pairs,
                                       seg, nchunk)  # fmt: skip
    ref[0, :n] = gr[:n, G_X]
    ref[1, :n] = gr[:n, G_Y]
    grid = np.array([x0, y0, csx, csy])
    shape = np.array([nx, ny])
    return pairs, nm, start, grid, shape


@nb.njit(cache=True)
def rebuild_frozen(gr, fz, frc, ids, ref, n, pairs, seg, nchunk, cp, clamp, walls, width, g,
                   r_max, skin, ix, iy, radius, vmax, wake_fraction, freeze, interval, first,
                   recheck, work, iwork):  # fmt: skip
    """One rebuild of the frozen-far-field mode: freeze check (if ``freeze``), partition,
    re-sort, pair list, boundary list, held forces (every frozen grain rechecked if
    ``recheck``, after a change from outside). Returns ``(pairs, nm, bnd, changed)``:
    ``changed`` counts the grains frozen now minus those that did not stay frozen.
    """
    frozen_now = 0
    if freeze:
        frozen_now = freeze_check(gr, fz, frc, n, ix, iy, radius, vmax, g, interval, first)
        frozen_now -= erode_candidates(fz, pairs, seg, 2)
    while True:
        pairs, nm, start, grid, shape = rebuild_partitioned(gr, fz, ids, ref, n, r_max, skin,
                                                            pairs, seg, nchunk, work, iwork)
        # fmt: skip
        bnd = boundary_list(pairs, seg, n, nm)
        back = held_forces(gr, fz, bnd, n, nm, start, grid[0], grid[1], grid[2], grid[3],
                           shape[0], shape[1], cp, clamp, width, walls, wake_fraction, g, recheck)
        # fmt: skip
        recheck = False
        frozen_now -= back
        if back == 0:
            return pairs, nm, bnd, frozen_now
