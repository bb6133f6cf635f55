"""The time-step loop: velocity Verlet with rotation, forces, list rebuilds, intruder contacts.

One step of :func:`advance` (the order is the contract the rest of graindrag relies on):

1. half kick ``v += dt/2 (F/m - g e_y)``, ``w += dt/2 T/I`` with the forces of the last step;
   drift ``x += dt v``; the intruder's half kick and drift (:mod:`.motion`; a prescribed
   velocity by default);
2. neighbour lists: the grain list is rebuilt (re-sort + half list) when the largest
   displacement since the last build exceeds skin/2; the intruder candidate list when the
   grains' and the intruder's displacements together exceed the intruder skin;
3. forces at the new positions and the half-step velocities (as LAMMPS does): grain-grain
   pairs of the flat half list in parallel over fixed chunks, with halo buffers for partners
   beyond a chunk (no races, deterministic for a given chunk count), then walls, then the
   intruder contacts (serial, few grains), which also accumulate the intruder's measurements;
   then the intruder's second half kick (:func:`.motion.intruder_second_half`);
4. second half kick, which also checks for non-finite or runaway velocities. Inside one
   :func:`advance` call it is fused with the first half kick of the next step (one memory
   pass, the same arithmetic: :func:`_kicks_drift`).

Velocities are synchronised with positions at the end of each :func:`advance` call. Gravity
enters as an acceleration, so ``frc`` holds contact forces only. Inside a call the loop works
on per-grain rows ``gr`` (``layout.G_X`` ...: one 64-byte cache line per grain), copied from
``dyn``/``prop`` at the start and back at the end.
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from . import farfield
from .contact import (
    GAMMA_T,
    GRAIN_GRAIN,
    GRAIN_INTRUDER,
    GRAIN_WALL,
    KAPPA,
    MU,
    SIGMA,
    normal_force,
    tangential_force,
)
from .diagnostics import worst_overlap
from .geometry import closest_point
from .layout import (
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
    D_I,
    D_J,
    D_STEP,
    D_VALUE,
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
    I_ANGLE,
    I_DISP0,
    I_FX,
    I_FY,
    I_OMEGA,
    I_TQ,
    I_VX,
    I_VY,
    I_X,
    I_XREF,
    I_Y,
    I_YREF,
    N_DYN,
    N_FZ,
    N_G,
    NONFINITE,
    OK,
    OVERLAP_BLOWUP,
    P_FX,
    P_FY,
    P_N,
    S_CAPACITY,
    S_FREEZE_CHECKS,
    S_FREEZES,
    S_INTRUDER_REBUILDS,
    S_LAST_FREEZE,
    S_MOVING_SUM,
    S_NM,
    S_REBUILDS,
    S_STEPS,
    S_WAKE_REBUILDS,
    S_WAKES,
    TQ,
)
from .motion import intruder_first_half, intruder_second_half
from .neighbors import build_intruder_list, chunk_bounds, rebuild_grain_list

# Indices into the float64 run-parameter vector ``par``.
PAR_DT = 0
PAR_G = 1
PAR_WIDTH = 2  # right wall at x = width (left wall at x = 0, floor at y = 0)
PAR_SKIN = 3
PAR_ISKIN = 4  # skin of the intruder candidate list
PAR_R_MAX = 5
PAR_IREACH = 6  # intruder bounding radius about its reference point
PAR_MAX_OVERLAP = 7  # blow-up threshold: overlap / radius of the smaller body
PAR_MAX_SPEED = 8  # blow-up threshold on grain speed (m/s)
PAR_FZ_RADIUS = 9  # frozen far field: no frozen grain within this distance of the intruder
PAR_FZ_SPEED = 10  # freeze below this speed
PAR_FZ_WAKE = 11  # wake when the net force departs by this fraction of the load scale
PAR_FZ_EVERY = 12  # steps between freeze checks
N_PAR = 13

# Indices into the int64 option vector ``opt``.
OPT_CLAMP = 0  # 1: clamp attractive normal force at zero
OPT_FRICTION = 1  # contact.COULOMB or contact.REGULARIZED
OPT_WALLS = 2  # 1: walls present
OPT_INTRUDER = 3  # 1: intruder present
OPT_FROZEN = 4  # 1: frozen far field (kernels/farfield.py)
N_OPT = 5


@nb.njit(cache=True, inline="always")
def _body_contact(delta, nx, ny, vrx, vry, w, lever, cp, row, clamp, model):
    """Force (fx, fy), torque and signed normal force of a contact with an infinite body.

    ``(nx, ny)`` points from the body to the grain centre; ``(vrx, vry)`` is the grain velocity
    relative to the body's surface; ``lever`` the distance from grain centre to contact.
    """
    vn = vrx * nx + vry * ny
    tx = -ny
    ty = nx
    vt = vrx * tx + vry * ty - lever * w
    fn = normal_force(delta, vn, cp[row, KAPPA], cp[row, SIGMA], clamp)
    ft = tangential_force(fn, vt, cp[row, MU], cp[row, GAMMA_T], model)
    return fn * nx + ft * tx, fn * ny + ft * ty, -lever * ft, fn


# Pairs per block of the force loop: the staging buffers of a block stay in L1.
PAIR_BLOCK = 256
# Floor of the squared centre distance: coincident centres get a zero (not NaN) normal.
_TINY_R2 = 1e-300
# Compiler settings of the pair loop. ``error_model="numpy"`` removes the division-by-zero
# branch that blocks vectorisation; the fast-math flags allow FMA contraction and
# reassociation but keep NaN/inf semantics (a blow-up must still show as NaN). Beware: a
# jitted function that does not set ``fastmath`` inherits these flags when it is compiled as
# a callee of the pair loop; anything but the contact law called from there must say
# ``fastmath=False`` (the integrator must round the same everywhere, see _kicks_drift).
_PAIR_JIT: dict[str, Any] = dict(
    cache=True, error_model="numpy", fastmath={"nsz", "arcp", "contract", "afn", "reassoc"}
)


@nb.njit(**_PAIR_JIT)
def _pair_chunk(gr, frc, pairs, p0, p1, hi, lim, halo, cp, opt, par):
    """Forces of the pairs ``p0:p1`` (first members below ``hi``); returns (band top, excess).

    Each block of pairs is done in three loops: gather the pair data into small contiguous
    buffers, evaluate the contact law on them (branch-free and contiguous, so it compiles to
    SIMD; a listed pair not in contact gives exactly zero force), then scatter the forces.
    Partners j >= hi go to ``halo`` instead of ``frc``; the band top counts those below
    ``lim`` only (frozen partners, j >= nm, are folded by the boundary list).
    """
    clamp = opt[OPT_CLAMP] == 1
    model = opt[OPT_FRICTION]
    kappa = cp[GRAIN_GRAIN, KAPPA]
    sigma = cp[GRAIN_GRAIN, SIGMA]
    mu = cp[GRAIN_GRAIN, MU]
    gamma_t = cp[GRAIN_GRAIN, GAMMA_T]
    limit = par[PAR_MAX_OVERLAP]
    fxa = frc[FX]
    fya = frc[FY]
    tqa = frc[TQ]
    pi = pairs[0]
    pj = pairs[1]
    stage = np.empty((11, PAIR_BLOCK))
    gdx = stage[0]
    gdy = stage[1]
    gri = stage[2]
    grj = stage[3]
    gvx = stage[4]
    gvy = stage[5]
    grw = stage[6]
    bfx = stage[7]
    bfy = stage[8]
    blf = stage[9]
    bex = stage[10]
    top = hi
    worst = -np.inf
    for b0 in range(p0, p1, PAIR_BLOCK):
        m = min(PAIR_BLOCK, p1 - b0)
        for q in range(m):
            i = pi[b0 + q]
            j = pj[b0 + q]
            gdx[q] = gr[i, G_X] - gr[j, G_X]
            gdy[q] = gr[i, G_Y] - gr[j, G_Y]
            gri[q] = gr[i, G_R]
            grj[q] = gr[j, G_R]
            gvx[q] = gr[i, G_VX] - gr[j, G_VX]
            gvy[q] = gr[i, G_VY] - gr[j, G_VY]
            grw[q] = gr[i, G_R] * gr[i, G_W] + gr[j, G_R] * gr[j, G_W]
        for q in range(m):
            dx = gdx[q]
            dy = gdy[q]
            s = gri[q] + grj[q]
            r2 = max(dx * dx + dy * dy, _TINY_R2)
            dist = math.sqrt(r2)
            delta = max(s - dist, 0.0)
            bex[q] = delta - limit * min(gri[q], grj[q])
            # one division for both 1/dist and the lever-arm ratio dist/s
            inv_ds = 1.0 / (dist * s)
            inv = s * inv_ds
            lever = r2 * inv_ds
            nxp = dx * inv
            nyp = dy * inv
            vrx = gvx[q]
            vry = gvy[q]
            vn = vrx * nxp + vry * nyp
            vt = -vrx * nyp + vry * nxp - lever * grw[q]
            fn = normal_force(delta, vn, kappa, sigma, clamp)
            ft = tangential_force(fn, vt, mu, gamma_t, model)
            bfx[q] = fn * nxp - ft * nyp
            bfy[q] = fn * nyp + ft * nxp
            blf[q] = lever * ft
        for q in range(m):
            i = pi[b0 + q]
            j = pj[b0 + q]
            fx = bfx[q]
            fy = bfy[q]
            lf = blf[q]
            e = bex[q]
            if e > worst:
                worst = e
            fxa[i] += fx
            fya[i] += fy
            tqa[i] -= gri[q] * lf
            if j < hi:
                fxa[j] -= fx
                fya[j] -= fy
                tqa[j] -= grj[q] * lf
            else:
                halo[0, j] -= fx
                halo[1, j] -= fy
                halo[2, j] -= grj[q] * lf
                if j >= top and j < lim:
                    top = j + 1
    return top, worst


@nb.njit(parallel=True, **_PAIR_JIT)
def _pair_chunks_parallel(gr, frc, pairs, seg, buf, nm, cp, opt, par, excess, band):
    """One thread per chunk of :func:`pair_forces`."""
    nchunk = buf.shape[0]
    bounds = chunk_bounds(nm, nchunk)
    for ch in nb.prange(nchunk):
        lo = bounds[ch]
        hi = bounds[ch + 1]
        frc[:, lo:hi] = 0.0
        band[ch], excess[ch] = _pair_chunk(
            gr, frc, pairs, seg[ch, 0], seg[ch, 1], hi, nm, buf[ch], cp, opt, par
        )


@nb.njit(**_PAIR_JIT)
def pair_forces(gr, frc, pairs, seg, buf, n, nm, bnd, cp, opt, par, excess):
    """Grain-grain contact forces of the flat half list, into ``frc`` (overwritten).

    Grain data come from the working copy ``gr`` (layout.G_X...). Grains are split into fixed
    contiguous chunks, one per thread; chunk c's pairs are
    ``pairs[:, seg[c, 0]:seg[c, 1]]``. A chunk writes ``frc`` only inside its own index range;
    a partner j beyond it goes to the chunk's halo buffer ``buf[c]``, folded into ``frc``
    afterwards in chunk order. No races, and results depend on the chunk count only.
    ``excess[c]`` gets the chunk's largest ``overlap - max_overlap * min(r_i, r_j)`` (> 0
    flags a blow-up; :func:`diagnostics.worst_overlap` then finds it). One chunk runs
    without the parallel machinery (about 10% faster on one thread).

    With a frozen far field the chunks cover the moving grains ``[0, nm)`` only; the forces on
    the frozen grains that touch them (``bnd``) are summed too (for the wake check).
    """
    nchunk = buf.shape[0]
    band = np.zeros(nchunk, dtype=np.int64)
    for m in range(bnd.shape[0]):
        j = bnd[m]
        frc[FX, j] = 0.0
        frc[FY, j] = 0.0
        frc[TQ, j] = 0.0
    if nchunk == 1:
        frc[:, :nm] = 0.0
        band[0], excess[0] = _pair_chunk(
            gr, frc, pairs, seg[0, 0], seg[0, 1], n, n, buf[0], cp, opt, par
        )
        return
    _pair_chunks_parallel(gr, frc, pairs, seg, buf, nm, cp, opt, par, excess, band)
    bounds = chunk_bounds(nm, nchunk)
    for ch in range(nchunk):
        for j in range(bounds[ch + 1], band[ch]):
            for f in range(3):
                frc[f, j] += buf[ch, f, j]
                buf[ch, f, j] = 0.0
        for m in range(bnd.shape[0]):
            j = bnd[m]
            for f in range(3):
                frc[f, j] += buf[ch, f, j]
                buf[ch, f, j] = 0.0


@nb.njit(cache=True)
def wall_candidates(gr, n, width, skin):
    """Grains within ``skin`` of a wall (gap between surface and wall).

    Valid until the next grain-list rebuild: no grain moves more than skin/2 from its position
    at the last build, so none moves more than ``skin`` from where it is now.
    """
    count = 0
    out = np.empty(n, dtype=np.int64)
    for i in range(n):
        ri = gr[i, G_R]
        xi = gr[i, G_X]
        gap = min(gr[i, G_Y], xi, width - xi) - ri
        if gap < skin:
            out[count] = i
            count += 1
    return out[:count].copy()


@nb.njit(cache=True)
def wall_forces(gr, frc, wl, cp, opt, par):
    """Flat walls of infinite mass at x = 0, x = width and the floor y = 0 (no lid).

    Only the candidates ``wl`` (:func:`wall_candidates`) are checked. Returns the largest
    overlap/radius and the grain index where it occurs.
    """
    clamp = opt[OPT_CLAMP] == 1
    model = opt[OPT_FRICTION]
    width = par[PAR_WIDTH]
    wmax = 0.0
    wi = -1
    for m in range(wl.shape[0]):
        i = wl[m]
        ri = gr[i, G_R]
        xi = gr[i, G_X]
        yi = gr[i, G_Y]
        vxi = gr[i, G_VX]
        vyi = gr[i, G_VY]
        wsp = gr[i, G_W]
        # floor: normal +y
        delta = ri - yi
        if delta > 0.0:
            fx, fy, tq, _ = _body_contact(
                delta, 0.0, 1.0, vxi, vyi, wsp, max(yi, 0.0), cp, GRAIN_WALL, clamp, model
            )
            frc[FX, i] += fx
            frc[FY, i] += fy
            frc[TQ, i] += tq
            if delta / ri > wmax:
                wmax = delta / ri
                wi = i
        # left wall: normal +x
        delta = ri - xi
        if delta > 0.0:
            fx, fy, tq, _ = _body_contact(
                delta, 1.0, 0.0, vxi, vyi, wsp, max(xi, 0.0), cp, GRAIN_WALL, clamp, model
            )
            frc[FX, i] += fx
            frc[FY, i] += fy
            frc[TQ, i] += tq
            if delta / ri > wmax:
                wmax = delta / ri
                wi = i
        # right wall: normal -x
        gap = width - xi
        delta = ri - gap
        if delta > 0.0:
            fx, fy, tq, _ = _body_contact(
                delta, -1.0, 0.0, vxi, vyi, wsp, max(gap, 0.0), cp, GRAIN_WALL, clamp, model
            )
            frc[FX, i] += fx
            frc[FY, i] += fy
            frc[TQ, i] += tq
            if delta / ri > wmax:
                wmax = delta / ri
                wi = i
    return wmax, wi


@nb.njit(cache=True)
def intruder_forces(gr, frc, ilist, prims, ist, cp, opt, acc, faces, prof):
    """Contacts of the candidate grains with the intruder outline; accumulate measurements.

    The force on the intruder is minus the sum of the forces it exerts on the grains. A
    contact is on the top half when its contact point lies above the horizontal line through
    the reference point (on the line: by the direction of the grain, e.g. a flat bottom face).
    Angular bins cover phi in [-pi, pi), phi = atan2 of the contact point about the reference
    point, 0 at the leading point for motion along +x, counter-clockwise.
    The outline is rotated by ``ist[I_ANGLE]``: a grain's relative position is turned into
    the body frame for :func:`closest_point` and the contact point and normal back; the
    surface velocity includes ``omega x r``. The force and torque of this step are also put
    in ``ist[I_FX]``, ``ist[I_FY]``, ``ist[I_TQ]`` (for :mod:`.motion`).
    Returns the largest overlap/radius and the grain index where it occurs.
    """
    clamp = opt[OPT_CLAMP] == 1
    model = opt[OPT_FRICTION]
    ix = ist[I_X]
    iy = ist[I_Y]
    ivx = ist[I_VX]
    ivy = ist[I_VY]
    omega = ist[I_OMEGA]
    rotated = ist[I_ANGLE] != 0.0
    spins = omega != 0.0
    ca = math.cos(ist[I_ANGLE])
    sa = math.sin(ist[I_ANGLE])
    sfx = 0.0
    sfy = 0.0
    stq = 0.0
    nbins = prof.shape[0]
    wmax = 0.0
    wi = -1
    scale = 1e-12 * (1.0 + abs(ix) + abs(iy))
    for m in range(ilist.shape[0]):
        i = ilist[m]
        rad = gr[i, G_R]
        px = gr[i, G_X] - ix
        py = gr[i, G_Y] - iy
        if rotated:
            cx, cy, nx, ny, sd, k = closest_point(prims, ca * px + sa * py, ca * py - sa * px)
            cx, cy = ca * cx - sa * cy, sa * cx + ca * cy
            nx, ny = ca * nx - sa * ny, sa * nx + ca * ny
        else:
            cx, cy, nx, ny, sd, k = closest_point(prims, px, py)
        delta = rad - sd
        if delta <= 0.0:
            continue
        lever = max(sd, 0.0)
        svx = ivx
        svy = ivy
        if spins:
            svx = ivx - omega * cy
            svy = ivy + omega * cx
        fx, fy, tq, _ = _body_contact(
            delta,
            nx,
            ny,
            gr[i, G_VX] - svx,
            gr[i, G_VY] - svy,
            gr[i, G_W],
            lever,
            cp,
            GRAIN_INTRUDER,
            clamp,
            model,
        )
        frc[FX, i] += fx
        frc[FY, i] += fy
        frc[TQ, i] += tq
        if delta / rad > wmax:
            wmax = delta / rad
            wi = i
        # reaction on the intruder, applied at the contact point
        bx = -fx
        by = -fy
        acc[A_FX] += bx
        acc[A_FY] += by
        btq = cx * by - cy * bx
        acc[A_TQ] += btq
        acc[A_N] += 1.0
        sfx += bx
        sfy += by
        stq += btq
        top = cy > scale or (cy >= -scale and ny > 0.0)
        if top:
            acc[A_FX_TOP] += bx
            acc[A_FY_TOP] += by
            acc[A_N_TOP] += 1.0
        else:
            acc[A_FX_BOT] += bx
            acc[A_FY_BOT] += by
            acc[A_N_BOT] += 1.0
        f = int(prims[k, 7])
        faces[f, P_FX] += bx
        faces[f, P_FY] += by
        faces[f, P_N] += 1.0
        phi = math.atan2(cy, cx)
        b = int((phi + math.pi) * (nbins / (2.0 * math.pi)))
        if b >= nbins:
            b = nbins - 1
        elif b < 0:
            b = 0
        prof[b, P_FX] += bx
        prof[b, P_FY] += by
        prof[b, P_N] += 1.0
    ist[I_FX] = sfx
    ist[I_FY] = sfy
    ist[I_TQ] = stq
    return wmax, wi


@nb.njit(cache=True)
def compute_forces(
    gr, frc, pairs, seg, buf, wl, ilist, prims, ist, n, nm, bnd, cp, opt, par, acc, faces,
    prof, excess, diag,
):  # fmt: skip
    """All contact forces at the current state; returns a status code (blow-up check)."""
    pair_forces(gr, frc, pairs, seg, buf, n, nm, bnd, cp, opt, par, excess)
    wmax = 0.0
    wa = -1
    wb = -1
    if excess.max() > 0.0:
        wmax, wa, wb = worst_overlap(gr[:, G_X], gr[:, G_Y], gr[:, G_R], pairs, seg)
    if opt[OPT_WALLS] == 1:
        wv, wwi = wall_forces(gr, frc, wl, cp, opt, par)
        if wv > wmax:
            wmax = wv
            wa = wwi
            wb = -1
    if opt[OPT_INTRUDER] == 1:
        acc[A_STEPS] += 1.0
        iv, iwi = intruder_forces(gr, frc, ilist, prims, ist, cp, opt, acc, faces, prof)
        if iv > wmax:
            wmax = iv
            wa = iwi
            wb = -2
    if wmax > par[PAR_MAX_OVERLAP]:
        diag[D_I] = wa
        diag[D_J] = wb
        diag[D_VALUE] = wmax
        return OVERLAP_BLOWUP
    return OK


@nb.njit(cache=True, parallel=True)
def _kicks_drift(gr, frc, ref, n, dt, g, nchunk, disp, vmax2, bad, finish, start):
    """The velocity-Verlet passes over the grains, with the forces in ``frc``.

    ``finish``: the second half kick of the last step, flagging in ``bad`` the first grain per
    chunk with a non-finite or runaway synchronised speed. ``start``: the first half kick of
    the next step and the drift, with the per-chunk max squared displacement since the list
    build in ``disp``. Both at once is one memory pass doing the same operations in the same
    order as two, so a run is bitwise the same however it is split into :func:`advance` calls.
    """
    half = 0.5 * dt
    bounds = chunk_bounds(n, nchunk)
    for ch in nb.prange(nchunk):
        dmax = 0.0
        flag = -1
        for i in range(bounds[ch], bounds[ch + 1]):
            inv_m = gr[i, G_INV_M]
            inv_i = gr[i, G_INV_I]
            vxi = gr[i, G_VX]
            vyi = gr[i, G_VY]
            wsp = gr[i, G_W]
            if finish:
                vxi = vxi + half * frc[FX, i] * inv_m
                vyi = vyi + half * (frc[FY, i] * inv_m - g)
                wsp = wsp + half * frc[TQ, i] * inv_i
                s2 = vxi * vxi + vyi * vyi
                if not (s2 <= vmax2) and flag < 0:
                    flag = i
            if start:
                vxi = vxi + half * frc[FX, i] * inv_m
                vyi = vyi + half * (frc[FY, i] * inv_m - g)
                wsp = wsp + half * frc[TQ, i] * inv_i
            gr[i, G_VX] = vxi
            gr[i, G_VY] = vyi
            gr[i, G_W] = wsp
            if start:
                xi = gr[i, G_X] + dt * vxi
                yi = gr[i, G_Y] + dt * vyi
                gr[i, G_X] = xi
                gr[i, G_Y] = yi
                ddx = xi - ref[0, i]
                ddy = yi - ref[1, i]
                d2 = ddx * ddx + ddy * ddy
                if d2 > dmax:
                    dmax = d2
        disp[ch] = dmax
        bad[ch] = flag


@nb.njit(cache=True)
def _undo_kick_drift(gr, frc, n, dt, g):
    """Take back the drift and first half kick of a step (to report a failure in place)."""
    half = 0.5 * dt
    for i in range(n):
        gr[i, G_X] -= dt * gr[i, G_VX]
        gr[i, G_Y] -= dt * gr[i, G_VY]
        inv_m = gr[i, G_INV_M]
        gr[i, G_VX] -= half * frc[FX, i] * inv_m
        gr[i, G_VY] -= half * (frc[FY, i] * inv_m - g)
        gr[i, G_W] -= half * frc[TQ, i] * gr[i, G_INV_I]


@nb.njit(cache=True)
def _first_bad(gr, bad, diag):
    """NONFINITE with its diagnostics if a chunk flagged a grain, else OK."""
    for c in range(bad.shape[0]):
        if bad[c] >= 0:
            b = bad[c]
            diag[D_I] = b
            diag[D_J] = -1
            diag[D_VALUE] = math.sqrt(gr[b, G_VX] ** 2 + gr[b, G_VY] ** 2)
            return NONFINITE
    return OK


@nb.njit(cache=True)
def _intruder_candidates(gr, ist, stats, reach, iskin, maxdisp):
    """Rebuild the intruder's candidate list; remember where and how far grains had moved."""
    n = gr.shape[0]
    ilist = build_intruder_list(gr, n, ist[I_X], ist[I_Y], reach, iskin)
    ist[I_XREF] = ist[I_X]
    ist[I_YREF] = ist[I_Y]
    ist[I_DISP0] = maxdisp
    stats[S_INTRUDER_REBUILDS] += 1
    return ilist


