"""Exact closest-point, inside test and normals for intruder outlines (Numba, plain arrays).

An outline is a closed, simple curve described by a float64 array ``prims`` of shape
``(n, 8)``, one row per primitive, in the BODY frame: coordinates are relative to the
intruder's reference point and any angle of attack is already baked in (nothing rotates at
run time). Row layout (column 0 is the kind, column 7 the face id stored as a float):

=========  =================================================================
kind       row
=========  =================================================================
SEGMENT    ``[0, x0, y0, x1, y1, 0, 0, face]`` from (x0, y0) to (x1, y1)
ARC        ``[1, cx, cy, radius, theta_start, theta_span, 0, face]``, circular,
           counter-clockwise from ``theta_start`` over ``theta_span``
           (0 < span <= 2 pi; span == 2 pi exactly is a full circle)
ELLIPSE    ``[2, cx, cy, a, b, angle, 0, face]``, full and closed, semi-axes
           a, b > 0, the ``a`` axis rotated by ``angle`` (CCW) from +x
=========  =================================================================

Conventions the kernels rely on (checked by :class:`graindrag.intruder.Outline`):

* The outline runs COUNTER-CLOCKWISE (interior on the left). A segment's outward normal is
  therefore ``(dy, -dx)/len``. Arcs are always traversed CCW, so in a CCW outline every arc
  bulges outward (its centre of curvature lies on the interior side): concave circular
  pieces cannot be expressed and must be approximated by segments. The outward normal of an
  arc is radial outward, that of an ellipse is its gradient direction.
* A closed primitive (an ELLIPSE, or an ARC with span == 2 pi) is a whole outline by itself
  (``n == 1``). Otherwise the rows form one chain in order: the end of row k is the start of
  row k+1 (cyclically). The junction point between rows j-1 and j is taken from a segment's
  stored coordinates whenever one of the two is a segment, so corners are exact to the bit
  and the inside test and closest point see the very same vertex.

``closest_point`` is exact: segments by clamped projection, arcs by the radial projection
or the nearer end, ellipses by Eberly's robust bisection for the root of the distance
equation in the first quadrant (exact to rounding, no polygon approximation). The sign of
the distance comes from ``is_inside``, a crossing-number test with the half-open rule
(a vertex on the ray counts as below it) applied to y-monotone pieces, so it is exact for
non-convex outlines and rays through vertices.
"""

from __future__ import annotations

import math

import numba
import numpy as np

SEGMENT = 0
ARC = 1
ELLIPSE = 2

COL_KIND = 0
COL_FACE = 7
N_COLS = 8

TWO_PI = 2.0 * math.pi
HALF_PI = 0.5 * math.pi
_NORMAL_RTOL = 1e-13  # below this |p - c| / |c| the direction p - c is rounding-dominated
_ROOT_ITERS = 1100  # >= 53 + 1021 bisection steps: enough to exhaust float64 resolution


@numba.njit(cache=True)
def _wrap(a: float) -> float:
    """Angle reduced to [0, 2 pi] (may round to exactly 2 pi)."""
    return a - TWO_PI * math.floor(a / TWO_PI)


@numba.njit(cache=True)
def _is_closed(prims: np.ndarray, k: int) -> bool:
    """True for an ELLIPSE or a full-circle ARC (a closed curve by itself)."""
    kind = int(prims[k, COL_KIND])
    return kind == ELLIPSE or (kind == ARC and prims[k, 5] >= TWO_PI)


@numba.njit(cache=True)
def _vertex(prims: np.ndarray, j: int) -> tuple[float, float]:
    """Junction point between the end of row j-1 and the start of row j (open chains).

    Taken from a segment's stored coordinates when either neighbour is a segment, so that
    vertices are bit-identical wherever they are used; two adjacent arcs use row j's start.
    """
    n = prims.shape[0]
    j = j % n
    if int(prims[j, COL_KIND]) == SEGMENT:
        return prims[j, 1], prims[j, 2]
    i = j - 1 if j > 0 else n - 1
    if int(prims[i, COL_KIND]) == SEGMENT:
        return prims[i, 3], prims[i, 4]
    t0 = prims[j, 4]
    r = prims[j, 3]
    return prims[j, 1] + r * math.cos(t0), prims[j, 2] + r * math.sin(t0)


