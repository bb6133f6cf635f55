"""CUDA kernels of the batched engine: B independent systems in segmented arrays.

Layout (device arrays, ``Ntot`` grains of all systems, system ``s`` owning the grain range
``off[s]:off[s+1]``; ``sysid[i]`` is the system of grain i):

* ``g`` (N_G, Ntot): the rows of :mod:`..layout` (G_X ... G_INV_I), structure of arrays so
  that one thread per grain reads coalesced memory;
* ``frc`` (N_FRC, Ntot), ``ref`` (2, Ntot) positions at the last list build;
* per system: ``par`` (B, N_PAR), ``opt`` (B, N_OPT), ``cp`` (B, 3, N_CONTACT_PARAMS),
  ``ist`` (B, N_IST), ``acc`` (B, N_ACC); outlines, faces and angular bins concatenated with
  offsets ``poff``, ``foff``, ``qoff``;
* the neighbour list is FULL (each pair stored for both grains), ``nbr[i, :nnb[i]]`` in
  ascending index order, so a grain's thread sums its own forces in a fixed order: no float
  atomics and results that depend neither on the other systems of the batch nor on when the
  list was rebuilt. The only atomics are integer slot counters of the cell binning, whose
  order is erased by the sort.

The contact law and the outline geometry are the CPU kernels' own functions, compiled for the
device by :func:`.device.device`.
"""

from __future__ import annotations

import math
import os

from numba import cuda, float64, int64

from .. import contact, geometry, neighbors
from .. import engine as cpu
from ..contact import GAMMA_T, GRAIN_GRAIN, GRAIN_INTRUDER, GRAIN_WALL, KAPPA, MU, SIGMA
from ..layout import (
    A_FX,
    A_FX_BOT,
    A_FX_TOP,
    A_FY,
    A_FY_BOT,
    A_FY_TOP,
    A_N,
    A_N_BOT,
    A_N_TOP,
    A_STEPS,
    A_TQ,
    FX,
    FY,
    G_INV_I,
    G_INV_M,
    G_R,
    G_VX,
    G_VY,
    G_W,
    G_X,
    G_Y,
    I_VX,
    I_VY,
    I_X,
    I_Y,
    P_FX,
    P_FY,
    P_N,
    TQ,
)
from .device import device

# Threads per block. The simulator runs every thread as a Python thread: keep it small there.
TPB = 8 if os.environ.get("NUMBA_ENABLE_CUDASIM", "0") == "1" else 128

# kick modes (bits of mode[s])
FINISH = 1  # second half kick of the last step, with the speed check
START = 2  # first half kick of the next step and the drift

# columns of the per-system status row sst (B, N_SST)
SS_DISP2 = 0  # largest squared displacement since the list build
SS_BAD = 1  # first grain (global index) with a non-finite or runaway speed, or -1
SS_BADV = 2  # its speed
SS_OV = 3  # largest overlap / radius
SS_OVI = 4  # grain (global index) where it occurs, or -1
SS_OVJ = 5  # its partner: global grain index, -1 wall, -2 intruder
N_SST = 6

NO_PARTNER = -3
_TINY_R2 = 1e-300  # as the CPU pair loop: coincident centres get a zero normal

normal_force = device(contact.normal_force)
tangential_force = device(contact.tangential_force)
closest_point = device(geometry.closest_point)
cell_of = device(neighbors.cell_of)
body_contact = device(cpu._body_contact)

PAR_DT = cpu.PAR_DT
PAR_G = cpu.PAR_G
PAR_WIDTH = cpu.PAR_WIDTH
PAR_SKIN = cpu.PAR_SKIN
PAR_IREACH = cpu.PAR_IREACH
PAR_MAX_SPEED = cpu.PAR_MAX_SPEED
OPT_CLAMP = cpu.OPT_CLAMP
OPT_FRICTION = cpu.OPT_FRICTION
OPT_WALLS = cpu.OPT_WALLS
OPT_INTRUDER = cpu.OPT_INTRUDER


