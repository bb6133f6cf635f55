"""Intruder outlines from shape parameters: validated primitive arrays for the DEM kernels.

Every builder returns an :class:`Outline` whose ``prims`` array follows the row layout of
:mod:`graindrag.kernels.geometry` (body frame, counter-clockwise, SI units: metres and
radians). The drag direction is +x; angles are counter-clockwise from +x.

The named shapes (``intruder.shape``) are the entries of the registry :mod:`graindrag.shapes`,
whose built-in entries build through the functions here; :data:`SHAPES` is its current list of
names and :func:`make_outline` builds one by name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .kernels.geometry import (
    ARC,
    COL_FACE,
    COL_KIND,
    ELLIPSE,
    N_COLS,
    SEGMENT,
    TWO_PI,
    closest_point,
    closest_points,
    is_inside,
)
from .shapes import make_outline as make_outline  # re-export: the registry dispatches
from .shapes import shape_names


def __getattr__(name: str) -> tuple[str, ...]:
    """``SHAPES``: the names of every registered shape (read from the registry each time)."""
    if name == "SHAPES":
        return shape_names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


_JOIN_RTOL = 1e-9  # consecutive rows must meet to this fraction of the outline's size


def _arc_point(row: np.ndarray, theta: float) -> np.ndarray:
    """Point of the circle of an ARC row at angle theta."""
    return np.array([row[1] + row[3] * math.cos(theta), row[2] + row[3] * math.sin(theta)])


def _row_ends(row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end point of an open SEGMENT or ARC row."""
    if int(row[COL_KIND]) == SEGMENT:
        return row[1:3].copy(), row[3:5].copy()
    return _arc_point(row, row[4]), _arc_point(row, row[4] + row[5])


def _is_closed_row(row: np.ndarray) -> bool:
    """True for an ELLIPSE or a full-circle ARC."""
    kind = int(row[COL_KIND])
    return kind == ELLIPSE or (kind == ARC and row[5] >= TWO_PI)


def _validate_prims(prims: np.ndarray, n_faces: int) -> None:
    """Check the invariants the geometry kernels rely on; raise ValueError otherwise."""
    if prims.ndim != 2 or prims.shape[1] != N_COLS or prims.shape[0] < 1:
        raise ValueError(f"prims must have shape (n >= 1, {N_COLS}), got {prims.shape}")
    if not np.all(np.isfinite(prims)):
        raise ValueError("prims must contain only finite numbers")
    n = prims.shape[0]
    for k, row in enumerate(prims):
        kind = row[COL_KIND]
        if kind not in (SEGMENT, ARC, ELLIPSE):
            raise ValueError(f"prims[{k}] kind must be 0, 1 or 2, got {kind}")
        face = row[COL_FACE]
        if face != int(face) or not 0 <= face < n_faces:
            raise ValueError(f"prims[{k}] face must be an integer in [0, {n_faces}), got {face}")
        if kind == SEGMENT and row[1] == row[3] and row[2] == row[4]:
            raise ValueError(f"prims[{k}] segment must have nonzero length")
        if kind == ARC:
            if row[3] <= 0.0:
                raise ValueError(f"prims[{k}] arc radius must be > 0 m, got {row[3]}")
            if not 0.0 < row[5] <= TWO_PI:
                raise ValueError(f"prims[{k}] arc span must be in (0, 2 pi] rad, got {row[5]}")
        if kind == ELLIPSE and (row[3] <= 0.0 or row[4] <= 0.0):
            raise ValueError(f"prims[{k}] ellipse semi-axes must be > 0 m, got {row[3:5]}")
        if _is_closed_row(row) and n != 1:
            raise ValueError(
                f"prims[{k}] is a closed curve (ellipse or full circle): it must be the only "
                f"primitive of its outline, got {n} rows"
            )
    if n == 1 and _is_closed_row(prims[0]):
        return
    ends = [_row_ends(row) for row in prims]
    size = max(float(np.max(np.abs(prims[:, 1:5]))), 1e-300)
    for k in range(n):
        gap = float(np.linalg.norm(ends[k][1] - ends[(k + 1) % n][0]))
        if gap > _JOIN_RTOL * size:
            raise ValueError(
                f"prims[{k}] must end where prims[{(k + 1) % n}] starts (closed chain in order), "
                f"gap {gap:g} m"
            )