@nb.njit(cache=True)
def _fail(status, step, diag, ids):
    """Record the failing step and turn memory indices into original grain ids."""
    diag[D_STEP] = step
    diag[D_I] = ids[int(diag[D_I])] if diag[D_I] >= 0 else -1
    if diag[D_J] >= 0:
        diag[D_J] = ids[int(diag[D_J])]
    return status


@nb.njit(cache=True, parallel=True)
def copy_rows(dyn, prop, gr, n, nchunk, into_rows):
    """Copy the structure-of-arrays state into the engine's per-grain rows (``into_rows``) or
    back (prop too: a re-sort permutes it)."""
    bounds = chunk_bounds(n, nchunk)
    for ch in nb.prange(nchunk):
        for i in range(bounds[ch], bounds[ch + 1]):
            for f in range(N_G):
                if into_rows:
                    gr[i, f] = dyn[f, i] if f < N_DYN else prop[f - N_DYN, i]
                elif f < N_DYN:
                    dyn[f, i] = gr[i, f]
                else:
                    prop[f - N_DYN, i] = gr[i, f]


@nb.njit(cache=True)
def advance(
    dyn, prop, gr, fz, frc, ids, ref, pairs, seg, buf, prims, ist, cp, opt, par, acc, faces,
    prof, stats, diag, nsteps, init, mpar,
):  # fmt: skip
    """Run up to ``nsteps`` steps (see the module docstring for the order).

    The loop works on ``gr``, loaded from ``dyn`` and ``prop`` at the start and stored back
    before returning; ``fz`` holds the frozen-far-field rows (permuted with ``gr``).
    ``init`` rebuilds the lists and computes the forces first (needed after any change of
    the state from outside). Returns ``(status, steps_done, pairs)``; ``pairs`` may be a new,
    larger array. On a blow-up the state is left at the failing step and ``diag`` describes it.
    ``mpar`` holds the intruder's motion parameters (:mod:`.motion`).
    """
    n = gr.shape[0]
    nchunk = buf.shape[0]
    copy_rows(dyn, prop, gr, n, nchunk, True)
    status, done, pairs = _steps(
        gr, fz, frc, ids, ref, pairs, seg, buf, prims, ist, cp, opt, par, acc, faces, prof,
        stats, diag, nsteps, init, mpar,
    )  # fmt: skip
    copy_rows(dyn, prop, gr, n, nchunk, False)
    return status, done, pairs