@cuda.jit(cache=True)
def k_kick(g, frc, ref, sysid, mode, par, disp2, bad):
    """Velocity-Verlet passes of :func:`..engine._kicks_drift`, per grain, by system mode."""
    i = cuda.grid(1)
    if i >= g.shape[1]:
        return
    s = sysid[i]
    md = mode[s]
    disp2[i] = 0.0
    bad[i] = 0
    if md == 0:
        return
    dt = par[s, PAR_DT]
    gacc = par[s, PAR_G]
    vmax2 = par[s, PAR_MAX_SPEED] ** 2
    half = 0.5 * dt
    inv_m = g[G_INV_M, i]
    inv_i = g[G_INV_I, i]
    vxi = g[G_VX, i]
    vyi = g[G_VY, i]
    wsp = g[G_W, i]
    if md & FINISH:
        vxi = vxi + half * frc[FX, i] * inv_m
        vyi = vyi + half * (frc[FY, i] * inv_m - gacc)
        wsp = wsp + half * frc[TQ, i] * inv_i
        s2 = vxi * vxi + vyi * vyi
        if not (s2 <= vmax2):
            bad[i] = 1
    if md & START:
        vxi = vxi + half * frc[FX, i] * inv_m
        vyi = vyi + half * (frc[FY, i] * inv_m - gacc)
        wsp = wsp + half * frc[TQ, i] * inv_i
    g[G_VX, i] = vxi
    g[G_VY, i] = vyi
    g[G_W, i] = wsp
    if md & START:
        xi = g[G_X, i] + dt * vxi
        yi = g[G_Y, i] + dt * vyi
        g[G_X, i] = xi
        g[G_Y, i] = yi
        ddx = xi - ref[0, i]
        ddy = yi - ref[1, i]
        disp2[i] = ddx * ddx + ddy * ddy


@cuda.jit(cache=True)
def k_undo(g, frc, sysid, mask, par):
    """:func:`..engine._undo_kick_drift` for the grains of the systems with ``mask[s] != 0``."""
    i = cuda.grid(1)
    if i >= g.shape[1]:
        return
    s = sysid[i]
    if mask[s] == 0:
        return
    dt = par[s, PAR_DT]
    gacc = par[s, PAR_G]
    half = 0.5 * dt
    g[G_X, i] -= dt * g[G_VX, i]
    g[G_Y, i] -= dt * g[G_VY, i]
    inv_m = g[G_INV_M, i]
    g[G_VX, i] -= half * frc[FX, i] * inv_m
    g[G_VY, i] -= half * (frc[FY, i] * inv_m - gacc)
    g[G_W, i] -= half * frc[TQ, i] * g[G_INV_I, i]


@cuda.jit(cache=True)
def k_scan(g, off, mode, disp2, bad, ist, par, sst):
    """One block per system: largest displacement, first runaway grain; move the intruder.

    The intruder moves with the first half kick (START), unless the finishing kick of the
    same pass found a runaway grain (then the step is taken back, as on the CPU).
    """
    s = cuda.blockIdx.x
    t = cuda.threadIdx.x
    sh_d = cuda.shared.array(TPB, float64)
    sh_b = cuda.shared.array(TPB, int64)
    md = mode[s]
    dmax = 0.0
    first = -1
    if md != 0:
        for i in range(off[s] + t, off[s + 1], TPB):
            if disp2[i] > dmax:
                dmax = disp2[i]
            if bad[i] != 0 and first < 0:
                first = i
    sh_d[t] = dmax
    sh_b[t] = first
    cuda.syncthreads()
    if t == 0 and md != 0:
        for u in range(1, TPB):
            if sh_d[u] > dmax:
                dmax = sh_d[u]
            b = sh_b[u]
            if b >= 0 and (first < 0 or b < first):
                first = b
        sst[s, SS_DISP2] = dmax
        sst[s, SS_BAD] = first
        sst[s, SS_BADV] = 0.0
        if first >= 0:
            sst[s, SS_BADV] = math.sqrt(g[G_VX, first] ** 2 + g[G_VY, first] ** 2)
        if (md & START) and first < 0:
            dt = par[s, PAR_DT]
            ist[s, I_X] += dt * ist[s, I_VX]
            ist[s, I_Y] += dt * ist[s, I_VY]


