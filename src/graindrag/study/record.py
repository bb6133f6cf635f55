"""The compact record of a study: what a reproduction commits instead of its run files.

:func:`export_study` writes, into a directory of its own (e.g.
``docs/reproduction/paper-speed-full/``):

- ``runs.csv``: one row per finished run, the columns of :data:`RUN_COLUMNS` in SI units
  (``far_field`` is the run's summary key, ``"live"`` in files older than it; the wake
  density is :func:`~.analysis.combine`'s);
- ``averaged.nc``: the :func:`~.analysis.average` dataset (seed means, standard errors and
  error bars of every series; angular profiles L(phi), R(phi), N(phi) with their errors; the
  intruder-frame velocity and density fields), floats as float32, zlib-compressed; the group
  ``runs`` holds every run's scalars (float64, as the report's ``runs`` table needs them);
  the groups ``extracts/<run stem>`` hold the parts of the few runs that figures draw one by
  one (Fig. 2's time series, Fig. 15's outline, the last snapshot of Figs. 16 and 19).

:func:`~.analysis.load_study` reads such a directory (:func:`read_compact`) in place of the
run files, so ``graindrag report DIR`` and ``graindrag figures DIR`` give the same tables and
figures from the record alone (float32 rounding aside: ~1e-7 relative). Fields can be
coarsened (``coarsen`` cells into one, a plain mean of the cells that hold grains) where a
study's fields would make the file too big to commit.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ..io import ENGINE
from .analysis import (
    FIELDS,
    _frame,
    _settle_cost_per_grain,
    average,
    combine,
)
from .sweep import RUNS_DIR

__all__ = [
    "AVERAGED_NC",
    "RUNS_CSV",
    "RUN_COLUMNS",
    "export_study",
    "is_compact",
    "read_compact",
    "read_extract",
    "runs_table",
]

RUNS_CSV = "runs.csv"
AVERAGED_NC = "averaged.nc"
#: The columns of ``runs.csv`` (issue 11), SI units.
RUN_COLUMNS = (
    "shape",
    "speed",
    "depth",
    "seed",
    "drag_mean",
    "drag_sem",
    "lift_mean",
    "lift_sem",
    "lift_top_mean",
    "lift_bottom_mean",
    "drag_top_mean",
    "drag_bottom_mean",
    "contacts_mean",
    "contacts_top_mean",
    "contacts_bottom_mean",
    "wake_density",
    "steps",
    "dt",
    "grains",
    "far_field",
    "cpu_s",
    "drag_cpu_s",
)
#: Columns written as integers.
INTEGER_COLUMNS = ("seed", "steps", "grains")
RUNS_GROUP = "runs"
EXTRACTS_GROUP = "extracts"
#: Figures that draw single runs; :func:`export_study` keeps the runs they read.
RUN_FIGURES = ("fig02", "fig15", "fig16", "fig19")
#: What those figures read of a run: time series, geometry, snapshot variables.
EXTRACT_TIME = ("displacement", "drag", "lift")
EXTRACT_STATIC = ("grain_radius", "intruder_outline_x", "intruder_outline_y")
EXTRACT_SNAPSHOT = (
    "grain_x",
    "grain_y",
    "grain_force",
    "snapshot_intruder_x",
    "snapshot_intruder_y",
    "snapshot_time",
)
COMPRESSION = {"zlib": True, "complevel": 9, "shuffle": True}


def is_compact(directory: str | Path) -> bool:
    """True for a compact record: ``averaged.nc`` there and no ``runs/`` folder."""
    d = Path(directory)
    return (d / AVERAGED_NC).is_file() and not (d / RUNS_DIR).is_dir()


# --------------------------------------------------------------------------- export
def runs_table(ds: xr.Dataset):
    """``runs.csv`` as a DataFrame: one row per finished run of a :func:`combine` dataset."""
    df = _frame(ds, [*RUN_COLUMNS[4:], "run_file"])  # in combine's order: shape, V, D, seed
    df = df[df["run_file"].astype(str) != ""].drop(columns="run_file")
    for name in INTEGER_COLUMNS:
        df[name] = df[name].round().astype("Int64")
    return df[list(RUN_COLUMNS)].reset_index(drop=True)


def _coarsened(avg: xr.Dataset, coarsen: int) -> xr.Dataset:
    """Fields averaged over ``coarsen x coarsen`` cells (cells without grains left out)."""
    if coarsen == 1 or "field_x" not in avg.dims:
        return avg
    fields = [n for n in FIELDS if n in avg]
    window = {"field_y": coarsen, "field_x": coarsen}
    coarse = avg[fields].coarsen(window, boundary="trim").mean()  # NaN cells skipped
    rest = avg.drop_vars([*fields, "field_x", "field_y"])
    out = xr.merge([rest, coarse], combine_attrs="override")
    out.attrs = dict(avg.attrs, field_coarsen=coarsen)
    return out


def _float32(ds: xr.Dataset) -> tuple[xr.Dataset, dict[str, dict[str, Any]]]:
    """Data variables as float32 (coordinates kept), and their compressed encoding."""
    out = ds.copy()
    encoding: dict[str, dict[str, Any]] = {}
    for name, var in ds.data_vars.items():
        if np.issubdtype(var.dtype, np.floating):
            out[name] = var.astype(np.float32)
            encoding[str(name)] = dict(COMPRESSION)
    return out, encoding


def _compressed(ds: xr.Dataset) -> dict[str, dict[str, Any]]:
    return {
        str(n): dict(COMPRESSION)
        for n, v in ds.data_vars.items()
        if np.issubdtype(v.dtype, np.floating)
    }


def _extract(path: str) -> xr.Dataset:
    """What the single-run figures read of one result file (last snapshot only)."""
    from ..io import read_result

    run = read_result(path)
    keep = [n for n in (*EXTRACT_TIME, *EXTRACT_STATIC, *EXTRACT_SNAPSHOT) if n in run]
    out = run[keep]
    if "snapshot" in out.dims and out.sizes["snapshot"] > 0:
        out = out.isel(snapshot=[-1])
    out.attrs = dict(run.attrs)
    return out


def _runs_used(ds: xr.Dataset, avg: xr.Dataset) -> list[str]:
    """The run files the single-run figures read (both speed axes pick the same runs)."""
    from .figures import Context, draw_figure

    ctx = Context(ds=ds, avg=avg, vs="v")
    for name in RUN_FIGURES:
        res = draw_figure(name, ctx)
        if res.figure is not None:
            res.figure.clear()
    return list(dict.fromkeys(ctx.runs_used))


def _plain_attrs(attrs: dict[str, Any]) -> dict[str, Any]:
    """Attrs netCDF can store (None dropped, bools as ints)."""
    out = {}
    for k, v in attrs.items():
        if v is None:
            continue
        out[k] = int(v) if isinstance(v, bool | np.bool_) else v
    return out


def export_study(study_dir: str | Path, out: str | Path, *, coarsen: int = 1) -> dict[str, Any]:
    """Write ``runs.csv`` and ``averaged.nc`` of a study into ``out`` (see the module doc).

    Raises ValueError when the study mixes settings (:func:`~.analysis.combine`), has no
    finished run, or ``out`` is the study directory itself. Files are written whole and then
    renamed, so a record committed while an export runs is never half-written. Returns the
    paths, the number of runs and the size of ``averaged.nc``.
    """
    study_dir, out = Path(study_dir), Path(out)
    if not (isinstance(coarsen, int) and 1 <= coarsen <= 64):
        raise ValueError(f"coarsen must be an integer from 1 to 64, got {coarsen!r}")
    if out.resolve() == study_dir.resolve():
        raise ValueError(f"--out must be a directory of its own, not the study {study_dir}")
    if is_compact(study_dir):
        raise ValueError(f"{study_dir} is already a compact record; export the study itself")
    ds = combine(study_dir, fields=True)
    if ds.attrs["runs_present"] == 0:
        raise ValueError(f"no finished runs in {study_dir}")
    avg = average(ds)
    used = _runs_used(ds, avg)
    ds.attrs["settle_core_s_per_grain"] = _settle_cost_per_grain(study_dir)
    out.mkdir(parents=True, exist_ok=True)

    table = runs_table(ds)
    csv_path = out / RUNS_CSV
    tmp_csv = out / f".{RUNS_CSV}.partial"
    table.to_csv(tmp_csv, index=False, float_format="%.10g")

    file_names = np.array([Path(p).name if p else "" for p in ds["run_file"].values.ravel()])
    names = ds["run_file"].copy(data=file_names.astype(object).reshape(ds["run_file"].shape))
    runs = ds.drop_vars(
        [n for n, v in ds.data_vars.items() if set(v.dims) - set(ds["drag_mean"].dims)]
        + [c for c in ("phi", "field_x", "field_y") if c in ds.coords]
    ).assign(run_file=names)
    runs.attrs = _plain_attrs(ds.attrs)
    root, encoding = _float32(_coarsened(avg, coarsen))
    root.attrs = _plain_attrs(dict(ds.attrs, **root.attrs, runs_exported=int(len(table))))
    nc_path = out / AVERAGED_NC
    tmp_nc = out / f".{AVERAGED_NC}.partial"
    tmp_nc.unlink(missing_ok=True)
    root.to_netcdf(tmp_nc, engine=ENGINE, encoding=encoding)
    runs.to_netcdf(tmp_nc, mode="a", group=RUNS_GROUP, engine=ENGINE, encoding=_compressed(runs))
    for path in used:
        ext, enc = _float32(_extract(path))
        ext.attrs = _plain_attrs(ext.attrs)
        group = f"{EXTRACTS_GROUP}/{Path(path).stem}"
        ext.to_netcdf(tmp_nc, mode="a", group=group, engine=ENGINE, encoding=enc)
    os.replace(tmp_csv, csv_path)
    os.replace(tmp_nc, nc_path)
    return {
        "runs_csv": csv_path,
        "averaged_nc": nc_path,
        "runs": int(len(table)),
        "runs_planned": int(ds.attrs["runs_planned"]),
        "extracts": len(used),
        "averaged_mb": nc_path.stat().st_size / 1e6,
    }


# --------------------------------------------------------------------------- reading
def _float64(ds: xr.Dataset) -> xr.Dataset:
    for name, var in ds.data_vars.items():
        if var.dtype == np.float32:
            ds[name] = var.astype(np.float64)
    return ds


def _objects(ds: xr.Dataset) -> xr.Dataset:
    """String coordinates and variables back to the object arrays :func:`combine` makes."""
    for name in ("shape",):
        if name in ds.coords:
            ds = ds.assign_coords({name: ds[name].values.astype(object)})
    for name in ("run_file", "far_field"):
        if name in ds:
            ds[name] = ds[name].copy(data=ds[name].values.astype(object))
    return ds


def read_compact(directory: str | Path) -> tuple[xr.Dataset, xr.Dataset]:
    """The (per-run, averaged) datasets of a compact record, as :func:`~.analysis.load_study`
    returns them for a study: the per-run one holds scalars only (no profiles or fields) and
    ``attrs["compact_record"]``, the path of ``averaged.nc`` (its extracts stand in for the
    run files)."""
    path = Path(directory) / AVERAGED_NC
    if not path.is_file():
        raise ValueError(f"{directory} holds no {AVERAGED_NC}")
    try:
        with xr.open_dataset(path, engine=ENGINE) as f:
            avg = _objects(_float64(f.load()))
        with xr.open_dataset(path, group=RUNS_GROUP, engine=ENGINE) as f:
            ds = _objects(f.load())
    except (OSError, KeyError) as exc:
        raise ValueError(f"{path} is not a compact study record ({exc})") from exc
    ds.attrs["compact_record"] = str(path)
    ds.attrs["study_dir"] = str(directory)
    avg.attrs["study_dir"] = str(directory)
    return ds, avg


def read_extract(record: str | Path, run_file: str) -> xr.Dataset | None:
    """The extract of run ``run_file`` (a file name or path) kept in ``record`` (an
    ``averaged.nc``), float64; None when the record keeps none."""
    group = f"{EXTRACTS_GROUP}/{Path(run_file).stem}"
    try:
        with xr.open_dataset(record, group=group, engine=ENGINE) as f:
            return _float64(f.load())
    except (OSError, KeyError, ValueError):
        return None


def summary_line(result: dict[str, Any]) -> str:
    """One line for the console: runs exported of those planned, extracts, file size."""
    return (
        f"{result['runs']} of {result['runs_planned']} planned runs -> {result['runs_csv']}, "
        f"{result['averaged_nc']} ({result['averaged_mb']:.2f} MB, "
        f"{result['extracts']} run extracts)"
    )
