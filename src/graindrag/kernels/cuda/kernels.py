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

The pair kinematics, wall contacts, intruder contacts and their measurements, and the Verlet
arithmetic are the CPU engine's own helpers (:mod:`..pair`, :mod:`..walls`, :mod:`..body`,
:mod:`..verlet`, with the contact law and outline geometry they call), compiled for the
device by :func:`.device.device`; only the loops over grains and systems are written here.
"""

from __future__ import annotations

import math
import os

from numba import cuda, float64, int64

from .. import body, neighbors, pair, verlet, walls
from .. import layout as lay
from ..contact import GAMMA_T, GRAIN_GRAIN, KAPPA, MU, SIGMA
from ..pair import N_PV, PV_DX, PV_DY, PV_RI, PV_RJ, PV_RW, PV_VX, PV_VY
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

# the CPU engine's helpers, compiled for the device from the same Python functions
pair_contact = device(pair.pair_contact)
wall_contacts = device(walls.wall_contacts)
outline_contact = device(body.outline_contact)
record_reaction = device(body.record_reaction)
kicks = device(verlet.kicks)
drift = device(verlet.drift)
undo_kick_drift = device(verlet.undo_kick_drift)
cell_of = device(neighbors.cell_of)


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
    dt = par[s, lay.PAR_DT]
    vxi, vyi, wsp, runaway = kicks(
        g[lay.G_VX, i], g[lay.G_VY, i], g[lay.G_W, i], frc[lay.FX, i], frc[lay.FY, i],
        frc[lay.TQ, i], g[lay.G_INV_M, i], g[lay.G_INV_I, i], 0.5 * dt, par[s, lay.PAR_G],
        par[s, lay.PAR_MAX_SPEED] ** 2, (md & FINISH) != 0, (md & START) != 0,
    )  # fmt: skip
    if runaway:
        bad[i] = 1
    g[lay.G_VX, i] = vxi
    g[lay.G_VY, i] = vyi
    g[lay.G_W, i] = wsp
    if md & START:
        g[lay.G_X, i], g[lay.G_Y, i], disp2[i] = drift(
            g[lay.G_X, i], g[lay.G_Y, i], vxi, vyi, dt, ref[0, i], ref[1, i]
        )


@cuda.jit(cache=True)
def k_undo(g, frc, sysid, mask, par):
    """:func:`..engine._undo_kick_drift` for the grains of the systems with ``mask[s] != 0``."""
    i = cuda.grid(1)
    if i >= g.shape[1]:
        return
    s = sysid[i]
    if mask[s] == 0:
        return
    g[lay.G_X, i], g[lay.G_Y, i], g[lay.G_VX, i], g[lay.G_VY, i], g[lay.G_W, i] = undo_kick_drift(
        g[lay.G_X, i], g[lay.G_Y, i], g[lay.G_VX, i], g[lay.G_VY, i], g[lay.G_W, i],
        frc[lay.FX, i], frc[lay.FY, i], frc[lay.TQ, i], g[lay.G_INV_M, i], g[lay.G_INV_I, i],
        par[s, lay.PAR_DT], par[s, lay.PAR_G],
    )  # fmt: skip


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
            sst[s, SS_BADV] = math.sqrt(g[lay.G_VX, first] ** 2 + g[lay.G_VY, first] ** 2)
        if (md & START) and first < 0:
            dt = par[s, lay.PAR_DT]
            ist[s, lay.I_X] += dt * ist[s, lay.I_VX]
            ist[s, lay.I_Y] += dt * ist[s, lay.I_VY]


@cuda.jit(cache=True)
def k_bbox(g, off, mask, bbox):
    """One block per system (``mask[s] != 0``): bounding box of its grain centres."""
    s = cuda.blockIdx.x
    t = cuda.threadIdx.x
    sh = cuda.shared.array((4, TPB), float64)
    if mask[s] == 0:
        return
    lo = off[s]
    x0 = g[lay.G_X, lo]
    x1 = x0
    y0 = g[lay.G_Y, lo]
    y1 = y0
    for i in range(lo + t, off[s + 1], TPB):
        x0 = min(x0, g[lay.G_X, i])
        x1 = max(x1, g[lay.G_X, i])
        y0 = min(y0, g[lay.G_Y, i])
        y1 = max(y1, g[lay.G_Y, i])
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
    cx, cy = cell_of(
        g[lay.G_X, i], g[lay.G_Y, i], grid[s, 0], grid[s, 1], grid[s, 2], grid[s, 3], nx, ny
    )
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
    skin = par[s, lay.PAR_SKIN]
    xi = g[lay.G_X, i]
    yi = g[lay.G_Y, i]
    ri = g[lay.G_R, i]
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
                dx = xi - g[lay.G_X, j]
                dy = yi - g[lay.G_Y, j]
                cut = ri + g[lay.G_R, j] + skin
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
    clamp = opt[s, lay.OPT_CLAMP] == 1
    model = opt[s, lay.OPT_FRICTION]
    kappa = cp[s, GRAIN_GRAIN, KAPPA]
    sigma = cp[s, GRAIN_GRAIN, SIGMA]
    mu = cp[s, GRAIN_GRAIN, MU]
    gamma_t = cp[s, GRAIN_GRAIN, GAMMA_T]
    xi = g[lay.G_X, i]
    yi = g[lay.G_Y, i]
    ri = g[lay.G_R, i]
    vxi = g[lay.G_VX, i]
    vyi = g[lay.G_VY, i]
    wi = g[lay.G_W, i]
    fx = 0.0
    fy = 0.0
    tq = 0.0
    worst = 0.0
    wj = NO_PARTNER
    pv = cuda.local.array((N_PV, 1), float64)
    for m in range(nnb[i]):
        j = nbr[i, m]
        rj = g[lay.G_R, j]
        pv[PV_DX, 0] = xi - g[lay.G_X, j]
        pv[PV_DY, 0] = yi - g[lay.G_Y, j]
        pv[PV_RI, 0] = ri
        pv[PV_RJ, 0] = rj
        pv[PV_VX, 0] = vxi - g[lay.G_VX, j]
        pv[PV_VY, 0] = vyi - g[lay.G_VY, j]
        pv[PV_RW, 0] = ri * wi + rj * g[lay.G_W, j]
        delta, bfx, bfy, lf = pair_contact(pv, 0, kappa, sigma, mu, gamma_t, clamp, model)
        if delta <= 0.0:
            continue
        fx += bfx
        fy += bfy
        tq -= ri * lf
        ratio = delta / min(ri, rj)
        if ratio > worst:
            worst = ratio
            wj = j
    cps = cp[s]
    if opt[s, lay.OPT_WALLS] == 1:
        fx, fy, tq, wall = wall_contacts(
            fx, fy, tq, xi, yi, vxi, vyi, wi, ri, par[s, lay.PAR_WIDTH], cps, clamp, model
        )
        if wall > worst:
            worst = wall
            wj = -1
    flag[i] = 0
    if opt[s, lay.OPT_INTRUDER] == 1:
        px = xi - ist[s, lay.I_X]
        py = yi - ist[s, lay.I_Y]
        # no point of the outline is farther than the bounding radius from the reference
        # point, so beyond this the grain cannot touch it (the margin is only for rounding)
        lim = par[s, lay.PAR_IREACH] + ri + par[s, lay.PAR_SKIN]
        if px * px + py * py < lim * lim:
            # the outline neither turns nor spins on the GPU (backend.py refuses both)
            delta, bfx, bfy, btq, ccx, ccy, ny, k = outline_contact(
                prims[poff[s] : poff[s + 1]], px, py, 1.0, 0.0, False, ri, vxi, vyi, wi,
                ist[s, lay.I_VX], ist[s, lay.I_VY], 0.0, cps, clamp, model,
            )  # fmt: skip
            if delta > 0.0:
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
    frc[lay.FX, i] = fx
    frc[lay.FY, i] = fy
    frc[lay.TQ, i] = tq
    ovr[i] = worst
    ovj[i] = wj


@cuda.jit(cache=True)
def k_sums(off, act, opt, flag, rec, cidx, ovr, ovj, prims, poff, foff, qoff, ist, acc, faces,
           prof, sst):  # fmt: skip
    """One block per system: worst overlap, and the intruder sums in grain index order.

    The contacts are compacted in index order (per-thread contiguous chunks and their
    prefix sum), then one thread accumulates them as :func:`..body.intruder_forces` does,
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
    if opt[s, lay.OPT_INTRUDER] != 1:
        return
    total = sh_tot[0]
    acc[s, lay.A_STEPS] += 1.0
    ix = ist[s, lay.I_X]
    iy = ist[s, lay.I_Y]
    scale = 1e-12 * (1.0 + abs(ix) + abs(iy))
    accs = acc[s]
    profs = prof[qoff[s] : qoff[s + 1]]
    for q in range(total):
        i = cidx[lo + q]
        face = foff[s] + int(prims[poff[s] + int(rec[5, i]), 7])
        record_reaction(accs, faces, profs, face, rec[0, i], rec[1, i], rec[2, i], rec[3, i],
                        rec[4, i], scale)  # fmt: skip
