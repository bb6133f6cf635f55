"""Coarse-graining (CG) kernels: grains, their contacts and their boundary contacts spread onto
a grid, the sums behind :mod:`graindrag.measure.cg`.

The method is that of Goldhirsch (Granular Matter 12, 2010) and Weinhart et al. (Granular
Matter 14, 2012), as in MercuryCG:

* a grain ``i`` adds ``m_i phi(r - r_i)`` to the density, ``m_i v_i phi`` to the momentum and
  ``m_i v_i v_i phi`` to the momentum flux (``phi`` the CG function);
* a contact between grains i and j with force ``f`` on i and branch ``b = r_i - r_j`` adds
  ``-f (x) b`` spread along the branch, ``-f_a b_b int_0^1 phi(r - r_i + s b) ds``, to the
  contact stress (tension positive; first index the force, second the branch);
* a contact of grain i with a wall or the intruder at contact point ``c`` adds the same with
  ``b = r_i - c`` (the line from the centre to the contact point), and, for the intruder, the
  force on the grain ``f phi(r - c)`` to the boundary force density, so that
  ``div(sigma) + t_body + rho g = d(rho v)/dt + div(rho v v)`` holds field by field.

The CG function is sampled at the grid nodes (cell centres), not integrated over cells, and
every deposit is normalised by its sum over the (unbounded) node lattice: a grain whose
support lies inside the grid adds exactly its mass to ``sum(density) * h**2``, and a contact
exactly ``-f (x) b`` to the summed stress (to round-off). Line integrals use Gauss-Legendre
points along the branch, 3 to 8 of them as the branch is long against the cut-off.

Kinds: :data:`LUCY`, ``(1 + 3q)(1 - q)^3`` with ``q = r / c`` and cut-off ``c = 2 w``
(MercuryCG's convention), and :data:`GAUSS`, ``exp(-r^2 / 2 w^2)`` cut at ``c = 3 w``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import layout as lay
from .body import outline_contact
from .contact import (
    GAMMA_T,
    GRAIN_GRAIN,
    GRAIN_INTRUDER,
    GRAIN_WALL,
    KAPPA,
    MU,
    SIGMA,
    SPRING,
    normal_force,
)
from .pair import N_PV, PV_DX, PV_DY, PV_RI, PV_RJ, PV_RW, PV_VX, PV_VY, pair_contact
from .spring import body_force, history_of, spring_force
from .verlet import last_step_velocity
from .walls import wall_geometry

LUCY = 0
GAUSS = 1
#: Cut-off of each kind in units of the width w.
CUTOFF = (2.0, 3.0)

# Rows of the CG sums (one grid each; flat (ny * nx) per row)
CG_MASS = 0  # m phi
CG_PX = 1  # m v_x phi
CG_PY = 2
CG_KXX = 3  # m v_x v_x phi (momentum flux, lab frame)
CG_KXY = 4
CG_KYY = 5
CG_AREA = 6  # pi r^2 phi (packing fraction)
CG_NUM = 7  # phi (number density)
CG_CXX = 8  # -f_x b_x along the branch (contact stress)
CG_CXY = 9  # -f_x b_y
CG_CYX = 10  # -f_y b_x
CG_CYY = 11  # -f_y b_y
CG_BX = 12  # force of the intruder on grains, at the contact point (boundary force density)
CG_BY = 13
N_CG = 14

# Gauss-Legendre points and weights on [0, 1], rows for 3 ... 8 points.
_GL_MAX = 8
GL_S = np.zeros((_GL_MAX + 1, _GL_MAX))
GL_W = np.zeros((_GL_MAX + 1, _GL_MAX))
for _n in range(1, _GL_MAX + 1):
    _x, _w = np.polynomial.legendre.leggauss(_n)
    GL_S[_n, :_n] = 0.5 * (_x + 1.0)
    GL_W[_n, :_n] = 0.5 * _w


@nb.njit(cache=True, inline="always")
def cg_weight(r2: float, cut: float, kind: int, inv_w2: float) -> float:
    """Unnormalised CG function at squared distance ``r2`` (0 beyond the cut-off)."""
    if r2 >= cut * cut:
        return 0.0
    if kind == LUCY:
        q = math.sqrt(r2) / cut
        a = 1.0 - q
        return (1.0 + 3.0 * q) * a * a * a
    return math.exp(-0.5 * r2 * inv_w2)


@nb.njit(cache=True)
def node_weights(px, py, gx0, gy0, h, nx, ny, cut, kind, inv_w2, wbuf, ibuf):
    """Normalised weights of the point ``(px, py)`` on the grid nodes inside the grid.

    Node ``(kx, ky)`` sits at ``(gx0 + (kx + 1/2) h, gy0 + (ky + 1/2) h)``. The weights are
    divided by the sum over all lattice nodes in reach (inside the grid or not) times ``h^2``,
    so they integrate to one. Writes ``wbuf[:m]``, flat indices ``ibuf[:m]``; returns ``m``.
    """
    kx0 = int(math.ceil((px - cut - gx0) / h - 0.5))
    kx1 = int(math.floor((px + cut - gx0) / h - 0.5))
    ky0 = int(math.ceil((py - cut - gy0) / h - 0.5))
    ky1 = int(math.floor((py + cut - gy0) / h - 0.5))
    if kx1 < 0 or ky1 < 0 or kx0 >= nx or ky0 >= ny:
        return 0
    total = 0.0
    m = 0
    for ky in range(ky0, ky1 + 1):
        dy = gy0 + (ky + 0.5) * h - py
        for kx in range(kx0, kx1 + 1):
            dx = gx0 + (kx + 0.5) * h - px
            wgt = cg_weight(dx * dx + dy * dy, cut, kind, inv_w2)
            if wgt == 0.0:
                continue
            total += wgt
            if kx >= 0 and kx < nx and ky >= 0 and ky < ny:
                wbuf[m] = wgt
                ibuf[m] = ky * nx + kx
                m += 1
    if total == 0.0:
        return 0
    norm = 1.0 / (total * h * h)
    for k in range(m):
        wbuf[k] *= norm
    return m


@nb.njit(cache=True)
def deposit(grid, row0, vals, nval, px, py, gx0, gy0, h, cut, kind, inv_w2, wbuf, ibuf):
    """Add ``vals[:nval] * weight`` to rows ``row0 ...`` of ``grid`` about ``(px, py)``."""
    ny, nx = grid.shape[1], grid.shape[2]
    m = node_weights(px, py, gx0, gy0, h, nx, ny, cut, kind, inv_w2, wbuf, ibuf)
    flat = grid.reshape(grid.shape[0], ny * nx)
    for k in range(m):
        idx = ibuf[k]
        wgt = wbuf[k]
        for v in range(nval):
            flat[row0 + v, idx] += vals[v] * wgt


@nb.njit(cache=True)
def deposit_line(grid, fx, fy, ax, ay, bx, by, gx0, gy0, h, cut, kind, inv_w2, wbuf, ibuf, vals):
    """Contact stress ``-f (x) (a - b)`` of force ``f`` on the body at ``a``, along a -> b."""
    ny, nx = grid.shape[1], grid.shape[2]
    lo_x = min(ax, bx) - cut
    hi_x = max(ax, bx) + cut
    lo_y = min(ay, by) - cut
    hi_y = max(ay, by) + cut
    if hi_x < gx0 or hi_y < gy0 or lo_x > gx0 + nx * h or lo_y > gy0 + ny * h:
        return
    brx = ax - bx
    bry = ay - by
    length = math.sqrt(brx * brx + bry * bry)
    npt = min(_GL_MAX, max(3, int(math.ceil(3.0 * length / cut)) + 1))
    for q in range(npt):
        s = GL_S[npt, q]
        wq = GL_W[npt, q]
        vals[0] = -fx * brx * wq
        vals[1] = -fx * bry * wq
        vals[2] = -fy * brx * wq
        vals[3] = -fy * bry * wq
        deposit(grid, CG_CXX, vals, 4, ax - s * brx, ay - s * bry, gx0, gy0, h, cut, kind,
                inv_w2, wbuf, ibuf)  # fmt: skip


@nb.njit(cache=True)
def cg_sample(dyn, prop, frc, fz, cp, opt, par, prims, ist, ox, oy, gx0, gy0, h, cut, kind,
              inv_w2, grid, ids, hkey, hval, hoff, bhist, bprims, boff, bist,
              breach):  # fmt: skip
    """One CG snapshot of the state, added to ``grid`` (N_CG, ny, nx); returns grains seen.

    The grid's lower-left corner is ``(ox + gx0, oy + gy0)``. Contact forces are evaluated at
    the current positions with the half-step velocities ``v - dt/2 (F/m - g e_y)`` (and the
    same for the spin), so they are the forces the engine applied in its last step; the
    kinetic sums use the synchronised velocities. Frozen grains (frozen far field) are at rest.
    With the spring law the tangential forces come from the springs the last step stored
    (``ids``, ``hkey``, ``hval``, ``hoff``, ``bhist``: :class:`.system.SystemArrays`). The
    further bodies (``bprims``, ``boff``, ``bist``, ``breach``: :mod:`.bodies`) are bodies
    like the first.
    """
    n = dyn.shape[1]
    ny, nx = grid.shape[1], grid.shape[2]
    dt = par[lay.PAR_DT]
    grav = par[lay.PAR_G]
    width = par[lay.PAR_WIDTH]
    clamp = opt[lay.OPT_CLAMP] == 1
    model = opt[lay.OPT_FRICTION]
    x0 = ox + gx0
    y0 = oy + gy0
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, prop[lay.RAD, i])
    reach = cut + 2.0 * rmax
    xlo = x0 - reach
    xhi = x0 + nx * h + reach
    ylo = y0 - reach
    yhi = y0 + ny * h + reach
    sel = np.empty(n, dtype=np.int64)
    ns = 0
    for i in range(n):
        x = dyn[lay.X, i]
        y = dyn[lay.Y, i]
        if x >= xlo and x <= xhi and y >= ylo and y <= yhi:
            sel[ns] = i
            ns += 1
    nsup = int(2.0 * cut / h) + 3
    wbuf = np.empty(nsup * nsup)
    ibuf = np.empty(nsup * nsup, dtype=np.int64)
    vals = np.empty(8)
    # the velocities of the last step's force evaluation
    vh = np.empty((3, ns))
    for a in range(ns):
        vh[0, a], vh[1, a], vh[2, a] = last_step_velocity(dyn, prop, frc, fz, sel[a], dt, grav)
    # grains: mass, momentum, momentum flux, area, number
    for a in range(ns):
        i = sel[a]
        m = 1.0 / prop[lay.INV_M, i]
        vx = dyn[lay.VX, i]
        vy = dyn[lay.VY, i]
        r = prop[lay.RAD, i]
        vals[0] = m
        vals[1] = m * vx
        vals[2] = m * vy
        vals[3] = m * vx * vx
        vals[4] = m * vx * vy
        vals[5] = m * vy * vy
        vals[6] = math.pi * r * r
        vals[7] = 1.0
        deposit(grid, CG_MASS, vals, 8, dyn[lay.X, i] - x0, dyn[lay.Y, i] - y0, 0.0, 0.0, h,
                cut, kind, inv_w2, wbuf, ibuf)  # fmt: skip
    # grain-grain contacts through a cell list of the selection
    cs = 2.0 * rmax
    ncx = int((xhi - xlo) / cs) + 1
    ncy = int((yhi - ylo) / cs) + 1
    head = -np.ones(ncx * ncy, dtype=np.int64)
    nxt = np.empty(ns, dtype=np.int64)
    for a in range(ns):
        i = sel[a]
        cx = min(int((dyn[lay.X, i] - xlo) / cs), ncx - 1)
        cy = min(int((dyn[lay.Y, i] - ylo) / cs), ncy - 1)
        c = cy * ncx + cx
        nxt[a] = head[c]
        head[c] = a
    pv = np.empty((N_PV, 1))
    kappa = cp[GRAIN_GRAIN, KAPPA]
    sigma = cp[GRAIN_GRAIN, SIGMA]
    mu = cp[GRAIN_GRAIN, MU]
    gamma_t = cp[GRAIN_GRAIN, GAMMA_T]
    for a in range(ns):
        i = sel[a]
        xi = dyn[lay.X, i]
        yi = dyn[lay.Y, i]
        ri = prop[lay.RAD, i]
        cx = min(int((xi - xlo) / cs), ncx - 1)
        cy = min(int((yi - ylo) / cs), ncy - 1)
        for ddy in range(-1, 2):
            qy = cy + ddy
            if qy < 0 or qy >= ncy:
                continue
            for ddx in range(-1, 2):
                qx = cx + ddx
                if qx < 0 or qx >= ncx:
                    continue
                b = head[qy * ncx + qx]
                while b >= 0:
                    if b > a:
                        j = sel[b]
                        dx = xi - dyn[lay.X, j]
                        dy = yi - dyn[lay.Y, j]
                        rj = prop[lay.RAD, j]
                        s = ri + rj
                        if dx * dx + dy * dy < s * s and model == SPRING:
                            dist = math.sqrt(dx * dx + dy * dy)
                            nx = dx / dist
                            ny = dy / dist
                            delta = s - dist
                            vrx = vh[0, a] - vh[0, b]
                            vry = vh[1, a] - vh[1, b]
                            lever = dist / s  # the engine's lever arm ratio r_ij / (r_i + r_j)
                            vt = -vrx * ny + vry * nx - lever * (ri * vh[2, a] + rj * vh[2, b])
                            fn = normal_force(delta, vrx * nx + vry * ny, kappa, sigma, clamp)
                            hx, hy = history_of(hkey, hval, hoff, ids[i], ids[j])
                            ft = spring_force(fn, math.sqrt(delta), vt, hx, hy, -ny, nx, cp,
                                              GRAIN_GRAIN)  # fmt: skip
                            deposit_line(grid, fn * nx - ft * ny, fn * ny + ft * nx, xi - x0,
                                         yi - y0, xi - dx - x0, yi - dy - y0, 0.0, 0.0, h, cut,
                                         kind, inv_w2, wbuf, ibuf, vals)  # fmt: skip
                        elif dx * dx + dy * dy < s * s:
                            pv[PV_DX, 0] = dx
                            pv[PV_DY, 0] = dy
                            pv[PV_RI, 0] = ri
                            pv[PV_RJ, 0] = rj
                            pv[PV_VX, 0] = vh[0, a] - vh[0, b]
                            pv[PV_VY, 0] = vh[1, a] - vh[1, b]
                            pv[PV_RW, 0] = ri * vh[2, a] + rj * vh[2, b]
                            _, fx, fy, _ = pair_contact(pv, 0, kappa, sigma, mu, gamma_t,
                                                        clamp, model)  # fmt: skip
                            deposit_line(grid, fx, fy, xi - x0, yi - y0, xi - dx - x0,
                                         yi - dy - y0, 0.0, 0.0, h, cut, kind, inv_w2, wbuf,
                                         ibuf, vals)  # fmt: skip
                    b = nxt[b]
    # walls: floor at y = 0, walls at x = 0 and x = width
    if opt[lay.OPT_WALLS] == 1:
        for a in range(ns):
            i = sel[a]
            xi = dyn[lay.X, i]
            yi = dyn[lay.Y, i]
            ri = prop[lay.RAD, i]
            for side in range(3):
                gap, wnx, wny, px, py = wall_geometry(side, xi, yi, width)
                delta = ri - gap
                if delta <= 0.0:
                    continue
                fx, fy, _ = body_force(
                    delta, wnx, wny, vh[0, a], vh[1, a], vh[2, a], max(gap, 0.0), cp, GRAIN_WALL,
                    clamp, model, bhist, ids[i], side,
                )  # fmt: skip
                deposit_line(grid, fx, fy, xi - x0, yi - y0, px - x0, py - y0, 0.0, 0.0, h,
                             cut, kind, inv_w2, wbuf, ibuf, vals)  # fmt: skip
    # the bodies: contact stress along centre -> contact point, and the boundary force
    if opt[lay.OPT_INTRUDER] == 1:
        reach = par[lay.PAR_IREACH]
        _body_deposits(dyn, prop, vh, sel, ns, cp, clamp, model, prims, ist, reach, x0, y0, h,
                       cut, kind, inv_w2, grid, wbuf, ibuf, vals, ids, bhist)  # fmt: skip
        for b in range(bist.shape[0]):
            _body_deposits(dyn, prop, vh, sel, ns, cp, clamp, model,
                           bprims[boff[b] : boff[b + 1]], bist[b], breach[b], x0, y0, h, cut,
                           kind, inv_w2, grid, wbuf, ibuf, vals, ids, bhist)  # fmt: skip
    return ns


@nb.njit(cache=True)
def _body_deposits(dyn, prop, vh, sel, ns, cp, clamp, model, prims, ist, ireach, x0, y0, h, cut,
                   kind, inv_w2, grid, wbuf, ibuf, vals, ids, bhist):  # fmt: skip
    """Deposit the contacts of the selected grains with one body (outline ``prims``, state
    ``ist``, bounding radius ``ireach``): the contact stress along each grain's centre ->
    contact point line and the boundary force at the contact point."""
    ix = ist[lay.I_X]
    iy = ist[lay.I_Y]
    angle = ist[lay.I_ANGLE]
    ca = math.cos(angle)
    sa = math.sin(angle)
    for a in range(ns):
        i = sel[a]
        px = dyn[lay.X, i] - ix
        py = dyn[lay.Y, i] - iy
        ri = prop[lay.RAD, i]
        if px * px + py * py > (ireach + ri) * (ireach + ri):
            continue
        delta, fx, fy, _, ccx, ccy, _, _ = outline_contact(
            prims, px, py, ca, sa, angle != 0.0, ri, vh[0, a], vh[1, a], vh[2, a],
            ist[lay.I_VX], ist[lay.I_VY], ist[lay.I_OMEGA], cp, clamp, model,
        )  # fmt: skip
        if delta <= 0.0:
            continue
        if model == SPRING:  # the tangential force of the stored spring, slot 3
            sd = ri - delta
            bx = px - ccx
            by = py - ccy
            norm = math.sqrt(bx * bx + by * by)
            sgn = 1.0 if sd >= 0.0 else -1.0
            inx = sgn * bx / max(norm, 1e-300)
            iny = sgn * by / max(norm, 1e-300)
            omega = ist[lay.I_OMEGA]
            svx = ist[lay.I_VX] - omega * ccy
            svy = ist[lay.I_VY] + omega * ccx
            fx, fy, _ = body_force(
                delta, inx, iny, vh[0, a] - svx, vh[1, a] - svy, vh[2, a], max(sd, 0.0), cp,
                GRAIN_INTRUDER, clamp, model, bhist, ids[i], 3,
            )  # fmt: skip
        deposit_line(
            grid, fx, fy, px + ix - x0, py + iy - y0, ccx + ix - x0, ccy + iy - y0, 0.0, 0.0,
            h, cut, kind, inv_w2, wbuf, ibuf, vals,
        )  # fmt: skip
        vals[0] = fx
        vals[1] = fy
        deposit(grid, CG_BX, vals, 2, ccx + ix - x0, ccy + iy - y0, 0.0, 0.0, h, cut, kind,
                inv_w2, wbuf, ibuf)  # fmt: skip


@nb.njit(cache=True)
def cg_area(dyn, prop, x0, y0, h, cut, kind, inv_w2, grid):
    """Add the CG area fraction of every grain to ``grid`` (1, ny, nx), corner ``(x0, y0)``."""
    n = dyn.shape[1]
    ny, nx = grid.shape[1], grid.shape[2]
    nsup = int(2.0 * cut / h) + 3
    wbuf = np.empty(nsup * nsup)
    ibuf = np.empty(nsup * nsup, dtype=np.int64)
    vals = np.empty(1)
    for i in range(n):
        px = dyn[lay.X, i] - x0
        py = dyn[lay.Y, i] - y0
        if px < -cut or py < -cut or px > nx * h + cut or py > ny * h + cut:
            continue
        r = prop[lay.RAD, i]
        vals[0] = math.pi * r * r
        deposit(grid, 0, vals, 1, px, py, 0.0, 0.0, h, cut, kind, inv_w2, wbuf, ibuf)