@nb.njit(cache=True)
def _rebuild(gr, fz, frc, ids, ref, pairs, seg, ist, cp, opt, par, stats, freeze, recheck,
             work, iwork):  # fmt: skip
    """Grain-list rebuild: the live one, or the frozen far field's partitioned one (with a
    freeze check when ``freeze``; every frozen grain rechecked when ``recheck``, after a change
    from outside). Returns ``(pairs, nm, bnd)``."""
    n = gr.shape[0]
    nchunk = seg.shape[0]
    stats[S_REBUILDS] += 1
    if opt[OPT_FROZEN] == 0:
        pairs = rebuild_grain_list(gr, ids, ref, n, par[PAR_R_MAX], par[PAR_SKIN], pairs, seg,
                                   nchunk)  # fmt: skip
        return pairs, n, np.empty(0, dtype=np.int64)
    first = stats[S_FREEZE_CHECKS] == 0
    interval = (stats[S_STEPS] - stats[S_LAST_FREEZE]) * par[PAR_DT]
    if freeze:
        stats[S_FREEZE_CHECKS] += 1
        stats[S_LAST_FREEZE] = stats[S_STEPS]
    # no intruder: no distance rule
    radius = par[PAR_FZ_RADIUS] + 2.0 * par[PAR_ISKIN] if opt[OPT_INTRUDER] == 1 else 0.0
    pairs, nm, bnd, frozen_now = farfield.rebuild_frozen(
        gr, fz, frc, ids, ref, n, pairs, seg, nchunk, cp, opt[OPT_CLAMP] == 1,
        opt[OPT_WALLS] == 1, par[PAR_WIDTH], par[PAR_G], par[PAR_R_MAX], par[PAR_SKIN],
        ist[I_X], ist[I_Y], radius, par[PAR_FZ_SPEED], par[PAR_FZ_WAKE], freeze, interval,
        first, recheck, work, iwork,
    )  # fmt: skip
    stats[S_FREEZES] += frozen_now
    stats[S_NM] = nm
    return pairs, nm, bnd