def _area(prims: np.ndarray) -> float:
    """Signed area enclosed (Green's theorem, exact per primitive); > 0 for CCW outlines."""
    total = 0.0
    for row in prims:
        kind = int(row[COL_KIND])
        if kind == SEGMENT:
            total += 0.5 * (row[1] * row[4] - row[3] * row[2])
        elif kind == ARC:
            cx, cy, r, t0, span = row[1:6]
            t1 = t0 + span
            total += 0.5 * (
                r * r * span
                + r * cx * (math.sin(t1) - math.sin(t0))
                - r * cy * (math.cos(t1) - math.cos(t0))
            )
        else:
            total += math.pi * row[3] * row[4]
    return float(total)


def _ellipse_farthest(row: np.ndarray) -> float:
    """Largest distance from the origin to an ellipse row (sampling, then golden section)."""
    cx, cy, a, b, ang = row[1:6]
    if cx == 0.0 and cy == 0.0:
        return float(max(a, b))
    c, s = math.cos(ang), math.sin(ang)

    def f(t: np.ndarray | float) -> np.ndarray | float:
        u, v = a * np.cos(t), b * np.sin(t)
        return (cx + c * u - s * v) ** 2 + (cy + s * u + c * v) ** 2

    m = 4096
    t = np.linspace(0.0, TWO_PI, m, endpoint=False)
    i = int(np.argmax(f(t)))
    lo, hi = t[i] - TWO_PI / m, t[i] + TWO_PI / m
    g = 0.5 * (math.sqrt(5.0) - 1.0)
    for _ in range(200):
        x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
        if f(x1) >= f(x2):
            hi = x2
        else:
            lo = x1
        if hi - lo <= 1e-15:
            break
    return float(math.sqrt(max(f(0.5 * (lo + hi)), float(f(t[i])))))


def _bounding_radius(prims: np.ndarray) -> float:
    """Largest distance from the reference point (0, 0) to the outline (exact)."""
    best = 0.0
    for row in prims:
        kind = int(row[COL_KIND])
        if kind == SEGMENT:
            # distance is convex along a segment: the maximum is at an end
            best = max(best, math.hypot(row[1], row[2]), math.hypot(row[3], row[4]))
        elif kind == ARC:
            cx, cy, r, t0, span = row[1:6]
            dc = math.hypot(cx, cy)
            # |c + r u(theta)| peaks at theta = atan2(cy, cx), else at an end of the arc
            if dc == 0.0 or span >= TWO_PI or (math.atan2(cy, cx) - t0) % TWO_PI <= span:
                best = max(best, dc + r)
            else:
                p0, p1 = _row_ends(row)
                best = max(best, float(np.hypot(*p0)), float(np.hypot(*p1)))
        else:
            best = max(best, _ellipse_farthest(row))
    return float(best)


