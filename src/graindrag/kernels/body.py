"""Contacts of grains with the intruder and the measurements they feed, written once.

:func:`outline_contact` gives a grain's contact with the intruder outline (turned by its
angle) and :func:`record_reaction` adds the reaction of one contact to the intruder's
accumulators (net force and torque, top/bottom halves, faces, angular bins). The CPU engine's
:func:`intruder_forces` loops over the candidate grains; the CUDA engine compiles the same two
helpers for the device (:func:`graindrag.kernels.cuda.device.device`).

A contact is on the top half when its contact point lies above the horizontal line through
the reference point (on the line: by the direction of the grain, e.g. a flat bottom face).
Angular bins cover phi in [-pi, pi), phi = atan2 of the contact point about the reference
point, 0 at the leading point for motion along +x, counter-clockwise.
"""

from __future__ import annotations

import math

import numba as nb

from . import layout as lay
from .contact import GRAIN_INTRUDER, body_contact
from .geometry import closest_point


@nb.njit(cache=True, inline="always")
def outline_contact(prims, px, py, ca, sa, rotated, rad, vxi, vyi, wsp, ivx, ivy, omega, cp,
                    clamp, model):  # fmt: skip
    """Contact of a grain at ``(px, py)`` from the reference point with the intruder.

    The outline ``prims`` is turned by the angle of cosine ``ca`` and sine ``sa`` (when
    ``rotated``): the grain's offset is turned into the body frame for :func:`closest_point`
    and the contact point and normal back. The body moves at ``(ivx, ivy)`` and spins at
    ``omega``, so its surface velocity includes ``omega x r``. Returns ``(delta, fx, fy, tq,
    cx, cy, ny, k)``: the overlap (no contact and zero force when <= 0), the force and torque
    on the grain, the contact point about the reference point, the normal's y component and
    the outline primitive.
    """
    if rotated:
        cx, cy, nx, ny, sd, k = closest_point(prims, ca * px + sa * py, ca * py - sa * px)
        cx, cy = ca * cx - sa * cy, sa * cx + ca * cy
        nx, ny = ca * nx - sa * ny, sa * nx + ca * ny
    else:
        cx, cy, nx, ny, sd, k = closest_point(prims, px, py)
    delta = rad - sd
    if delta <= 0.0:
        return delta, 0.0, 0.0, 0.0, cx, cy, ny, k
    svx = ivx
    svy = ivy
    if omega != 0.0:
        svx = ivx - omega * cy
        svy = ivy + omega * cx
    fx, fy, tq, _ = body_contact(
        delta, nx, ny, vxi - svx, vyi - svy, wsp, max(sd, 0.0), cp, GRAIN_INTRUDER, clamp, model
    )
    return delta, fx, fy, tq, cx, cy, ny, k


@nb.njit(cache=True, inline="always")
def record_reaction(acc, faces, prof, face, bx, by, cx, cy, ny, scale):
    """Add the reaction ``(bx, by)`` on the intruder at contact point ``(cx, cy)`` to ``acc``,
    face row ``face`` of ``faces`` and the angular bins ``prof``; returns its torque.

    ``ny`` (the outline normal's y component) decides a contact on the line through the
    reference point; ``scale`` is the rounding margin of that line.
    """
    acc[lay.A_FX] += bx
    acc[lay.A_FY] += by
    btq = cx * by - cy * bx
    acc[lay.A_TQ] += btq
    acc[lay.A_N] += 1.0
    if cy > scale or (cy >= -scale and ny > 0.0):
        acc[lay.A_FX_TOP] += bx
        acc[lay.A_FY_TOP] += by
        acc[lay.A_N_TOP] += 1.0
    else:
        acc[lay.A_FX_BOT] += bx
        acc[lay.A_FY_BOT] += by
        acc[lay.A_N_BOT] += 1.0
    faces[face, lay.P_FX] += bx
    faces[face, lay.P_FY] += by
    faces[face, lay.P_N] += 1.0
    nbins = prof.shape[0]
    phi = math.atan2(cy, cx)
    b = int((phi + math.pi) * (nbins / (2.0 * math.pi)))
    if b >= nbins:
        b = nbins - 1
    elif b < 0:
        b = 0
    prof[b, lay.P_FX] += bx
    prof[b, lay.P_FY] += by
    prof[b, lay.P_N] += 1.0
    return btq


@nb.njit(cache=True)
def intruder_forces(gr, frc, ilist, prims, ist, cp, opt, acc, faces, prof):
    """Contacts of the candidate grains with the intruder outline; accumulate measurements.

    The force on the intruder is minus the sum of the forces it exerts on the grains
    (:func:`record_reaction`). The outline is turned by ``ist[lay.I_ANGLE]`` and spins at
    ``ist[lay.I_OMEGA]`` (:func:`outline_contact`). The force and torque of this step are also put
    in ``ist[lay.I_FX]``, ``ist[lay.I_FY]``, ``ist[lay.I_TQ]`` (for :mod:`.motion`).
    Returns the largest overlap/radius and the grain index where it occurs.
    """
    clamp = opt[lay.OPT_CLAMP] == 1
    model = opt[lay.OPT_FRICTION]
    ix = ist[lay.I_X]
    iy = ist[lay.I_Y]
    ivx = ist[lay.I_VX]
    ivy = ist[lay.I_VY]
    omega = ist[lay.I_OMEGA]
    rotated = ist[lay.I_ANGLE] != 0.0
    ca = math.cos(ist[lay.I_ANGLE])
    sa = math.sin(ist[lay.I_ANGLE])
    sfx = 0.0
    sfy = 0.0
    stq = 0.0
    wmax = 0.0
    wi = -1
    scale = 1e-12 * (1.0 + abs(ix) + abs(iy))
    for m in range(ilist.shape[0]):
        i = ilist[m]
        rad = gr[i, lay.G_R]
        delta, fx, fy, tq, cx, cy, ny, k = outline_contact(
            prims, gr[i, lay.G_X] - ix, gr[i, lay.G_Y] - iy, ca, sa, rotated, rad, gr[i, lay.G_VX],
            gr[i, lay.G_VY], gr[i, lay.G_W], ivx, ivy, omega, cp, clamp, model,
        )  # fmt: skip
        if delta <= 0.0:
            continue
        frc[lay.FX, i] += fx
        frc[lay.FY, i] += fy
        frc[lay.TQ, i] += tq
        if delta / rad > wmax:
            wmax = delta / rad
            wi = i
        # reaction on the intruder, applied at the contact point
        bx = -fx
        by = -fy
        stq += record_reaction(acc, faces, prof, int(prims[k, 7]), bx, by, cx, cy, ny, scale)
        sfx += bx
        sfy += by
    ist[lay.I_FX] = sfx
    ist[lay.I_FY] = sfy
    ist[lay.I_TQ] = stq
    return wmax, wi
