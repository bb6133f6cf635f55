"""Rigid-body motion of the intruder inside the velocity-Verlet step (Numba, plain arrays).

The step loop of :mod:`graindrag.kernels.engine` calls two functions and knows nothing of the
modes: :func:`intruder_first_half` (half kick with the forces of the last step, then drift)
where the grains drift, and :func:`intruder_second_half` (half kick with this step's forces)
right after the forces. The intruder has three degrees of freedom, x, y and the rotation
angle about its reference point (taken as its centre of mass). Each is either

* locked: it moves at its prescribed velocity (``ist[I_VX]``, ``ist[I_VY]``,
  ``ist[I_OMEGA]``), unchanged by any force; a locked dof with zero velocity stays exactly
  fixed; the ``velocity`` mode locks all three (today's prescribed drag: ``x += dt vx``
  bit for bit);
* free: velocity Verlet with the acceleration ``(F_contact + F_ext) / m - g_on g e_y`` and
  ``(T_contact + T_ext) / I``.

The contact force and torque of the current step are ``ist[I_FX]``, ``ist[I_FY]``,
``ist[I_TQ]`` (set by the engine's intruder contacts, separate from the measurement sums).
The external force of every mode is :func:`external_force`: a constant load ``F0`` plus a
zero-length spring ``k (anchor - x)`` whose far end moves at ``V_anchor``; the modes
(:mod:`graindrag.motion`) are parameter sets of that one law, so a new mode is a new entry in
the Python registry (or, for a new force law, a new branch here), never a change of the
callers.
"""

from __future__ import annotations

import numba as nb

from .layout import (
    I_ANCHOR_X,
    I_ANCHOR_Y,
    I_ANGLE,
    I_FX,
    I_FY,
    I_OMEGA,
    I_TQ,
    I_VX,
    I_VY,
    I_X,
    I_Y,
)

# Mode codes (informational for the kernel: all share one force law, see external_force).
MODE_VELOCITY = 0
MODE_FORCE = 1
MODE_SPRING = 2
MODE_FREE = 3

# Indices into the float64 motion-parameter vector ``mpar``.
MP_MODE = 0  # mode code (stored as float)
MP_INV_M = 1  # 1 / intruder mass (1/kg)
MP_INV_I = 2  # 1 / moment of inertia about the reference point (1/(kg m^2))
MP_FX = 3  # constant applied force (N)
MP_FY = 4
MP_TQ = 5  # constant applied torque (N m)
MP_K = 6  # spring stiffness (N/m), 0: no spring
MP_ANCHOR_VX = 7  # velocity of the spring's far end (m/s)
MP_ANCHOR_VY = 8
MP_GRAVITY = 9  # 1: gravity acts on the intruder, 0: not
MP_LOCK_X = 10  # 1: dof moves at its prescribed velocity, 0: free
MP_LOCK_Y = 11
MP_LOCK_R = 12
N_MPAR = 13


@nb.njit(cache=True, fastmath=False)
def external_force(ist, mpar):
    """Applied force (fx, fy) and torque on the intruder at its current state (all modes)."""
    k = mpar[MP_K]
    fx = mpar[MP_FX]
    fy = mpar[MP_FY]
    if k != 0.0:
        fx += k * (ist[I_ANCHOR_X] - ist[I_X])
        fy += k * (ist[I_ANCHOR_Y] - ist[I_Y])
    return fx, fy, mpar[MP_TQ]


@nb.njit(cache=True, fastmath=False)
def _accelerations(ist, mpar, g):
    fx, fy, tq = external_force(ist, mpar)
    inv_m = mpar[MP_INV_M]
    ax = (ist[I_FX] + fx) * inv_m
    ay = (ist[I_FY] + fy) * inv_m - mpar[MP_GRAVITY] * g
    alpha = (ist[I_TQ] + tq) * mpar[MP_INV_I]
    return ax, ay, alpha


@nb.njit(cache=True, fastmath=False)
def intruder_first_half(ist, mpar, dt, g):
    """Half kick of the free dofs with the last step's forces, drift of all, spring end moves.

    Locked dofs drift at their prescribed velocity (``x += dt v`` exactly as before).
    """
    half = 0.5 * dt
    if mpar[MP_LOCK_X] == 0.0 or mpar[MP_LOCK_Y] == 0.0 or mpar[MP_LOCK_R] == 0.0:
        ax, ay, alpha = _accelerations(ist, mpar, g)
        if mpar[MP_LOCK_X] == 0.0:
            ist[I_VX] += half * ax
        if mpar[MP_LOCK_Y] == 0.0:
            ist[I_VY] += half * ay
        if mpar[MP_LOCK_R] == 0.0:
            ist[I_OMEGA] += half * alpha
    ist[I_X] += dt * ist[I_VX]
    ist[I_Y] += dt * ist[I_VY]
    if ist[I_OMEGA] != 0.0:
        ist[I_ANGLE] += dt * ist[I_OMEGA]
    if mpar[MP_K] != 0.0:
        ist[I_ANCHOR_X] += dt * mpar[MP_ANCHOR_VX]
        ist[I_ANCHOR_Y] += dt * mpar[MP_ANCHOR_VY]


@nb.njit(cache=True, fastmath=False)
def intruder_second_half(ist, mpar, dt, g):
    """Half kick of the free dofs with this step's contact forces (velocities synchronised)."""
    if mpar[MP_LOCK_X] == 0.0 or mpar[MP_LOCK_Y] == 0.0 or mpar[MP_LOCK_R] == 0.0:
        half = 0.5 * dt
        ax, ay, alpha = _accelerations(ist, mpar, g)
        if mpar[MP_LOCK_X] == 0.0:
            ist[I_VX] += half * ax
        if mpar[MP_LOCK_Y] == 0.0:
            ist[I_VY] += half * ay
        if mpar[MP_LOCK_R] == 0.0:
            ist[I_OMEGA] += half * alpha