@dataclass(frozen=True, eq=False)
class Outline:
    """A validated intruder outline: primitive rows plus derived exact sizes.

    ``prims`` follows :mod:`graindrag.kernels.geometry` (body frame, CCW); ``face_names[i]``
    names face id i. ``prims`` is a private copy; treat it as read-only (it is left writable
    so that Numba code sees one array type with or without an intruder and compiles once).
    ``bounding_radius`` (max distance from the reference point to the outline) and ``area``
    are computed exactly from the primitives.
    """

    prims: np.ndarray
    name: str
    face_names: tuple[str, ...]
    bounding_radius: float = field(init=False)
    area: float = field(init=False)

    def __post_init__(self) -> None:
        prims = np.array(self.prims, dtype=np.float64, order="C", copy=True)
        faces = tuple(str(f) for f in self.face_names)
        if not faces:
            raise ValueError("face_names must name at least one face")
        _validate_prims(prims, len(faces))
        area = _area(prims)
        if not area > 0.0:
            raise ValueError(
                f"prims must run counter-clockwise and enclose a positive area, got {area:g} m^2"
            )
        object.__setattr__(self, "prims", prims)
        object.__setattr__(self, "face_names", faces)
        object.__setattr__(self, "area", area)
        object.__setattr__(self, "bounding_radius", _bounding_radius(prims))

    @classmethod
    def from_pieces(
        cls,
        pieces: list[np.ndarray] | np.ndarray,
        face_names: tuple[str, ...] | list[str] = ("surface",),
        name: str = "custom",
    ) -> Outline:
        """An outline from rows made by :func:`segment`, :func:`arc` and :func:`ellipse_piece`.

        The pieces must chain counter-clockwise (each ends where the next starts, the last
        where the first starts), or be one closed piece; ``face_names[k]`` names face id k.
        Raises ValueError naming the broken invariant.
        """
        rows = np.atleast_2d(np.asarray(pieces, dtype=np.float64))
        return cls(rows, name, tuple(face_names))

    def closest_point(self, x: float, y: float) -> tuple[float, float, float, float, float, int]:
        """``(cx, cy, nx, ny, signed_dist, k)`` for a body-frame point, see the kernel."""
        cx, cy, nx, ny, sd, k = closest_point(self.prims, float(x), float(y))
        return float(cx), float(cy), float(nx), float(ny), float(sd), int(k)

    def closest_points(self, pts: np.ndarray) -> tuple[np.ndarray, ...]:
        """Vectorised :meth:`closest_point`: ``(c (m,2), normal (m,2), signed (m,), k (m,))``."""
        p = np.ascontiguousarray(np.asarray(pts, dtype=np.float64).reshape(-1, 2))
        return closest_points(self.prims, p)

    def contains(self, x: float, y: float) -> bool:
        """True if the body-frame point lies strictly inside (on the outline: either)."""
        return bool(is_inside(self.prims, float(x), float(y)))

    def face_of(self, k: int) -> str:
        """Name of the face that primitive row k belongs to."""
        return self.face_names[int(self.prims[k, COL_FACE])]

    def boundary_points(self, n: int = 400) -> np.ndarray:
        """Closed polyline (m, 2) along the outline for drawing; last point == first.

        Curves get about ``n`` points per full turn (at least 2 per arc); every corner (start
        of each primitive) is a vertex of the polyline.
        """
        if n < 3:
            raise ValueError(f"n must be >= 3, got {n}")
        pts: list[np.ndarray] = []
        for row in self.prims:
            kind = int(row[COL_KIND])
            if kind == SEGMENT:
                pts.append(row[1:3][None, :])
            elif kind == ARC:
                span = row[5]
                m = max(2, math.ceil(n * span / TWO_PI))
                t = row[4] + span * np.arange(m) / m
                pts.append(
                    np.column_stack([row[1] + row[3] * np.cos(t), row[2] + row[3] * np.sin(t)])
                )
            else:
                cx, cy, a, b, ang = row[1:6]
                t = TWO_PI * np.arange(n) / n
                u, v = a * np.cos(t), b * np.sin(t)
                c, s = math.cos(ang), math.sin(ang)
                pts.append(np.column_stack([cx + c * u - s * v, cy + s * u + c * v]))
        out = np.concatenate(pts, axis=0)
        return np.concatenate([out, out[:1]], axis=0)


def _point(name: str, value: tuple[float, float] | np.ndarray) -> tuple[float, float]:
    p = np.asarray(value, dtype=np.float64)
    if p.shape != (2,) or not np.all(np.isfinite(p)):
        raise ValueError(f"{name} must be a finite point (x, y) in m, got {value!r}")
    return float(p[0]), float(p[1])


def segment(
    start: tuple[float, float] | np.ndarray, end: tuple[float, float] | np.ndarray, face: int = 0
) -> np.ndarray:
    """A straight piece from ``start`` to ``end`` (body frame, m) on face ``face``."""
    x0, y0 = _point("start", start)
    x1, y1 = _point("end", end)
    if (x0, y0) == (x1, y1):
        raise ValueError(f"a segment needs two different points, got {start!r} twice")
    return np.array([SEGMENT, x0, y0, x1, y1, 0.0, 0.0, float(face)])


def arc(
    center: tuple[float, float] | np.ndarray,
    radius: float,
    theta_start: float,
    theta_span: float,
    face: int = 0,
) -> np.ndarray:
    """A circular piece, counter-clockwise from ``theta_start`` over ``theta_span`` (rad,
    0 < span <= 2 pi; 2 pi is a whole circle) about ``center`` (m)."""
    cx, cy = _point("center", center)
    r = _positive("radius", radius)
    t0 = _finite("theta_start", theta_start)
    span = _finite("theta_span", theta_span)
    if not 0.0 < span <= TWO_PI:
        raise ValueError(f"theta_span must be in (0, 2 pi] rad, got {span!r}")
    return np.array([ARC, cx, cy, r, t0, span, 0.0, float(face)])