@numba.njit(cache=True)
def _ellipse_root(r0: float, z0: float, z1: float, g: float) -> float:
    """Eberly's bisection for the root s of (r0 z0/(s+r0))^2 + (z1/(s+1))^2 = 1."""
    n0 = r0 * z0
    s0 = z1 - 1.0
    s1 = 0.0 if g < 0.0 else math.hypot(n0, z1) - 1.0
    s = 0.0
    for _ in range(_ROOT_ITERS):
        s = 0.5 * (s0 + s1)
        if s <= s0 or s >= s1:  # the midpoint hit an end: float64 resolution reached
            break
        ratio0 = n0 / (s + r0)
        ratio1 = z1 / (s + 1.0)
        gs = ratio0 * ratio0 + ratio1 * ratio1 - 1.0
        if gs > 0.0:
            s0 = s
        elif gs < 0.0:
            s1 = s
        else:
            break
    return s


@numba.njit(cache=True)
def _ellipse_quadrant(e0: float, e1: float, y0: float, y1: float) -> tuple[float, float]:
    """Closest point on x^2/e0^2 + y^2/e1^2 = 1 (e0 >= e1) to (y0, y1), y0, y1 >= 0."""
    if y1 > 0.0:
        if y0 > 0.0:
            z0 = y0 / e0
            z1 = y1 / e1
            g = z0 * z0 + z1 * z1 - 1.0
            if g != 0.0:
                r0 = (e0 / e1) * (e0 / e1)
                sbar = _ellipse_root(r0, z0, z1, g)
                return r0 * y0 / (sbar + r0), y1 / (sbar + 1.0)
            return y0, y1
        return 0.0, e1
    numer0 = e0 * y0
    denom0 = e0 * e0 - e1 * e1
    if numer0 < denom0:
        xde0 = numer0 / denom0
        return e0 * xde0, e1 * math.sqrt(max(1.0 - xde0 * xde0, 0.0))
    return e0, 0.0


@numba.njit(cache=True)
def _closest_ellipse(
    cx: float, cy: float, a: float, b: float, ang: float, px: float, py: float
) -> tuple[float, float]:
    """Exact closest point on a rotated ellipse: rotate/reflect into the first quadrant."""
    c = math.cos(ang)
    s = math.sin(ang)
    dx = px - cx
    dy = py - cy
    u = c * dx + s * dy
    v = -s * dx + c * dy
    if a >= b:
        x0, x1 = _ellipse_quadrant(a, b, abs(u), abs(v))
        lu = x0
        lv = x1
    else:
        x0, x1 = _ellipse_quadrant(b, a, abs(v), abs(u))
        lu = x1
        lv = x0
    lu = math.copysign(lu, u)
    lv = math.copysign(lv, v)
    return cx + c * lu - s * lv, cy + s * lu + c * lv


@numba.njit(cache=True)
def _closest_on_prim(prims: np.ndarray, k: int, px: float, py: float) -> tuple[float, float]:
    """Closest point of row k to (px, py)."""
    kind = int(prims[k, COL_KIND])
    if kind == ELLIPSE:
        qx, qy = _closest_ellipse(
            prims[k, 1], prims[k, 2], prims[k, 3], prims[k, 4], prims[k, 5], px, py
        )
        return qx, qy
    if kind == SEGMENT:
        x0, y0 = _vertex(prims, k)
        x1, y1 = _vertex(prims, k + 1)
        dx = x1 - x0
        dy = y1 - y0
        l2 = dx * dx + dy * dy
        t = ((px - x0) * dx + (py - y0) * dy) / l2 if l2 > 0.0 else 0.0
        if t <= 0.0:
            return x0, y0
        if t >= 1.0:
            return x1, y1
        # foot of the perpendicular: keeps p - q exactly along the segment's normal
        ln = math.sqrt(l2)
        ux = dy / ln
        uy = -dx / ln
        h = (px - x0) * ux + (py - y0) * uy
        return px - h * ux, py - h * uy
    # ARC
    cx = prims[k, 1]
    cy = prims[k, 2]
    r = prims[k, 3]
    t0 = prims[k, 4]
    span = prims[k, 5]
    dx = px - cx
    dy = py - cy
    rho = math.hypot(dx, dy)
    if rho == 0.0:
        # every point of the arc is equidistant: take the arc's mid-angle point
        tm = t0 + 0.5 * span
        return cx + r * math.cos(tm), cy + r * math.sin(tm)
    if span >= TWO_PI or _wrap(math.atan2(dy, dx) - t0) <= span:
        return cx + r * dx / rho, cy + r * dy / rho
    xs, ys = _vertex(prims, k)
    xe, ye = _vertex(prims, k + 1)
    ds = (px - xs) * (px - xs) + (py - ys) * (py - ys)
    de = (px - xe) * (px - xe) + (py - ye) * (py - ye)
    if ds <= de:
        return xs, ys
    return xe, ye