@cuda.jit(cache=True)
def k_bbox(g, off, mask, bbox):
    """One block per system (``mask[s] != 0``): bounding box of its grain centres."""
    s = cuda.blockIdx.x
    t = cuda.threadIdx.x
    sh = cuda.shared.array((4, TPB), float64)
    if mask[s] == 0:
        return
    lo = off[s]
    x0 = g[G_X, lo]
    x1 = x0
    y0 = g[G_Y, lo]
    y1 = y0
    for i in range(lo + t, off[s + 1], TPB):
        x0 = min(x0, g[G_X, i])
        x1 = max(x1, g[G_X, i])
        y0 = min(y0, g[G_Y, i])
        y1 = max(y1, g[G_Y, i])
    sh[0, t] = x0
    sh[1, t] = x1
    sh[2, t] = y0
    sh[3, t] = y1
    cuda.syncthreads()
    if t == 0:
        for u in range(1, TPB):
            x0 = min(x0, sh[0, u])
            x1 = max(x1, sh[1, u])
            y0 = min(y0, sh[2, u])
            y1 = max(y1, sh[3, u])
        bbox[s, 0] = x0
        bbox[s, 1] = x1
        bbox[s, 2] = y0
        bbox[s, 3] = y1


@cuda.jit(cache=True)
def k_zero(a):
    """a[:] = 0 (int32 cell counters)."""
    i = cuda.grid(1)
    if i < a.shape[0]:
        a[i] = 0


@cuda.jit(cache=True)
def k_bin(g, sysid, mask, grid, coff, cnt, slots, over):
    """Put each grain of a rebuilt system into its cell (order within a cell is arbitrary)."""
    i = cuda.grid(1)
    if i >= g.shape[1]:
        return
    s = sysid[i]
    if mask[s] == 0:
        return
    nx = int(grid[s, 4])
    ny = int(grid[s, 5])
    cx, cy = cell_of(g[G_X, i], g[G_Y, i], grid[s, 0], grid[s, 1], grid[s, 2], grid[s, 3], nx, ny)
    c = coff[s] + cy * nx + cx
    k = cuda.atomic.add(cnt, c, 1)
    if k < slots.shape[1]:
        slots[c, k] = i
    else:
        over[0] = 1


@cuda.jit(cache=True)
def k_neighbors(g, sysid, mask, grid, coff, cnt, slots, par, nbr, nnb, ref, over):
    """Full Verlet list of a grain: partners within r_i + r_j + skin, ascending index order."""
    i = cuda.grid(1)
    if i >= g.shape[1]:
        return
    s = sysid[i]
    if mask[s] == 0:
        return
    nx = int(grid[s, 4])
    ny = int(grid[s, 5])
    skin = par[s, PAR_SKIN]
    xi = g[G_X, i]
    yi = g[G_Y, i]
    ri = g[G_R, i]
    cx, cy = cell_of(xi, yi, grid[s, 0], grid[s, 1], grid[s, 2], grid[s, 3], nx, ny)
    cap = nbr.shape[1]
    ncap = slots.shape[1]
    count = 0
    for yy in range(max(cy - 1, 0), min(cy + 2, ny)):
        for xx in range(max(cx - 1, 0), min(cx + 2, nx)):
            c = coff[s] + yy * nx + xx
            m = min(cnt[c], ncap)
            for q in range(m):
                j = slots[c, q]
                if j == i:
                    continue
                dx = xi - g[G_X, j]
                dy = yi - g[G_Y, j]
                cut = ri + g[G_R, j] + skin
                if dx * dx + dy * dy < cut * cut:
                    if count < cap:
                        p = count
                        while p > 0 and nbr[i, p - 1] > j:
                            nbr[i, p] = nbr[i, p - 1]
                            p -= 1
                        nbr[i, p] = j
                    count += 1
    if count > cap:
        over[1] = 1
        count = cap
    nnb[i] = count
    ref[0, i] = xi
    ref[1, i] = yi