def ellipse_piece(
    center: tuple[float, float] | np.ndarray,
    semi_a: float,
    semi_b: float,
    angle: float = 0.0,
    face: int = 0,
) -> np.ndarray:
    """A whole ellipse (a closed piece, an outline by itself), ``a`` axis at ``angle`` (rad)."""
    cx, cy = _point("center", center)
    a = _positive("semi_a", semi_a)
    b = _positive("semi_b", semi_b)
    return np.array([ELLIPSE, cx, cy, a, b, _finite("angle", angle), 0.0, float(face)])


def _positive(name: str, value: float, unit: str = "m") -> float:
    """A finite number > 0, else ValueError naming the parameter."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number > 0 {unit}, got {value!r}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be > 0 {unit}, got {value!r}")
    return v


def _finite(name: str, value: float, unit: str = "rad") -> float:
    """A finite number, else ValueError naming the parameter."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number ({unit}), got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number ({unit}), got {value!r}")
    return v


def circle(diameter: float) -> Outline:
    """Full circle centred on the reference point; one face, "surface"."""
    r = 0.5 * _positive("diameter", diameter)
    prims = np.array([[ARC, 0.0, 0.0, r, 0.0, TWO_PI, 0.0, 0.0]])
    return Outline(prims, "circle", ("surface",))


def half_circle(diameter: float) -> Outline:
    """Half disk, flat side down; reference point = middle of the flat side.

    Face 0 "curved" (upper arc, theta 0 -> pi), face 1 "flat" (segment (-R,0) -> (R,0)).
    """
    r = 0.5 * _positive("diameter", diameter)
    prims = np.array(
        [
            [ARC, 0.0, 0.0, r, 0.0, math.pi, 0.0, 0.0],
            [SEGMENT, -r, 0.0, r, 0.0, 0.0, 0.0, 1.0],
        ]
    )
    return Outline(prims, "half_circle", ("curved", "flat"))


def inverted_half_circle(diameter: float) -> Outline:
    """Half disk, flat side up; reference point = middle of the flat side.

    Face 0 "curved" (lower arc, theta pi -> 2 pi), face 1 "flat" (segment (R,0) -> (-R,0)).
    """
    r = 0.5 * _positive("diameter", diameter)
    prims = np.array(
        [
            [ARC, 0.0, 0.0, r, math.pi, math.pi, 0.0, 0.0],
            [SEGMENT, r, 0.0, -r, 0.0, 0.0, 0.0, 1.0],
        ]
    )
    return Outline(prims, "inverted_half_circle", ("curved", "flat"))


def ellipse(semi_major: float, semi_minor: float, angle_of_attack: float = 0.0) -> Outline:
    """Ellipse centred on the reference point, major axis at ``angle_of_attack`` from +x."""
    a = _positive("semi_major", semi_major)
    b = _positive("semi_minor", semi_minor)
    if b > a:
        raise ValueError(f"semi_minor must be <= semi_major ({a:g} m), got {b:g} m")
    ang = _finite("angle_of_attack", angle_of_attack)
    prims = np.array([[ELLIPSE, 0.0, 0.0, a, b, ang, 0.0, 0.0]])
    return Outline(prims, "ellipse", ("surface",))


def _orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """Twice the signed area of triangle abc (> 0 if counter-clockwise)."""
    return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))