@numba.njit(cache=True)
def outward_normal(prims: np.ndarray, k: int, cx: float, cy: float) -> tuple[float, float]:
    """Outward unit normal of row k at the point (cx, cy) on it (CCW outline assumed)."""
    kind = int(prims[k, COL_KIND])
    if kind == SEGMENT:
        dx = prims[k, 3] - prims[k, 1]
        dy = prims[k, 4] - prims[k, 2]
        ln = math.hypot(dx, dy)
        if ln == 0.0:
            return 0.0, 0.0
        return dy / ln, -dx / ln
    if kind == ARC:
        dx = cx - prims[k, 1]
        dy = cy - prims[k, 2]
        ln = math.hypot(dx, dy)
        if ln == 0.0:
            tm = prims[k, 4] + 0.5 * prims[k, 5]
            return math.cos(tm), math.sin(tm)
        return dx / ln, dy / ln
    # ELLIPSE: gradient of (u/a)^2 + (v/b)^2 in the body frame
    a = prims[k, 3]
    b = prims[k, 4]
    c = math.cos(prims[k, 5])
    s = math.sin(prims[k, 5])
    dx = cx - prims[k, 1]
    dy = cy - prims[k, 2]
    gu = (c * dx + s * dy) / (a * a)
    gv = (-s * dx + c * dy) / (b * b)
    ln = math.hypot(gu, gv)
    if ln == 0.0:
        return c, s
    gu /= ln
    gv /= ln
    return c * gu - s * gv, s * gu + c * gv


@numba.njit(cache=True)
def _crossings_segment(xs: float, ys: float, xe: float, ye: float, px: float, py: float) -> int:
    """1 if the piece from (xs, ys) to (xe, ye) crosses y = py right of px (half-open)."""
    if (ys > py) != (ye > py):
        x = xs + (py - ys) * (xe - xs) / (ye - ys)
        if x > px:
            return 1
    return 0


@numba.njit(cache=True)
def _arc_piece(
    cx: float,
    w: float,
    t0: float,
    ra: float,
    ya: float,
    rb: float,
    yb: float,
    px: float,
    py: float,
) -> int:
    """1 if the y-monotone arc piece between relative angles ra < rb crosses right of px."""
    if (ya > py) != (yb > py):
        x = cx + w if math.cos(t0 + 0.5 * (ra + rb)) > 0.0 else cx - w
        if x > px:
            return 1
    return 0


@numba.njit(cache=True)
def _crossings_arc(prims: np.ndarray, k: int, px: float, py: float) -> int:
    """Right-of-px crossings of y = py by open arc k, split into y-monotone pieces.

    Breakpoints are the arc's ends (canonical vertices) and its interior top/bottom points;
    each piece crosses at most once, decided by the half-open rule on its end heights.
    """
    cx = prims[k, 1]
    cy = prims[k, 2]
    r = prims[k, 3]
    t0 = prims[k, 4]
    span = prims[k, 5]
    xs, ys = _vertex(prims, k)
    xe, ye = _vertex(prims, k + 1)
    h = py - cy
    w = math.sqrt(max(r * r - h * h, 0.0))
    r_top = _wrap(HALF_PI - t0)  # relative angle of the top point
    r_bot = _wrap(3.0 * HALF_PI - t0)  # relative angle of the bottom point
    if r_top < r_bot:
        r1, y1, r2, y2 = r_top, cy + r, r_bot, cy - r
    else:
        r1, y1, r2, y2 = r_bot, cy - r, r_top, cy + r
    count = 0
    ra = 0.0
    ya = ys
    if 0.0 < r1 < span:
        count += _arc_piece(cx, w, t0, ra, ya, r1, y1, px, py)
        ra = r1
        ya = y1
    if 0.0 < r2 < span:
        count += _arc_piece(cx, w, t0, ra, ya, r2, y2, px, py)
        ra = r2
        ya = y2
    count += _arc_piece(cx, w, t0, ra, ya, span, ye, px, py)
    return count


