"""Random sequential addition of non-overlapping disks (bed generation)."""

from __future__ import annotations

import numba as nb


@nb.njit(cache=True)
def rsa_fill(
    radii,
    cand_x,
    cand_y,
    placed_x,
    placed_y,
    n_placed,
    x_lo,
    y_lo,
    cell,
    nx,
    ny,
    head,
    nxt,
    excl_x,
    excl_y,
    excl_r,
):
    """Place grains ``n_placed, n_placed+1, ...`` at the first candidates that fit.

    Candidates are unit-square points mapped into the region by the caller's scale (already
    in metres here). A grain fits if it overlaps no placed grain and stays out of the exclusion
    circle. The grid is a linked list (``head`` per cell, ``nxt`` per grain) with cells of at
    least one largest diameter. Returns ``(n_placed, candidates_used)``.
    """
    n = radii.shape[0]
    used = 0
    ncand = cand_x.shape[0]
    while n_placed < n and used < ncand:
        px = cand_x[used]
        py = cand_y[used]
        used += 1
        r = radii[n_placed]
        if excl_r > 0.0:
            dx = px - excl_x
            dy = py - excl_y
            lim = r + excl_r
            if dx * dx + dy * dy < lim * lim:
                continue
        cx = min(max(int((px - x_lo) / cell), 0), nx - 1)
        cy = min(max(int((py - y_lo) / cell), 0), ny - 1)
        ok = True
        for ey in range(max(cy - 1, 0), min(cy + 2, ny)):
            for ex in range(max(cx - 1, 0), min(cx + 2, nx)):
                j = head[ey * nx + ex]
                while j >= 0:
                    dx = px - placed_x[j]
                    dy = py - placed_y[j]
                    lim = r + radii[j]
                    if dx * dx + dy * dy < lim * lim:
                        ok = False
                        break
                    j = nxt[j]
                if not ok:
                    break
            if not ok:
                break
        if not ok:
            continue
        placed_x[n_placed] = px
        placed_y[n_placed] = py
        c = cy * nx + cx
        nxt[n_placed] = head[c]
        head[c] = n_placed
        n_placed += 1
    return n_placed, used