def _on_segment(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> bool:
    """For p collinear with ab: True if p lies on the closed segment ab."""
    return bool(
        min(a[0], b[0]) <= p[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= p[1] <= max(a[1], b[1])
    )


def _segments_meet(p1: np.ndarray, p2: np.ndarray, p3: np.ndarray, p4: np.ndarray) -> bool:
    """True if the closed segments p1p2 and p3p4 share any point."""
    d1, d2 = _orient(p3, p4, p1), _orient(p3, p4, p2)
    d3, d4 = _orient(p1, p2, p3), _orient(p1, p2, p4)
    if d1 * d2 < 0.0 and d3 * d4 < 0.0:
        return True
    return (
        (d1 == 0.0 and _on_segment(p3, p4, p1))
        or (d2 == 0.0 and _on_segment(p3, p4, p2))
        or (d3 == 0.0 and _on_segment(p1, p2, p3))
        or (d4 == 0.0 and _on_segment(p1, p2, p4))
    )


def polygon(vertices: np.ndarray) -> Outline:
    """Simple polygon; vertices (m, 2) are body-frame coordinates about the reference point.

    The reference point is the origin of the vertex coordinates. Clockwise input is
    reversed (keeping the first vertex first) so the stored outline runs counter-clockwise;
    face i ("edge{i}") is the edge from stored vertex i to i+1 in that CCW order.
    """
    v = np.asarray(vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 2:
        raise ValueError(f"vertices must be an (m, 2) array, got shape {v.shape}")
    m = v.shape[0]
    if m < 3:
        raise ValueError(f"vertices must hold >= 3 points, got {m}")
    if not np.all(np.isfinite(v)):
        raise ValueError("vertices must be finite numbers (m)")
    nxt = np.roll(v, -1, axis=0)
    same = np.all(v == nxt, axis=1)
    if np.any(same):
        i = int(np.argmax(same))
        raise ValueError(
            f"vertices must not repeat consecutively (vertex {i} equals vertex {(i + 1) % m}; "
            "do not repeat the first vertex at the end)"
        )
    for i in range(m):
        a, b, c = v[i], v[(i + 1) % m], v[(i + 2) % m]
        # adjacent edges meet only at their shared vertex unless they fold back on each other
        if _orient(a, b, c) == 0.0 and float(np.dot(b - a, c - b)) < 0.0:
            raise ValueError(
                f"vertices must form a simple polygon: edges {i} and {(i + 1) % m} overlap"
            )
        for j in range(i + 2, m):
            if i == 0 and j == m - 1:
                continue  # adjacent through vertex 0
            if _segments_meet(v[i], v[(i + 1) % m], v[j], v[(j + 1) % m]):
                raise ValueError(
                    f"vertices must form a simple polygon: edges {i} and {j} intersect"
                )
    signed = 0.5 * float(np.sum(v[:, 0] * nxt[:, 1] - nxt[:, 0] * v[:, 1]))
    extent = float(np.max(np.ptp(v, axis=0)))
    if abs(signed) <= 1e-12 * extent * extent:
        raise ValueError(f"vertices must enclose a nonzero area, got {signed:g} m^2")
    if signed < 0.0:
        v = np.concatenate([v[:1], v[:0:-1]], axis=0)
    w = np.roll(v, -1, axis=0)
    prims = np.zeros((m, N_COLS))
    prims[:, COL_KIND] = SEGMENT
    prims[:, 1:3] = v
    prims[:, 3:5] = w
    prims[:, COL_FACE] = np.arange(m)
    return Outline(prims, "polygon", tuple(f"edge{i}" for i in range(m)))


def plate(length: float, thickness: float, angle_of_attack: float = 0.0) -> Outline:
    """Thin plate with ROUNDED ends (a stadium), centred on the reference point.

    ``length`` is the end-to-end length l (caps included), ``thickness`` t < l; the two flat
    faces are exact segments of length l - t joined by semicircular caps of radius t/2, and
    the plate's axis makes the tilt ``angle_of_attack`` (beta, CCW from +x). Rounded ends keep
    the outline smooth (no corner singularity for the contact law) and their share of the
    outline, pi t / 2 of the perimeter, vanishes with t/l. The bounding radius is l/2.

    Faces: 0 "lower" (flat, on the -n side of the axis, n = (-sin beta, cos beta)),
    1 "end_plus" (cap at +l/2 along the axis), 2 "upper" (flat), 3 "end_minus".
    """
    lth = _positive("length", length)
    t = _positive("thickness", thickness)
    if not t < lth:
        raise ValueError(f"thickness must be < length ({lth:g} m), got {t:g} m")
    beta = _finite("angle_of_attack", angle_of_attack)
    r = 0.5 * t
    h = 0.5 * lth - r
    c, s = math.cos(beta), math.sin(beta)
    ux, uy = c, s
    # segment ends are taken from the arcs' own end points so the chain closes to rounding
    a_plus = np.array([ARC, h * ux, h * uy, r, beta - 0.5 * math.pi, math.pi, 0.0, 1.0])
    a_minus = np.array([ARC, -h * ux, -h * uy, r, beta + 0.5 * math.pi, math.pi, 0.0, 3.0])
    p0, p1 = _row_ends(a_plus)
    q0, q1 = _row_ends(a_minus)
    prims = np.array(
        [
            [SEGMENT, q1[0], q1[1], p0[0], p0[1], 0.0, 0.0, 0.0],
            a_plus,
            [SEGMENT, p1[0], p1[1], q0[0], q0[1], 0.0, 0.0, 2.0],
            a_minus,
        ]
    )
    return Outline(prims, "plate", ("lower", "end_plus", "upper", "end_minus"))
