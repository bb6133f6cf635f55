"""Figures from a synthetic result: structure (axes, series, disks) and saved files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from matplotlib.collections import EllipseCollection, QuadMesh
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from matplotlib.quiver import Quiver

from graindrag.plotting import (
    demo_figure,
    plot_fields,
    plot_profiles,
    plot_snapshot,
    plot_time_series,
    save,
)

# plotted data are the dataset values times exact powers of ten (m -> cm): float rounding only
RTOL = 1e-12


def labelled(ax: object, label: str) -> list:
    return [line for line in ax.lines if line.get_label() == label]


def disks(fig: Figure) -> list[EllipseCollection]:
    return [c for ax in fig.axes for c in ax.collections if isinstance(c, EllipseCollection)]


def test_time_series(synthetic_result: xr.Dataset) -> None:
    ds = synthetic_result
    fig = plot_time_series(ds)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 2
    for ax, name in zip(fig.axes, ("drag", "lift"), strict=True):
        (series,) = labelled(ax, name)
        x, y = series.get_data()
        np.testing.assert_allclose(x, 100 * ds["displacement"].values, rtol=RTOL)  # in cm
        np.testing.assert_allclose(y, ds[name].values, rtol=RTOL)
        (mean_line,) = [ln for ln in ax.lines if ln.get_label().startswith("mean")]
        assert mean_line.get_ydata()[0] == pytest.approx(ds.attrs[f"{name}_mean"], rel=RTOL)
        # two spans: the transient (vertical) and the +-sem band (horizontal)
        assert len(ax.patches) == 2
    # the transient covers samples 0..9: from 0 to the displacement of sample 9, in cm
    span = next(p for p in fig.axes[0].patches if p.get_label() == "excluded from averages")
    x0, x1 = span.get_x(), span.get_x() + span.get_width()
    assert (x0, x1) == pytest.approx((0.0, 100 * float(ds["displacement"][9])), rel=RTOL)
    assert fig.axes[1].get_xlabel() == "displacement (cm)"


def test_time_series_without_summary_attrs(synthetic_result: xr.Dataset) -> None:
    ds = synthetic_result.copy()
    for key in ("drag_mean", "drag_sem", "lift_mean", "lift_sem"):
        del ds.attrs[key]
    fig = plot_time_series(ds)
    (mean_line,) = [ln for ln in fig.axes[0].lines if ln.get_label().startswith("mean")]
    # falls back to the 10-block mean over samples 10..49 (40 = 10 blocks of 4: all used)
    expected = ds["drag"].values[10:].mean()
    assert mean_line.get_ydata()[0] == pytest.approx(expected, rel=1e-12)


def test_snapshot(synthetic_result: xr.Dataset) -> None:
    ds = synthetic_result
    fig = plot_snapshot(ds)
    # snapshot, its colour bar, the force profiles and the contact profile
    assert len(fig.axes) == 4
    (collection,) = disks(fig)
    assert len(collection.get_offsets()) == 30  # the bed is narrower than 30 cm: all grains
    snap = ds.isel(snapshot=-1)
    np.testing.assert_allclose(
        collection.get_offsets(),
        100 * np.column_stack([snap["grain_x"], snap["grain_y"]]),
        rtol=RTOL,
    )
    np.testing.assert_allclose(collection.get_array(), snap["grain_force"], rtol=RTOL)
    ax = fig.axes[0]
    assert ax.get_aspect() == 1.0
    (outline,) = [p for p in ax.patches if isinstance(p, Polygon)]
    ix, iy = float(snap["snapshot_intruder_x"]), float(snap["snapshot_intruder_y"])
    expected = 100 * np.column_stack(
        [ds["intruder_outline_x"].values + ix, ds["intruder_outline_y"].values + iy]
    )
    # the outline translated to the snapshot's intruder position, in cm (matplotlib may
    # append a closing vertex)
    np.testing.assert_allclose(outline.get_xy()[:33], expected, rtol=RTOL)
    ax_force, ax_contacts = fig.axes[2], fig.axes[3]
    assert len(ax_force.get_lines()) == 4  # drag, lift, zero line, phi = 0 marker
    used = ds["in_average"].values == 1
    phi, drag = labelled(ax_force, r"$\langle R(\phi)\rangle$ (N)")[0].get_data()
    np.testing.assert_allclose(phi, ds["phi"].values / np.pi, rtol=RTOL)
    np.testing.assert_allclose(drag, ds["profile_drag"].values[used].mean(axis=0), rtol=RTOL)
    contacts = ax_contacts.get_lines()[0].get_ydata()
    expected_n = ds["profile_contacts"].values[used].mean(axis=0)
    np.testing.assert_allclose(contacts, expected_n, rtol=RTOL)


def test_snapshot_window_and_speed(synthetic_result: xr.Dataset) -> None:
    ds = synthetic_result
    fig = plot_snapshot(ds, 0, window=(0.04, 0.04), color_by="speed")
    (collection,) = disks(fig)
    snap = ds.isel(snapshot=0)
    x, y, r = snap["grain_x"].values, snap["grain_y"].values, ds["grain_radius"].values
    ix, iy = float(snap["snapshot_intruder_x"]), float(snap["snapshot_intruder_y"])
    inside = (np.abs(x - ix) <= 0.02 + r) & (np.abs(y - iy) <= 0.02 + r)
    assert len(collection.get_offsets()) == inside.sum() < 30
    speed = np.hypot(snap["grain_vx"].values, snap["grain_vy"].values)[inside]
    np.testing.assert_allclose(collection.get_array(), speed, rtol=RTOL)
    assert fig.axes[0].get_xlim() == pytest.approx((100 * (ix - 0.02), 100 * (ix + 0.02)))
    with pytest.raises(ValueError, match="color_by"):
        plot_snapshot(ds, color_by="pressure")


def test_snapshot_spin_is_signed_and_symmetric(synthetic_result: xr.Dataset) -> None:
    ds = synthetic_result
    fig = plot_snapshot(ds, 0, color_by="spin")
    (collection,) = disks(fig)
    spin = ds["grain_spin"].values[0]
    np.testing.assert_allclose(collection.get_array(), spin, rtol=RTOL)  # signed, all 30 grains
    vmin, vmax = collection.get_clim()
    assert vmax == pytest.approx(np.percentile(np.abs(spin), 99), rel=1e-12)
    assert vmin == -vmax  # counter-clockwise and clockwise spins share one scale


def test_snapshot_wide_bed_window(synthetic_result: xr.Dataset) -> None:
    ds = synthetic_result.copy(deep=True)
    ds["grain_x"][:, 0] = 0.0  # one grain far left makes the bed wider than 30 cm
    ds["grain_x"][:, 1] = 0.9
    fig = plot_snapshot(ds, 1)
    lo, hi = fig.axes[0].get_xlim()
    assert hi - lo == pytest.approx(30.0, rel=1e-9)  # 30 cm default window
    ix = 100 * float(ds["snapshot_intruder_x"][1])
    assert (lo + hi) / 2 == pytest.approx(ix, rel=1e-9)  # centred on the intruder
    assert len(disks(fig)[0].get_offsets()) == 28


def test_fields(synthetic_result: xr.Dataset) -> None:
    ds = synthetic_result
    fig = plot_fields(ds)
    assert len(fig.axes) == 2  # image and colour bar
    ax = fig.axes[0]
    (mesh,) = [c for c in ax.collections if isinstance(c, QuadMesh)]
    # number density shown per cm^2
    np.testing.assert_allclose(
        mesh.get_array().reshape(8, 8), ds["field_number_density"].values / 1e4, rtol=RTOL
    )
    (quiver,) = [c for c in ax.collections if isinstance(c, Quiver)]
    assert quiver.N == 64
    # cells where no grain was seen (NaN velocity) carry no arrow
    assert np.count_nonzero(quiver.Umask) == int(np.isnan(ds["field_vx"].values).sum()) == 4
    (outline,) = [p for p in ax.patches if isinstance(p, Polygon)]
    expected = 100 * np.column_stack([ds["intruder_outline_x"], ds["intruder_outline_y"]])
    np.testing.assert_allclose(outline.get_xy()[:33], expected, rtol=RTOL)  # at the origin
    # a coarser arrow grid: ceil(8 / 3) = every 3rd cell -> 3 x 3 arrows
    thinned = plot_fields(ds, arrows=3)
    assert next(c for c in thinned.axes[0].collections if isinstance(c, Quiver)).N == 9
    fig = plot_fields(ds, quantity="area_fraction")
    mesh = next(c for c in fig.axes[0].collections if isinstance(c, QuadMesh))
    np.testing.assert_allclose(mesh.get_array().reshape(8, 8), ds["field_area_fraction"])


def test_profiles(synthetic_result: xr.Dataset) -> None:
    ds = synthetic_result
    fig = plot_profiles(ds)
    assert len(fig.axes) == 3
    used = ds["in_average"].values == 1
    for ax, name in zip(fig.axes, ("profile_drag", "profile_lift", "profile_contacts"), strict=1):
        data = [ln for ln in ax.lines if len(ln.get_xdata()) == 12]
        assert len(data) == 1  # one profile per panel (plus reference lines)
        x, y = data[0].get_data()
        np.testing.assert_allclose(x, ds["phi"].values / np.pi, rtol=RTOL)
        np.testing.assert_allclose(y, ds[name].values[used].mean(axis=0), rtol=RTOL)
        assert ax.get_xlim() == (-1.0, 1.0)


def test_demo_figure(synthetic_result: xr.Dataset) -> None:
    fig = demo_figure(synthetic_result)
    # drag, lift | snapshot, colour bar, force profiles, contact profile
    assert len(fig.axes) == 6
    assert len(disks(fig)[0].get_offsets()) == 30
    no_snapshots = synthetic_result.drop_dims(["snapshot", "grain"])
    assert len(demo_figure(no_snapshots).axes) == 4
    with pytest.raises(ValueError, match="no snapshots"):
        plot_snapshot(no_snapshots)


def test_save(synthetic_result: xr.Dataset, tmp_path: Path) -> None:
    fig = plot_profiles(synthetic_result)
    png, pdf = save(fig, tmp_path / "figs" / "run.v1")
    assert png == tmp_path / "figs" / "run.v1.png"
    assert pdf == tmp_path / "figs" / "run.v1.pdf"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert pdf.read_bytes()[:5] == b"%PDF-"
    assert png.stat().st_size > 1000 and pdf.stat().st_size > 1000
    # 150 dpi: the 6 x 7 inch figure is 900 x 1050 pixels (PNG IHDR width/height)
    header = png.read_bytes()[16:24]
    assert (int.from_bytes(header[:4], "big"), int.from_bytes(header[4:], "big")) == (900, 1050)