@cuda.jit(cache=True)
def k_forces(g, frc, sysid, act, nbr, nnb, par, opt, cp, ist, prims, poff, ovr, ovj, flag, rec):
    """All contact forces on a grain (pairs in list order, floor, left, right wall, intruder).

    Also the grain's worst overlap ratio (``ovr``, partner in ``ovj``) and, for a contact with
    the intruder, the reaction on the intruder and where it acts (``rec``, ``flag[i] = 1``),
    summed per system by :func:`k_sums`.
    """
    i = cuda.grid(1)
    if i >= g.shape[1]:
        return
    s = sysid[i]
    if act[s] == 0:
        return
    clamp = opt[s, OPT_CLAMP] == 1
    model = opt[s, OPT_FRICTION]
    kappa = cp[s, GRAIN_GRAIN, KAPPA]
    sigma = cp[s, GRAIN_GRAIN, SIGMA]
    mu = cp[s, GRAIN_GRAIN, MU]
    gamma_t = cp[s, GRAIN_GRAIN, GAMMA_T]
    xi = g[G_X, i]
    yi = g[G_Y, i]
    ri = g[G_R, i]
    vxi = g[G_VX, i]
    vyi = g[G_VY, i]
    wi = g[G_W, i]
    fx = 0.0
    fy = 0.0
    tq = 0.0
    worst = 0.0
    wj = NO_PARTNER
    for m in range(nnb[i]):
        j = nbr[i, m]
        rj = g[G_R, j]
        dx = xi - g[G_X, j]
        dy = yi - g[G_Y, j]
        ssum = ri + rj
        r2 = max(dx * dx + dy * dy, _TINY_R2)
        dist = math.sqrt(r2)
        if dist >= ssum:
            continue
        delta = ssum - dist
        inv_ds = 1.0 / (dist * ssum)
        inv = ssum * inv_ds
        lever = r2 * inv_ds
        nxp = dx * inv
        nyp = dy * inv
        vrx = vxi - g[G_VX, j]
        vry = vyi - g[G_VY, j]
        grw = ri * wi + rj * g[G_W, j]
        vn = vrx * nxp + vry * nyp
        vt = -vrx * nyp + vry * nxp - lever * grw
        fn = normal_force(delta, vn, kappa, sigma, clamp)
        ft = tangential_force(fn, vt, mu, gamma_t, model)
        fx += fn * nxp - ft * nyp
        fy += fn * nyp + ft * nxp
        tq -= ri * (lever * ft)
        ratio = delta / min(ri, rj)
        if ratio > worst:
            worst = ratio
            wj = j
    cps = cp[s]
    if opt[s, OPT_WALLS] == 1:
        width = par[s, PAR_WIDTH]
        for side in range(3):  # floor, left wall, right wall: the CPU's order
            if side == 0:
                gap = yi
                nx = 0.0
                ny = 1.0
            elif side == 1:
                gap = xi
                nx = 1.0
                ny = 0.0
            else:
                gap = width - xi
                nx = -1.0
                ny = 0.0
            delta = ri - gap
            if delta > 0.0:
                bfx, bfy, btq, _ = body_contact(
                    delta, nx, ny, vxi, vyi, wi, max(gap, 0.0), cps, GRAIN_WALL, clamp, model
                )
                fx += bfx
                fy += bfy
                tq += btq
                if delta / ri > worst:
                    worst = delta / ri
                    wj = -1
    flag[i] = 0
    if opt[s, OPT_INTRUDER] == 1:
        px = xi - ist[s, I_X]
        py = yi - ist[s, I_Y]
        # no point of the outline is farther than the bounding radius from the reference
        # point, so beyond this the grain cannot touch it (the margin is only for rounding)
        lim = par[s, PAR_IREACH] + ri + par[s, PAR_SKIN]
        if px * px + py * py < lim * lim:
            ccx, ccy, nx, ny, sd, k = closest_point(prims[poff[s] : poff[s + 1]], px, py)
            delta = ri - sd
            if delta > 0.0:
                bfx, bfy, btq, _ = body_contact(
                    delta,
                    nx,
                    ny,
                    vxi - ist[s, I_VX],
                    vyi - ist[s, I_VY],
                    wi,
                    max(sd, 0.0),
                    cps,
                    GRAIN_INTRUDER,
                    clamp,
                    model,
                )
                fx += bfx
                fy += bfy
                tq += btq
                if delta / ri > worst:
                    worst = delta / ri
                    wj = -2
                rec[0, i] = -bfx
                rec[1, i] = -bfy
                rec[2, i] = ccx
                rec[3, i] = ccy
                rec[4, i] = ny
                rec[5, i] = k
                flag[i] = 1
    frc[FX, i] = fx
    frc[FY, i] = fy
    frc[TQ, i] = tq
    ovr[i] = worst
    ovj[i] = wj


