"""The 2D RFT stress functions alpha(beta, gamma): Li, Zhang & Goldman's Fourier form.

Conventions (checked against the physics, see docs/rft.md):

graindrag frame: x to the right, y UP; an element's tilt ``beta`` is the angle of its tangent
CCW from +x, taken modulo pi (a line has no direction); the motion direction ``gamma`` is
that of ``drag.direction``: velocity ``V (cos gamma, sin gamma)`` (-pi/2 = straight down).
``alpha_xy(beta, gamma)`` is the force per unit element length per unit depth ``|z|``
(N/m^2 in 2D) exerted BY the grains ON a leading element, in graindrag's x and y.

Li et al.'s published frame ("L"), in which the generic coefficients are given, differs: the
intrusion angle counts DOWN (gamma_L = -gamma, gamma_L = +pi/2 is vertical penetration) and
alpha_x^L is the force component along -x (the resistance of the usual +x motion is
positive), alpha_z^L the upward force. The Fourier series holds for gamma_L in
[-pi/2, pi/2] (motion with a +x component); the other half follows from the mirror x -> -x:
``alpha_z^L(beta, gamma_L) = f_z(-beta, pi - gamma_L)``, ``alpha_x^L = -f_x(-beta, pi -
gamma_L)``. Checks of this reading of the generic coefficients: a horizontal plate pushed down
feels alpha_z^L(0, pi/2) = 1 (the normalisation), pulled up -0.25 (extraction is weaker and
still resists), a vertical plate moving along +x feels F_x = -0.37 (resists), and a plate
tilted by beta = +pi/4 moving along +x, whose leading face looks down-forward, gets more lift
(0.36) than at -pi/4 (0.05).

Series: with ``u = 2 m beta + n gamma_L`` for (m, n) in {(0,0), (1,0), (0,1), (1,1), (-1,1)}
(m = -1, n = 0 repeats m = 1), ``f_z = sum A_mn cos u + B_mn sin u`` and ``f_x = sum C_mn cos
u + D_mn sin u``: 9 terms each (B00 and D00 vanish). The "generic" medium keeps 5 + 4 of them
(Li et al.); a real medium is ``zeta * generic`` with the scale zeta in N/m^2.

No factor 2: a calibration here measures the force on the WHOLE plate (both faces, its
caps) per unit plate length and depth, and a prediction sums leading elements with that same
alpha, so the definition is self-consistent. (Some 2D codes double Li et al.'s 3D alpha
because a thin plate of area A was read as having 2A of surface; that matters only when mixing
coefficients across definitions, e.g. with ``--generic ZETA``, where zeta absorbs it.)
"""

from __future__ import annotations

import math

import numpy as np

#: (m, n) of the Fourier terms, and the coefficient names of each component.
MODES: tuple[tuple[int, int], ...] = ((0, 0), (1, 0), (0, 1), (1, 1), (-1, 1))


def _names(cos_letter: str, sin_letter: str) -> tuple[str, ...]:
    out = []
    for m, n in MODES:
        tag = f"{m}{n}"
        out.append(f"{cos_letter}{tag}")
        if (m, n) != (0, 0):
            out.append(f"{sin_letter}{tag}")
    return tuple(out)


#: 9 coefficient names per component: A00 A10 B10 A01 B01 A11 B11 A-11 B-11 (z), C.. D.. (x).
Z_NAMES: tuple[str, ...] = _names("A", "B")
X_NAMES: tuple[str, ...] = _names("C", "D")
NAMES: tuple[str, ...] = Z_NAMES + X_NAMES

#: Li, Zhang & Goldman (2013) generic coefficients (dimensionless; times zeta in N/m^2).
GENERIC: dict[str, float] = {
    "A00": 0.206,
    "A10": 0.169,
    "B11": 0.212,
    "B01": 0.358,
    "B-11": 0.055,
    "C11": -0.124,
    "C01": 0.253,
    "C-11": 0.007,
    "D10": 0.088,
}

#: The terms the generic medium uses: the reduced basis of ``fit(..., basis="generic")``.
GENERIC_Z: tuple[str, ...] = tuple(n for n in Z_NAMES if n in GENERIC)
GENERIC_X: tuple[str, ...] = tuple(n for n in X_NAMES if n in GENERIC)


def basis(beta_l: np.ndarray, gamma_l: np.ndarray) -> np.ndarray:
    """The 9 Fourier functions (..., 9), in the order of Z_NAMES (and X_NAMES)."""
    b = np.asarray(beta_l, dtype=float)
    g = np.asarray(gamma_l, dtype=float)
    cols = []
    for m, n in MODES:
        u = 2.0 * m * b + n * g
        cols.append(np.cos(u))
        if (m, n) != (0, 0):
            cols.append(np.sin(u))
    return np.stack(np.broadcast_arrays(*cols), axis=-1)


def wrap_pi(a: np.ndarray | float) -> np.ndarray:
    """Angle in [-pi, pi)."""
    return (np.asarray(a, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi


def wrap_half_pi(a: np.ndarray | float) -> np.ndarray:
    """A line's angle (modulo pi) in [-pi/2, pi/2)."""
    return (np.asarray(a, dtype=float) + 0.5 * math.pi) % math.pi - 0.5 * math.pi


def to_principal(beta: np.ndarray, gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """graindrag (beta, gamma) -> Li's principal (beta_L, gamma_L in [-pi/2, pi/2]) and the
    sign s of alpha_x^L under the mirror (+1 unmirrored, -1 mirrored)."""
    bl = wrap_half_pi(beta)
    gl = wrap_pi(-np.asarray(gamma, dtype=float))
    mirror = np.abs(gl) > 0.5 * math.pi
    bl = np.where(mirror, wrap_half_pi(-bl), bl)
    gl = np.where(mirror, wrap_pi(math.pi - gl), gl)
    return bl, gl, np.where(mirror, -1.0, 1.0)


def coefficient_vector(coef: dict[str, float]) -> np.ndarray:
    """(18,) array in NAMES order from a name -> value mapping (missing names are 0)."""
    unknown = sorted(set(coef) - set(NAMES))
    if unknown:
        raise ValueError(f"unknown RFT coefficient(s) {unknown}; allowed: {list(NAMES)}")
    return np.array([float(coef.get(n, 0.0)) for n in NAMES])


def alpha_xy(coef: np.ndarray, beta: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """Force per length per depth (..., 2) = (alpha_x, alpha_y) in graindrag's frame.

    ``coef``: (18,) in NAMES order (see :func:`coefficient_vector`), in N/m^2.
    """
    c = np.asarray(coef, dtype=float)
    bl, gl, sign = to_principal(beta, gamma)
    f = basis(bl, gl)
    fz = f @ c[:9]
    fx = sign * (f @ c[9:])
    return np.stack([-fx, fz], axis=-1)


def design_rows(beta: np.ndarray, gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear maps M_x, M_y (n, 18) with alpha_x = M_x @ coef, alpha_y = M_y @ coef."""
    bl, gl, sign = to_principal(beta, gamma)
    f = basis(bl, gl)
    zeros = np.zeros_like(f)
    m_y = np.concatenate([f, zeros], axis=-1)
    m_x = np.concatenate([zeros, -sign[..., None] * f], axis=-1)
    return m_x, m_y