@numba.njit(cache=True)
def is_inside(prims: np.ndarray, px: float, py: float) -> bool:
    """True if (px, py) lies strictly inside the closed outline (exact crossing number).

    Points exactly on the outline may go either way (their signed distance is 0 anyway).
    """
    n = prims.shape[0]
    inside = False
    for k in range(n):
        kind = int(prims[k, COL_KIND])
        if kind == ELLIPSE:
            c = math.cos(prims[k, 5])
            s = math.sin(prims[k, 5])
            dx = px - prims[k, 1]
            dy = py - prims[k, 2]
            u = (c * dx + s * dy) / prims[k, 3]
            v = (-s * dx + c * dy) / prims[k, 4]
            if u * u + v * v < 1.0:
                inside = not inside
        elif kind == ARC and prims[k, 5] >= TWO_PI:
            dx = px - prims[k, 1]
            dy = py - prims[k, 2]
            if dx * dx + dy * dy < prims[k, 3] * prims[k, 3]:
                inside = not inside
        elif kind == SEGMENT:
            xs, ys = _vertex(prims, k)
            xe, ye = _vertex(prims, k + 1)
            if _crossings_segment(xs, ys, xe, ye, px, py) % 2 == 1:
                inside = not inside
        else:
            if _crossings_arc(prims, k, px, py) % 2 == 1:
                inside = not inside
    return inside


@numba.njit(cache=True)
def _vertex_normal(prims: np.ndarray, k: int, cx: float, cy: float) -> tuple[float, float]:
    """Outward normal at a point of row k; at an end of k, normalised sum with the neighbour's.

    A point counts as an end when within rounding (``_NORMAL_RTOL`` relative) of the vertex.
    """
    nx, ny = outward_normal(prims, k, cx, cy)
    if _is_closed(prims, k):
        return nx, ny
    n = prims.shape[0]
    tol = _NORMAL_RTOL * (abs(cx) + abs(cy)) + 1e-300
    xs, ys = _vertex(prims, k)
    xe, ye = _vertex(prims, k + 1)
    if math.hypot(cx - xs, cy - ys) <= tol:
        j = (k - 1) % n
    elif math.hypot(cx - xe, cy - ye) <= tol:
        j = (k + 1) % n
    else:
        return nx, ny
    mx, my = outward_normal(prims, j, cx, cy)
    sx = nx + mx
    sy = ny + my
    ln = math.hypot(sx, sy)
    if ln == 0.0:
        return nx, ny
    return sx / ln, sy / ln


@numba.njit(cache=True)
def closest_point(
    prims: np.ndarray, px: float, py: float
) -> tuple[float, float, float, float, float, int]:
    """Closest outline point to (px, py): ``(cx, cy, nx, ny, signed_dist, k)``.

    ``signed_dist`` < 0 inside the outline; (nx, ny) is the unit direction that pushes a
    disk centred at (px, py) out of the body, ``+-(p - c)/|p - c|``; on the outline itself
    (or within rounding of it, |p - c| <= 1e-13 |c|) it is the outward normal at c, at a
    vertex the normalised sum of both rows' normals.
    ``k`` is the row the closest point lies on (the first one on exact ties). With no rows
    at all the result is ``(0, 0, 0, 0, inf, -1)``: no contact anywhere.
    """
    if prims.shape[0] == 0:
        return 0.0, 0.0, 0.0, 0.0, math.inf, -1
    best = math.inf
    bx = 0.0
    by = 0.0
    bk = 0
    for k in range(prims.shape[0]):
        qx, qy = _closest_on_prim(prims, k, px, py)
        d2 = (px - qx) * (px - qx) + (py - qy) * (py - qy)
        if d2 < best:
            best = d2
            bx = qx
            by = qy
            bk = k
    dx = px - bx
    dy = py - by
    dist = math.hypot(dx, dy)
    if dist == 0.0:
        nx, ny = _vertex_normal(prims, bk, bx, by)
        return bx, by, nx, ny, 0.0, bk
    inside = is_inside(prims, px, py)
    if dist <= _NORMAL_RTOL * (abs(bx) + abs(by)):
        # p - c is rounding noise this close to the outline: use the exact outward normal
        nx, ny = _vertex_normal(prims, bk, bx, by)
        return bx, by, nx, ny, -dist if inside else dist, bk
    nx = dx / dist
    ny = dy / dist
    if inside:
        return bx, by, -nx, -ny, -dist, bk
    return bx, by, nx, ny, dist, bk


@numba.njit(cache=True)
def closest_points(
    prims: np.ndarray, pts: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`closest_point` for many points ``pts`` (m, 2).

    Returns ``(c (m, 2), normal (m, 2), signed_dist (m,), k (m,) int64)``.
    """
    m = pts.shape[0]
    c = np.empty((m, 2))
    nrm = np.empty((m, 2))
    sd = np.empty(m)
    kk = np.empty(m, dtype=np.int64)
    for i in range(m):
        cx, cy, nx, ny, d, k = closest_point(prims, pts[i, 0], pts[i, 1])
        c[i, 0] = cx
        c[i, 1] = cy
        nrm[i, 0] = nx
        nrm[i, 1] = ny
        sd[i] = d
        kk[i] = k
    return c, nrm, sd, kk
