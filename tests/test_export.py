"""Snapshot export: parse our own extended XYZ and VTK back and compare values."""

from __future__ import annotations

import shlex
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from graindrag.export import (
    EXTXYZ_PROPERTIES,
    species_labels,
    write_extxyz,
    write_snapshot,
    write_vtk,
)

# values are written with 12 significant digits: relative error <= 5e-12, so compare at 1e-11
# relative plus an absolute floor for values that are exactly 0 in one place
RTOL, ATOL = 1e-11, 1e-15
GRAIN_VARS = ("grain_x", "grain_y", "grain_vx", "grain_vy", "grain_spin", "grain_force")


def parse_extxyz(path: Path) -> tuple[dict[str, str], list[list[str]]]:
    """The header key=value pairs (quotes removed) and the per-grain rows of one frame."""
    lines = path.read_text().splitlines()
    n = int(lines[0])
    header = dict(item.split("=", 1) for item in shlex.split(lines[1]))
    rows = [line.split() for line in lines[2 : 2 + n]]
    assert len(rows) == n and len(lines) == n + 2
    return header, rows


def parse_vtk(path: Path) -> dict[str, object]:
    """A minimal reader of the legacy ASCII POLYDATA our writers produce."""
    lines = path.read_text().splitlines()
    assert lines[0] == "# vtk DataFile Version 3.0" and lines[2] == "ASCII"
    assert lines[3] == "DATASET POLYDATA"
    out: dict[str, object] = {"scalars": {}, "vectors": {}}
    i = 4
    while i < len(lines):
        words = lines[i].split()
        key = words[0]
        if key == "FIELD":
            assert lines[i + 1].split()[:3] == ["TIME", "1", "1"]
            out["time"] = float(lines[i + 2])
            i += 3
        elif key == "POINTS":
            n = int(words[1])
            out["points"] = np.array([lines[i + 1 + k].split() for k in range(n)], dtype=float)
            i += 1 + n
        elif key in ("VERTICES", "LINES"):
            cells = int(words[1])
            out[key.lower()] = [list(map(int, lines[i + 1 + k].split())) for k in range(cells)]
            assert sum(len(c) for c in out[key.lower()]) == int(words[2])
            i += 1 + cells
        elif key == "POINT_DATA":
            out["n_point_data"] = int(words[1])
            i += 1
        elif key == "SCALARS":
            assert lines[i + 1] == "LOOKUP_TABLE default"
            n = out["n_point_data"]
            out["scalars"][words[1]] = np.array(lines[i + 2 : i + 2 + n], dtype=float)
            i += 2 + n
        elif key == "VECTORS":
            n = out["n_point_data"]
            out["vectors"][words[1]] = np.array(
                [lines[i + 1 + k].split() for k in range(n)], dtype=float
            )
            i += 1 + n
        else:
            raise AssertionError(f"unexpected VTK line {lines[i]!r}")
    return out


def test_species_labels() -> None:
    r = np.array([0.0017, 0.0015, 0.0015, 0.0017 * (1 + 1e-12)])  # rounding noise: same species
    assert list(species_labels(r)) == ["L", "S", "S", "L"]
    assert list(species_labels(np.full(3, 0.002))) == ["S", "S", "S"]
    assert list(species_labels(np.array([3.0, 1.0, 2.0, 1.0]))) == ["S2", "S0", "S1", "S0"]
    assert species_labels(np.array([])).size == 0


def test_extxyz_values(synthetic_result: xr.Dataset, tmp_path: Path) -> None:
    ds = synthetic_result
    path = write_snapshot(ds, 1, tmp_path / "snap.extxyz")
    assert path == [tmp_path / "snap.extxyz"]
    header, rows = parse_extxyz(path[0])
    snap = ds.isel(snapshot=1)
    width = ds.attrs["config.container.width"]
    top = float(np.max(snap["grain_y"].values + ds["grain_radius"].values))
    lattice = np.array(header["Lattice"].split(), dtype=float)
    np.testing.assert_allclose(lattice, [width, 0, 0, 0, top, 0, 0, 0, 1], rtol=RTOL)
    assert header["Properties"] == EXTXYZ_PROPERTIES
    assert header["pbc"] == "F F F"
    assert float(header["Time"]) == pytest.approx(float(snap["snapshot_time"]), rel=RTOL)
    radius = ds["grain_radius"].values
    assert [row[0] for row in rows] == ["S" if r < 0.0016 else "L" for r in radius]
    table = np.array([row[1:] for row in rows], dtype=float)
    # columns: x y z radius vx vy vz spin force
    expected = np.column_stack(
        [
            snap["grain_x"],
            snap["grain_y"],
            np.zeros(30),
            radius,
            snap["grain_vx"],
            snap["grain_vy"],
            np.zeros(30),
            snap["grain_spin"],
            snap["grain_force"],
        ]
    )
    np.testing.assert_allclose(table, expected, rtol=RTOL, atol=ATOL)