@cuda.jit(cache=True)
def k_sums(off, act, opt, flag, rec, cidx, ovr, ovj, prims, poff, foff, qoff, ist, acc, faces,
           prof, sst):  # fmt: skip
    """One block per system: worst overlap, and the intruder sums in grain index order.

    The contacts are compacted in index order (per-thread contiguous chunks and their
    prefix sum), then one thread accumulates them as :func:`..engine.intruder_forces` does,
    so the sums are deterministic and independent of the rest of the batch.
    """
    s = cuda.blockIdx.x
    t = cuda.threadIdx.x
    sh_c = cuda.shared.array(TPB, int64)
    sh_i = cuda.shared.array(TPB, int64)
    sh_v = cuda.shared.array(TPB, float64)
    sh_tot = cuda.shared.array(1, int64)
    if act[s] == 0:
        return
    lo = off[s]
    hi = off[s + 1]
    chunk = (hi - lo + TPB - 1) // TPB
    a = min(lo + t * chunk, hi)
    b = min(a + chunk, hi)
    cnt = 0
    best = -1.0
    bi = -1
    for i in range(a, b):
        if flag[i] != 0:
            cnt += 1
        if ovr[i] > best:
            best = ovr[i]
            bi = i
    sh_c[t] = cnt
    sh_v[t] = best
    sh_i[t] = bi
    cuda.syncthreads()
    if t == 0:
        base = 0
        for u in range(TPB):
            c = sh_c[u]
            sh_c[u] = base
            base += c
        sh_tot[0] = base
    cuda.syncthreads()
    p = lo + sh_c[t]
    for i in range(a, b):
        if flag[i] != 0:
            cidx[p] = i
            p += 1
    cuda.syncthreads()
    if t != 0:
        return
    for u in range(1, TPB):
        if sh_v[u] > best:
            best = sh_v[u]
            bi = sh_i[u]
    sst[s, SS_OV] = best
    sst[s, SS_OVI] = bi
    sst[s, SS_OVJ] = ovj[bi]
    if opt[s, OPT_INTRUDER] != 1:
        return
    total = sh_tot[0]
    acc[s, A_STEPS] += 1.0
    ix = ist[s, I_X]
    iy = ist[s, I_Y]
    scale = 1e-12 * (1.0 + abs(ix) + abs(iy))
    q0 = qoff[s]
    nbins = qoff[s + 1] - q0
    for q in range(total):
        i = cidx[lo + q]
        bx = rec[0, i]
        by = rec[1, i]
        cx = rec[2, i]
        cy = rec[3, i]
        ny = rec[4, i]
        acc[s, A_FX] += bx
        acc[s, A_FY] += by
        acc[s, A_TQ] += cx * by - cy * bx
        acc[s, A_N] += 1.0
        if cy > scale or (cy >= -scale and ny > 0.0):
            acc[s, A_FX_TOP] += bx
            acc[s, A_FY_TOP] += by
            acc[s, A_N_TOP] += 1.0
        else:
            acc[s, A_FX_BOT] += bx
            acc[s, A_FY_BOT] += by
            acc[s, A_N_BOT] += 1.0
        f = foff[s] + int(prims[poff[s] + int(rec[5, i]), 7])
        faces[f, P_FX] += bx
        faces[f, P_FY] += by
        faces[f, P_N] += 1.0
        phi = math.atan2(cy, cx)
        bb = int((phi + math.pi) * (nbins / (2.0 * math.pi)))
        if bb >= nbins:
            bb = nbins - 1
        elif bb < 0:
            bb = 0
        prof[q0 + bb, P_FX] += bx
        prof[q0 + bb, P_FY] += by
        prof[q0 + bb, P_N] += 1.0