@nb.njit(cache=True)
def _relist(gr, fz, frc, ids, ref, pairs, seg, ist, cp, opt, par, stats, freeze, work, iwork,
            wl, ilist):  # fmt: skip
    """A grain-list rebuild (:func:`_rebuild`) and the wall and intruder candidate lists that
    depend on it. Returns ``(pairs, nm, bnd, wl, ilist)``."""
    pairs, nm, bnd = _rebuild(gr, fz, frc, ids, ref, pairs, seg, ist, cp, opt, par, stats,
                              freeze, False, work, iwork)  # fmt: skip
    if opt[OPT_WALLS] == 1:
        wl = wall_candidates(gr, nm, par[PAR_WIDTH], par[PAR_SKIN])
    if opt[OPT_INTRUDER] == 1:
        ilist = _intruder_candidates(gr, ist, stats, par[PAR_IREACH], par[PAR_ISKIN], 0.0)
    return pairs, nm, bnd, wl, ilist


@nb.njit(cache=True)
def _steps(
    gr, fz, frc, ids, ref, pairs, seg, buf, prims, ist, cp, opt, par, acc, faces, prof,
    stats, diag, nsteps, init, mpar,
):  # fmt: skip
    """The step loop of :func:`advance`, on the working copy ``gr``.

    With the frozen far field (``opt[OPT_FROZEN]``), three things are added to the order of
    the module docstring, all in :mod:`.farfield`: a freeze check at a rebuild every
    ``PAR_FZ_EVERY`` steps; before the forces, frozen grains near the intruder are woken at
    its candidate rebuild; after the forces, frozen grains whose net force departed from
    their reference are woken, and then the lists and forces of that step are redone (the
    intruder's accumulators restored first) before the second half kick.
    """
    n = gr.shape[0]
    nchunk = buf.shape[0]
    dt = par[PAR_DT]
    g = par[PAR_G]
    skin = par[PAR_SKIN]
    iskin = par[PAR_ISKIN]
    reach = par[PAR_IREACH]
    width = par[PAR_WIDTH]
    vmax2 = par[PAR_MAX_SPEED] ** 2
    has_intruder = opt[OPT_INTRUDER] == 1
    has_walls = opt[OPT_WALLS] == 1
    frozen = opt[OPT_FROZEN] == 1
    every = int(par[PAR_FZ_EVERY])
    wake_radius = par[PAR_FZ_RADIUS] + iskin
    wake_fraction = par[PAR_FZ_WAKE]
    excess = np.zeros(nchunk)
    disp = np.zeros(nchunk)
    bad = np.full(nchunk, -1, dtype=np.int64)
    ilist = np.empty(0, dtype=np.int64)
    wl = np.empty(0, dtype=np.int64)
    bnd = np.empty(0, dtype=np.int64)
    saved = np.empty(0)
    nm = int(stats[S_NM]) if frozen else n
    # scratch of the partitioned re-sort, reused by every rebuild of this call
    work = np.empty((n if frozen else 0, N_G + N_FZ + 1))
    iwork = np.empty((3, n if frozen else 0), dtype=np.int64)
    maxdisp = 0.0
    if init:
        pairs, nm, bnd = _rebuild(gr, fz, frc, ids, ref, pairs, seg, ist, cp, opt, par, stats,
                                  False, True, work, iwork)  # fmt: skip
    else:
        for i in range(n):
            ddx = gr[i, G_X] - ref[0, i]
            ddy = gr[i, G_Y] - ref[1, i]
            maxdisp = max(maxdisp, math.sqrt(ddx * ddx + ddy * ddy))
        if frozen:
            bnd = farfield.boundary_list(pairs, seg, n, nm)
    if has_walls:
        wl = wall_candidates(gr, nm, width, skin)
    if has_intruder:
        ilist = _intruder_candidates(gr, ist, stats, reach, iskin, maxdisp)
    if init:
        # forces of the current state, nothing else
        status = compute_forces(
            gr, frc, pairs, seg, buf, wl, ilist, prims, ist, n, nm, bnd, cp, opt, par, acc,
            faces, prof, excess, diag,
        )  # fmt: skip
        if status != OK:
            return _fail(status, 0, diag, ids), 0, pairs
        if frozen:
            farfield.wake_check(frc, fz, bnd, wake_fraction)  # takes pending references
    # the second half kick of a step is fused with the first of the next (pending)
    pending = False
    for step in range(nsteps):
        if pending:
            _kicks_drift(gr, frc, ref, nm, dt, g, nchunk, disp, vmax2, bad, True, True)
            status = _first_bad(gr, bad, diag)
            if status != OK:
                _undo_kick_drift(gr, frc, nm, dt, g)
                return _fail(status, step, diag, ids), step, pairs
        else:
            _kicks_drift(gr, frc, ref, nm, dt, g, nchunk, disp, vmax2, bad, False, True)
        intruder_first_half(ist, mpar, dt, g)
        maxdisp = math.sqrt(disp.max())
        freeze_due = frozen and stats[S_STEPS] - stats[S_LAST_FREEZE] >= every
        relisted = False
        if 2.0 * maxdisp > skin or freeze_due:
            pairs, nm, bnd, wl, ilist = _relist(gr, fz, frc, ids, ref, pairs, seg, ist, cp, opt,
                                                par, stats, freeze_due, work, iwork, wl, ilist)
            # fmt: skip
            maxdisp = 0.0
            relisted = has_intruder
        elif has_intruder:
            moved = math.hypot(ist[I_X] - ist[I_XREF], ist[I_Y] - ist[I_YREF])
            if moved + maxdisp + ist[I_DISP0] > iskin:
                ilist = _intruder_candidates(gr, ist, stats, reach, iskin, maxdisp)
                relisted = True
        if frozen and relisted:
            # the candidate list was just rebuilt: wake what the intruder approaches
            woke = farfield.wake_near(gr, fz, n, nm, ist[I_X], ist[I_Y], wake_radius)
            if woke > 0:
                stats[S_WAKES] += woke
                stats[S_WAKE_REBUILDS] += 1
                pairs, nm, bnd, wl, ilist = _relist(gr, fz, frc, ids, ref, pairs, seg, ist, cp,
                                                    opt, par, stats, False, work, iwork, wl,
                                                    ilist)  # fmt: skip
                maxdisp = 0.0
        if frozen:
            saved = np.concatenate((acc, faces.ravel(), prof.ravel()))
        status = compute_forces(
            gr, frc, pairs, seg, buf, wl, ilist, prims, ist, n, nm, bnd, cp, opt, par, acc,
            faces, prof, excess, diag,
        )  # fmt: skip
        if frozen and status == OK:
            woke = farfield.wake_check(frc, fz, bnd, wake_fraction)
            while woke > 0:
                stats[S_WAKES] += woke
                stats[S_WAKE_REBUILDS] += 1
                _restore(saved, acc, faces, prof)
                pairs, nm, bnd, wl, ilist = _relist(gr, fz, frc, ids, ref, pairs, seg, ist, cp,
                                                    opt, par, stats, False, work, iwork, wl,
                                                    ilist)  # fmt: skip
                maxdisp = 0.0
                status = compute_forces(
                    gr, frc, pairs, seg, buf, wl, ilist, prims, ist, n, nm, bnd, cp, opt, par,
                    acc, faces, prof, excess, diag,
                )  # fmt: skip
                if status != OK:
                    break
                woke = farfield.wake_check(frc, fz, bnd, wake_fraction)
        stats[S_STEPS] += 1
        stats[S_MOVING_SUM] += nm
        intruder_second_half(ist, mpar, dt, g)
        if status != OK:
            _kicks_drift(gr, frc, ref, nm, dt, g, nchunk, disp, vmax2, bad, True, False)
            return _fail(status, step + 1, diag, ids), step + 1, pairs
        pending = True
    if pending:
        _kicks_drift(gr, frc, ref, nm, dt, g, nchunk, disp, vmax2, bad, True, False)
        status = _first_bad(gr, bad, diag)
        if status != OK:
            return _fail(status, nsteps, diag, ids), nsteps, pairs
    stats[S_CAPACITY] = pairs.shape[1]
    stats[S_NM] = nm
    return OK, nsteps, pairs


@nb.njit(cache=True)
def _restore(saved, acc, faces, prof):
    """Put back the intruder accumulators saved before a force evaluation that is redone."""
    na = acc.shape[0]
    nf = faces.size
    acc[:] = saved[:na]
    faces.ravel()[:] = saved[na : na + nf]
    prof.ravel()[:] = saved[na + nf :]