def test_extxyz_without_time_and_bad_input(tmp_path: Path) -> None:
    one = np.ones(2)
    path = write_extxyz(tmp_path / "a.xyz", one, one, one, one, one, one, one, box=(1.0, 2.0))
    header, rows = parse_extxyz(path)
    assert "Time" not in header and len(rows) == 2
    with pytest.raises(ValueError, match="differ in length"):
        write_extxyz(tmp_path / "b.xyz", one, one, np.ones(3), one, one, one, one, box=(1, 1))
    with pytest.raises(ValueError, match="box"):
        write_extxyz(tmp_path / "b.xyz", one, one, one, one, one, one, one, box=(0.0, 1.0))


def test_vtk_values_and_intruder(synthetic_result: xr.Dataset, tmp_path: Path) -> None:
    ds = synthetic_result
    grains, intruder = write_snapshot(ds, -1, tmp_path / "snap.vtk")
    assert intruder == tmp_path / "snap_intruder.vtk"
    snap = ds.isel(snapshot=-1)
    v = parse_vtk(grains)
    assert v["time"] == pytest.approx(float(snap["snapshot_time"]), rel=RTOL)
    expected_points = np.column_stack([snap["grain_x"], snap["grain_y"], np.zeros(30)])
    np.testing.assert_allclose(v["points"], expected_points, rtol=RTOL, atol=ATOL)
    assert v["vertices"] == [[1, i] for i in range(30)]
    assert v["n_point_data"] == 30
    assert set(v["scalars"]) == {"radius", "spin", "force"}
    np.testing.assert_allclose(v["scalars"]["radius"], ds["grain_radius"], rtol=RTOL)
    np.testing.assert_allclose(v["scalars"]["spin"], snap["grain_spin"], rtol=RTOL)
    np.testing.assert_allclose(v["scalars"]["force"], snap["grain_force"], rtol=RTOL)
    expected_v = np.column_stack([snap["grain_vx"], snap["grain_vy"], np.zeros(30)])
    np.testing.assert_allclose(v["vectors"]["velocity"], expected_v, rtol=RTOL, atol=ATOL)

    o = parse_vtk(intruder)
    ox = ds["intruder_outline_x"].values[:-1] + float(snap["snapshot_intruder_x"])
    oy = ds["intruder_outline_y"].values[:-1] + float(snap["snapshot_intruder_y"])
    # the stored outline is closed (33 points, last = first): 32 distinct points written
    np.testing.assert_allclose(o["points"][:, :2], np.column_stack([ox, oy]), rtol=RTOL)
    assert o["lines"] == [[33, *range(32), 0]]  # one closed polyline


def test_write_vtk_direct(tmp_path: Path) -> None:
    x = np.array([0.1, 0.2])
    path = write_vtk(tmp_path / "g.vtk", x, x, x, x, x, x, x, box=(1.0, 1.0))
    v = parse_vtk(path)
    assert "time" not in v
    np.testing.assert_allclose(v["scalars"]["force"], x, rtol=RTOL)


def test_write_snapshot_errors(synthetic_result: xr.Dataset, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown snapshot format"):
        write_snapshot(synthetic_result, 0, tmp_path / "snap.csv")
    with pytest.raises(IndexError, match="out of range"):
        write_snapshot(synthetic_result, 2, tmp_path / "snap.xyz")
    empty = synthetic_result.drop_dims(["snapshot", "grain"])
    with pytest.raises(ValueError, match="no snapshots"):
        write_snapshot(empty, 0, tmp_path / "snap.xyz")


def test_ase_reads_extxyz(synthetic_result: xr.Dataset, tmp_path: Path) -> None:
    # ase is in the test extra: a missing ase fails here instead of skipping
    import ase.io as ase_io
    from ase.io import extxyz

    def parser(line: str) -> dict[str, object]:
        # ASE turns "species" into chemical symbols, and "L" is none: read it as a plain column
        info = extxyz.key_val_str_to_dict(line)
        info["Properties"] = info["Properties"].replace("species:", "grain_species:", 1)
        return info

    path = write_snapshot(synthetic_result, 0, tmp_path / "snap.xyz")[0]
    atoms = ase_io.read(path, format="extxyz", properties_parser=parser)
    snap = synthetic_result.isel(snapshot=0)
    expected = np.column_stack([snap["grain_x"], snap["grain_y"], np.zeros(30)])
    np.testing.assert_allclose(atoms.positions, expected, rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(atoms.arrays["radius"], synthetic_result["grain_radius"], rtol=RTOL)
    assert list(atoms.arrays["grain_species"][:2]) == ["S", "L"]
    assert atoms.info["Time"] == pytest.approx(float(snap["snapshot_time"]), rel=RTOL)
