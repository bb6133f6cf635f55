"""Grain configurations for external viewers: extended XYZ (OVITO, ASE) and legacy VTK (ParaView).

Both writers take plain per-grain arrays (SI units) so they serve result snapshots as well as
a live :class:`~graindrag.state.State`. The bed is 2D: z and the z velocity are written as 0.
Numbers are written with 12 significant digits (1e-12 relative, far below any DEM precision).

OVITO takes the species names "S"/"L" as particle types. ASE maps the ``species`` column to
chemical symbols and rejects "L"; read such a file with ``ase.io.read(path,
format="extxyz", properties_parser=...)`` where the parser renames ``species:`` in the
``Properties`` value (see ``tests/test_export.py``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import xarray as xr

__all__ = [
    "snapshot_box",
    "species_labels",
    "write_extxyz",
    "write_snapshot",
    "write_vtk",
    "write_vtk_outline",
]

EXTXYZ_PROPERTIES = (
    "species:S:1:pos:R:3:radius:R:1:velo:R:3:spin:R:1:force:R:1"  # one grain per line
)
EXTXYZ_SUFFIXES = (".xyz", ".extxyz")
VTK_SUFFIXES = (".vtk",)
#: Radii closer than this (relative) are the same species: guards against rounding noise.
RADIUS_RTOL = 1e-9


def _fmt(value: float) -> str:
    return f"{float(value):.12g}"


def species_labels(radius: np.ndarray) -> np.ndarray:
    """Species names by radius: 1 or 2 distinct radii -> "S" (small), "L" (large); more ->
    "S0", "S1", ... in order of increasing radius."""
    r = np.asarray(radius, dtype=float)
    if r.size == 0:
        return np.array([], dtype=str)
    distinct: list[float] = []
    for value in np.unique(r):
        if not distinct or value - distinct[-1] > RADIUS_RTOL * abs(value):
            distinct.append(float(value))
    edges = np.array(distinct)
    # index of the species: the largest distinct radius not above r (within the tolerance)
    index = np.searchsorted(edges, r * (1.0 + RADIUS_RTOL), side="right") - 1
    names = ["S", "L"] if len(distinct) <= 2 else [f"S{i}" for i in range(len(distinct))]
    return np.array(names)[index]


def _columns(
    x: np.ndarray,
    y: np.ndarray,
    radius: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    spin: np.ndarray,
    force: np.ndarray,
) -> dict[str, np.ndarray]:
    """Validate the per-grain arrays: 1-D, one length, finite positions and radii."""
    cols = {
        "x": x,
        "y": y,
        "radius": radius,
        "vx": vx,
        "vy": vy,
        "spin": spin,
        "force": force,
    }
    out = {k: np.asarray(v, dtype=float).ravel() for k, v in cols.items()}
    sizes = {k: v.size for k, v in out.items()}
    if len(set(sizes.values())) != 1:
        raise ValueError(f"per-grain arrays differ in length: {sizes}")
    for k in ("x", "y", "radius"):
        if not np.all(np.isfinite(out[k])):
            raise ValueError(f"{k} must be finite")
    return out


def _box(box: Sequence[float]) -> tuple[float, float]:
    width, height = (float(b) for b in box)
    if not (width > 0.0 and height > 0.0):
        raise ValueError(f"box must be (width, height) > 0, got {tuple(box)}")
    return width, height


def write_extxyz(
    path: str | os.PathLike[str],
    x: np.ndarray,
    y: np.ndarray,
    radius: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    spin: np.ndarray,
    force: np.ndarray,
    *,
    box: Sequence[float],
    time: float | None = None,
) -> Path:
    """Write one frame of extended XYZ; ``box = (width, height)`` becomes the lattice.

    Per grain: species (see :func:`species_labels`), position (x, y, 0), radius, velocity
    (vx, vy, 0), spin (rad/s) and the contact-force magnitude. ``Time`` is written when given.
    """
    cols = _columns(x, y, radius, vx, vy, spin, force)
    width, height = _box(box)
    species = species_labels(cols["radius"])
    header = [
        f'Lattice="{_fmt(width)} 0 0 0 {_fmt(height)} 0 0 0 1"',
        f"Properties={EXTXYZ_PROPERTIES}",
    ]
    if time is not None:
        header.append(f"Time={_fmt(time)}")
    header.append('pbc="F F F"')
    lines = [str(species.size), " ".join(header)]
    for i in range(species.size):
        lines.append(
            " ".join(
                [
                    species[i],
                    _fmt(cols["x"][i]),
                    _fmt(cols["y"][i]),
                    "0",
                    _fmt(cols["radius"][i]),
                    _fmt(cols["vx"][i]),
                    _fmt(cols["vy"][i]),
                    "0",
                    _fmt(cols["spin"][i]),
                    _fmt(cols["force"][i]),
                ]
            )
        )
    out = Path(path)
    out.write_text("\n".join(lines) + "\n", encoding="ascii")
    return out


def _vtk_scalars(name: str, values: np.ndarray) -> list[str]:
    return [f"SCALARS {name} double 1", "LOOKUP_TABLE default", *map(_fmt, values)]


def write_vtk(
    path: str | os.PathLike[str],
    x: np.ndarray,
    y: np.ndarray,
    radius: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    spin: np.ndarray,
    force: np.ndarray,
    *,
    box: Sequence[float],
    time: float | None = None,
) -> Path:
    """Write legacy ASCII VTK POLYDATA: one vertex per grain with point data.

    Point data: scalars ``radius``, ``spin``, ``force`` and vectors ``velocity`` (z = 0);
    ParaView's Glyph filter with "Scale by radius" draws the disks. ``box`` is checked and
    named in the title line; ``time`` is stored as the ``TIME`` field ParaView reads.
    """
    cols = _columns(x, y, radius, vx, vy, spin, force)
    width, height = _box(box)
    n = cols["x"].size
    title = f"graindrag grains box {_fmt(width)} x {_fmt(height)} m"
    lines = ["# vtk DataFile Version 3.0", title, "ASCII", "DATASET POLYDATA"]
    if time is not None:
        lines += ["FIELD FieldData 1", "TIME 1 1 double", _fmt(time)]
    lines.append(f"POINTS {n} double")
    lines += [f"{_fmt(a)} {_fmt(b)} 0" for a, b in zip(cols["x"], cols["y"], strict=True)]
    lines.append(f"VERTICES {n} {2 * n}")
    lines += [f"1 {i}" for i in range(n)]
    lines.append(f"POINT_DATA {n}")
    for name in ("radius", "spin", "force"):
        lines += _vtk_scalars(name, cols[name])
    lines.append("VECTORS velocity double")
    lines += [f"{_fmt(a)} {_fmt(b)} 0" for a, b in zip(cols["vx"], cols["vy"], strict=True)]
    out = Path(path)
    out.write_text("\n".join(lines) + "\n", encoding="ascii")
    return out


def write_vtk_outline(
    path: str | os.PathLike[str], x: np.ndarray, y: np.ndarray, *, time: float | None = None
) -> Path:
    """Write a closed outline (e.g. the intruder) as legacy VTK POLYDATA with one POLYLINE."""
    px = np.asarray(x, dtype=float).ravel()
    py = np.asarray(y, dtype=float).ravel()
    if px.size != py.size or px.size < 2:
        raise ValueError("outline needs matching x and y with at least 2 points")
    if px.size > 2 and px[0] == px[-1] and py[0] == py[-1]:  # stored closed: drop the repeat
        px, py = px[:-1], py[:-1]
    m = px.size
    lines = ["# vtk DataFile Version 3.0", "graindrag intruder outline", "ASCII"]
    lines.append("DATASET POLYDATA")
    if time is not None:
        lines += ["FIELD FieldData 1", "TIME 1 1 double", _fmt(time)]
    lines.append(f"POINTS {m} double")
    lines += [f"{_fmt(a)} {_fmt(b)} 0" for a, b in zip(px, py, strict=True)]
    lines.append(f"LINES 1 {m + 2}")
    lines.append(" ".join([str(m + 1), *map(str, range(m)), "0"]))
    out = Path(path)
    out.write_text("\n".join(lines) + "\n", encoding="ascii")
    return out


def snapshot_box(ds: xr.Dataset, index: int) -> tuple[float, float]:
    """(width, height) of a snapshot's frame: the container width from the config attrs
    (else the grains' extent), and the top of the highest grain (the container has no lid)."""
    snap = ds.isel(snapshot=index)
    x = snap["grain_x"].values
    y = snap["grain_y"].values
    r = ds["grain_radius"].values
    width = float(ds.attrs.get("config.container.width", np.max(x + r)))
    return width, float(np.max(y + r))


def write_snapshot(ds: xr.Dataset, index: int, path: str | os.PathLike[str]) -> list[Path]:
    """Export snapshot ``index`` of a result dataset; the suffix picks the format.

    ``.xyz``/``.extxyz``: one extended XYZ file. ``.vtk``: the grains, plus the intruder
    outline at the snapshot's intruder position as ``<stem>_intruder.vtk`` beside it.
    Returns the paths written.
    """
    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in EXTXYZ_SUFFIXES + VTK_SUFFIXES:
        raise ValueError(
            f"unknown snapshot format {out.suffix!r}; use one of "
            f"{', '.join(EXTXYZ_SUFFIXES + VTK_SUFFIXES)}"
        )
    if "snapshot" not in ds.dims or ds.sizes["snapshot"] == 0:
        raise ValueError("the result holds no snapshots")
    n = ds.sizes["snapshot"]
    if not -n <= index < n:
        raise IndexError(f"snapshot index {index} out of range for {n} snapshots")
    snap = ds.isel(snapshot=index)
    args = [
        snap["grain_x"].values,
        snap["grain_y"].values,
        ds["grain_radius"].values,
        snap["grain_vx"].values,
        snap["grain_vy"].values,
        snap["grain_spin"].values,
        snap["grain_force"].values,
    ]
    time = float(snap["snapshot_time"])
    box = snapshot_box(ds, index)
    if suffix in EXTXYZ_SUFFIXES:
        return [write_extxyz(out, *args, box=box, time=time)]
    grains = write_vtk(out, *args, box=box, time=time)
    outline = write_vtk_outline(
        out.with_name(f"{out.stem}_intruder.vtk"),
        ds["intruder_outline_x"].values + float(snap["snapshot_intruder_x"]),
        ds["intruder_outline_y"].values + float(snap["snapshot_intruder_y"]),
        time=time,
    )
    return [grains, outline]
