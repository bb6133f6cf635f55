"""A study as one dataset: seed averages, fits with uncertainties, the trail onset, the report.

:func:`combine` reads every complete run file of a study into one :class:`xarray.Dataset`
with dims ``(shape, speed, depth, seed)``: the summary scalars of each run (``drag_mean``,
``drag_sem``, ``lift_top_mean``, ... ``contacts_bottom_sem``, costs), the time-averaged
angular profiles (``profile_*`` over ``phi``), the flow fields (``field_*`` over ``field_y,
field_x``; ~0.1 MB per run, so even the 720-run full study holds them in ~90 MB) and the
wake density (below). A run that is missing is NaN. ``froude`` (Fr = V^2 / (g d_I)) is a
coordinate along ``speed``.

:func:`average` takes the mean over seeds and its standard error ``std(ddof=1)/sqrt(n)``
with ``n`` the seeds present; where only one seed is present the error bar is that run's own
block-averaged time error (stored in its file) instead of NaN.

Fits (:func:`fit_along`) are weighted linear least squares with sigma = the error bar
``X_err`` of :func:`average` (the standard error over seeds, floored by the runs' own
time-averaging error):
parameter errors from the covariance ``(X^T W X)^-1``, scaled up (never down) by the reduced
chi-square where the points scatter more than their error bars allow (Birge ratio); without
usable error bars the fit is unweighted and the covariance scaled by the residual variance.
Models: drag = a + b V^2 per (shape, depth) (Figs. 3-5), drag = c + e D per (shape, speed)
(Figs. 6, 7), top and bottom lift = a + b V^2 per (shape, depth) (Fig. 17, "quadratic fits").

Trail onset (Sec. IV): the estimate V* = sqrt((d + d_I) g / 2) with d the mean grain
diameter (paper: 37.5 cm/s) is set beside three measured regime changes, each the speed at
which a quantity first falls halfway from its value at the slowest speed to its mean over the
fastest third of the speeds (linear interpolation between grid speeds, NaN where it does not
fall): the total contact number (Fig. 18), the fraction of contacts on the rear half
``|phi| > pi/2`` (Fig. 14: at high V contacts only on the leading side), and the wake
density, the mean number density in a box one intruder radius R deep behind the rear point
(``-2R < x < -R``, ``|y| < R/2``, intruder frame) over the packed density (75th percentile
of the window's cells that hold grains), ~1 without a trail and ~0 in the trail of Fig. 15.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ..config import RunConfig, flatten_for_attrs
from ..experiment import SUMMARY_SERIES
from ..io import ENGINE, FORMAT_VERSION
from ..physics import froude, trail_onset_speed
from .spec import RunPoint, run_name
from .sweep import BEDS_DIR, RUNS_DIR, SETTLE_PREFIX, read_spec

__all__ = [
    "Fit",
    "average",
    "combine",
    "fit_along",
    "fit_drag_power",
    "power_fit",
    "fit_drag_depth",
    "fit_drag_speed",
    "fit_lift_speed",
    "curve_extremum",
    "curve_features",
    "halfway_speed",
    "linear_fit",
    "load_study",
    "report_tables",
    "seed_consistency",
    "seed_consistency_table",
    "sign_change",
    "trail_onset",
    "write_report",
]

#: Per-run scalars taken from each result file's attrs (besides the series means/errors).
EXTRA_SCALARS = (
    "depth_measured",
    "surface_height",
    "grains",
    "steps",
    "dt",
    "samples_averaged",
    "wall_s",
    "cpu_s",
    "drag_cpu_s",
    "drag_wall_s",
    "particle_steps_per_s",
    "bed_from_cache",
    "field_samples",
)
SERIES_SCALARS = tuple(f"{s}_{k}" for s in SUMMARY_SERIES for k in ("mean", "sem"))
PROFILES = ("profile_drag", "profile_lift", "profile_contacts")
FIELDS = ("field_number_density", "field_area_fraction", "field_vx", "field_vy")
#: Config keys that differ between the runs of one study by design.
VARYING_CONFIG = frozenset({"intruder.shape", "drag.speed", "drag.depth", "bed.seed"})
#: Numerical settings a study is most likely to mix when it is resumed with new settings:
#: listed first, value by value, when runs disagree.
NUMERICS_CONFIG = ("config.numerics.dt_fraction", "config.numerics.far_field")
#: Summary key of the far-field treatment; files written before it existed ran "live".
FAR_FIELD_DEFAULT = "live"
#: A mix of settings names at most this many files of each minority value.
MIX_FILES_SHOWN = 3
#: Above this many bytes of fields the combined dataset leaves them out.
FIELD_MEMORY_LIMIT = 2e9
#: Packed-density reference of the wake ratio: this percentile of the cells holding grains
#: (the window may reach above the surface or past the walls, where cells are empty).
PACKED_PERCENTILE = 75.0


# --------------------------------------------------------------------------- combining
def run_files(study_dir: str | Path) -> list[Path]:
    """Result files of a study: ``study_dir/runs/*.nc`` (or ``study_dir/*.nc``), sorted."""
    base = Path(study_dir)
    directory = base / RUNS_DIR if (base / RUNS_DIR).is_dir() else base
    return sorted(p for p in directory.glob("*.nc") if not p.name.startswith("."))


def _wake_density(ds: xr.Dataset, radius: float) -> float:
    """Mean number density behind the rear point over the packed density (module doc)."""
    if "field_number_density" not in ds:
        return math.nan
    rho = ds["field_number_density"].values
    fx, fy = ds["field_x"].values, ds["field_y"].values
    in_x = (fx > -2.0 * radius) & (fx < -radius)
    in_y = np.abs(fy) < 0.5 * radius
    filled = rho[np.isfinite(rho) & (rho > 0)]
    packed = float(np.percentile(filled, PACKED_PERCENTILE)) if filled.size else 0.0
    if not (in_x.any() and in_y.any()) or packed <= 0.0:
        return math.nan
    return float(np.nanmean(rho[np.ix_(in_y, in_x)]) / packed)


def _read_run(path: Path, fields: bool) -> dict[str, Any] | None:
    """Attrs, time-averaged profiles, fields and wake density of one run file; None when
    the file is not a complete result (the checks of :func:`graindrag.io.is_complete`, done
    here on the one opening: opening a file costs more than reading what is kept)."""
    try:
        return _read_complete_run(path, fields)
    except Exception:  # truncated or corrupt: h5py/h5netcdf raise OSError, KeyError, ...
        return None


def _read_complete_run(path: Path, fields: bool) -> dict[str, Any] | None:
    with xr.open_dataset(path, engine=ENGINE, decode_times=False) as ds:
        attrs = dict(ds.attrs)
        if attrs.get("complete") != 1 or attrs.get("format_version") != FORMAT_VERSION:
            return None
        mask = ds["in_average"].values == 1 if "in_average" in ds else None
        if mask is None or not mask.any():
            mask = np.ones(ds.sizes["time"], dtype=bool)
        rec: dict[str, Any] = {"attrs": attrs, "path": path}
        rec["far_field"] = str(attrs.get("far_field", FAR_FIELD_DEFAULT))
        rec["phi"] = ds["phi"].values
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            rec["profiles"] = {
                name: np.nanmean(ds[name].values[mask], axis=0) for name in PROFILES if name in ds
            }
        radius = 0.5 * float(attrs.get("config.intruder.diameter", math.nan))
        rec["wake_density"] = _wake_density(ds, radius)
        if fields and "field_x" in ds:
            rec["field_x"] = ds["field_x"].values
            rec["field_y"] = ds["field_y"].values
            rec["fields"] = {name: ds[name].values for name in FIELDS if name in ds}
    return rec


def _config_attrs(attrs: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in attrs.items() if k.startswith("config.")}


def _value(v: Any) -> Any:
    return v.item() if hasattr(v, "item") and getattr(v, "size", 1) == 1 else v


def _config_defaults() -> dict[str, Any]:
    """``config.*`` attrs of the default run config: the value a file written before a
    setting existed ran with (e.g. ``numerics.far_field = "live"``)."""
    try:
        flat = flatten_for_attrs(RunConfig())
    except Exception:  # a default that no longer validates: compare what the files hold
        return {}
    return {f"config.{k}": v for k, v in flat.items()}


def _mix_text(key: str, groups: dict[str, list[str]]) -> str:
    """``key: v1 (n runs), v2 (m runs: a.nc, b.nc, ...)``: most common value first, files
    named for the others."""
    parts = []
    for k, (value, files) in enumerate(sorted(groups.items(), key=lambda kv: -len(kv[1]))):
        text = f"{value} ({len(files)} run{'s' if len(files) != 1 else ''}"
        if k > 0:
            shown = ", ".join(files[:MIX_FILES_SHOWN])
            text += f": {shown}{', ...' if len(files) > MIX_FILES_SHOWN else ''}"
        parts.append(text + ")")
    return f"{key[7:]}: {', '.join(parts)}"


def _check_common(records: list[dict[str, Any]]) -> dict[str, Any]:
    """The config shared by every run; ValueError listing, key by key, the values and how
    many runs hold each where runs disagree (numerics.dt_fraction and numerics.far_field
    first). A key a file lacks counts as its default value."""
    defaults = _config_defaults()
    configs = [{k: _value(v) for k, v in _config_attrs(rec["attrs"]).items()} for rec in records]
    keys = sorted({k for cfg in configs for k in cfg if k[7:] not in VARYING_CONFIG})
    common: dict[str, Any] = {}
    mixes: dict[str, dict[str, list[str]]] = {}
    for key in keys:
        groups: dict[str, list[str]] = {}
        first: dict[str, Any] = {}
        for rec, cfg in zip(records, configs, strict=True):
            value = cfg.get(key, defaults.get(key))
            groups.setdefault(repr(value), []).append(rec["path"].name)
            first.setdefault(repr(value), value)
        if len(groups) > 1:
            mixes[key] = groups
        else:
            common[key] = next(iter(first.values()))
    if mixes:
        order = sorted(mixes, key=lambda k: (k not in NUMERICS_CONFIG, k))
        text = "; ".join(_mix_text(k, mixes[k]) for k in order)
        raise ValueError(
            f"the runs of this study were made with different parameters ({text}); "
            "put studies with different parameters in different directories "
            "(or move the odd runs out of this one)"
        )
    return common


def _key(value: float) -> float:
    """Grid coordinate from a float attr (rounded, so 0.618 and 0.6180000000001 agree)."""
    return round(float(value), 9)


def combine(study_dir: str | Path, *, fields: bool = True) -> xr.Dataset:
    """Every run of a study on the grid ``(shape, speed, depth, seed)``, NaN where missing.

    The grid is the union of the runs found and, when ``study.json`` is there, the runs the
    study asks for; files not in that spec are left out (a note lists them in
    ``attrs["ignored_files"]``). Variables: the summary scalars, ``profile_*(.., phi)``,
    ``field_*(.., field_y, field_x)`` (unless ``fields=False`` or over 2 GB), ``wake_density``
    and ``run_file`` (path, "" if missing). Attrs: the shared ``config.*`` values and
    ``d_intruder``, ``gravity``, ``d_grain_mean``.
    """
    study_dir = Path(study_dir)
    spec = read_spec(study_dir)
    wanted: dict[str, RunPoint] | None = None
    if spec is not None:
        wanted = {run_name(p): p for p in spec.points()}
    records: list[dict[str, Any]] = []
    ignored: list[str] = []
    for path in run_files(study_dir):
        if wanted is not None and path.name not in wanted:
            ignored.append(path.name)
            continue
        rec = _read_run(path, fields)
        if rec is not None:
            records.append(rec)
    points = set()
    for rec in records:
        a = rec["attrs"]
        points.add((str(a["shape"]), _key(a["speed"]), _key(a["depth"]), int(a["seed"])))
    for p in (wanted or {}).values():
        points.add((p.shape, _key(p.speed), _key(p.depth), int(p.seed)))
    if not points:
        raise ValueError(f"no runs in {study_dir} (and no study.json naming any)")
    shapes = sorted({p[0] for p in points}, key=_shape_order)
    speeds = sorted({p[1] for p in points})
    depths = sorted({p[2] for p in points})
    seeds = sorted({p[3] for p in points})
    shape4 = (len(shapes), len(speeds), len(depths), len(seeds))
    dims = ("shape", "speed", "depth", "seed")
    index: dict[str, dict[Any, int]] = {
        "shape": {s: i for i, s in enumerate(shapes)},
        "speed": {v: i for i, v in enumerate(speeds)},
        "depth": {v: i for i, v in enumerate(depths)},
        "seed": {v: i for i, v in enumerate(seeds)},
    }
    data = {name: np.full(shape4, np.nan) for name in (*SERIES_SCALARS, *EXTRA_SCALARS)}
    data["wake_density"] = np.full(shape4, np.nan)
    run_file = np.full(shape4, "", dtype=object)
    far_field = np.full(shape4, "", dtype=object)
    common = _check_common(records) if records else {}
    phi = records[0]["phi"] if records else np.zeros(0)
    prof = {name: np.full((*shape4, phi.size), np.nan) for name in PROFILES}
    field_arrays: dict[str, np.ndarray] = {}
    with_fields = fields and bool(records) and "fields" in records[0]
    if with_fields:
        fy, fx = records[0]["field_y"], records[0]["field_x"]
        n_bytes = 8 * len(FIELDS) * math.prod(shape4) * fy.size * fx.size
        if n_bytes > FIELD_MEMORY_LIMIT:
            with_fields = False
        else:
            field_arrays = {n: np.full((*shape4, fy.size, fx.size), np.nan) for n in FIELDS}
    for rec in records:
        a = rec["attrs"]
        i = (
            index["shape"][str(a["shape"])],
            index["speed"][_key(a["speed"])],
            index["depth"][_key(a["depth"])],
            index["seed"][int(a["seed"])],
        )
        for name in (*SERIES_SCALARS, *EXTRA_SCALARS):
            if name in a:
                data[name][i] = float(a[name])
        data["wake_density"][i] = rec["wake_density"]
        run_file[i] = str(rec["path"])
        far_field[i] = rec["far_field"]
        for name, values in rec["profiles"].items():
            if values.shape == phi.shape:
                prof[name][i] = values
        if with_fields:
            for name, values in rec.get("fields", {}).items():
                if name in field_arrays and values.shape == field_arrays[name].shape[-2:]:
                    field_arrays[name][i] = values
    ds = xr.Dataset(
        {name: (dims, values) for name, values in data.items()},
        coords={
            "shape": ("shape", np.array(shapes, dtype=object)),
            "speed": ("speed", np.array(speeds), {"units": "m s-1", "long_name": "drag speed"}),
            "depth": ("depth", np.array(depths), {"units": "m", "long_name": "depth"}),
            "seed": ("seed", np.array(seeds, dtype=np.int64)),
        },
    )
    ds["run_file"] = (dims, run_file)
    ds["far_field"] = (dims, far_field)
    if phi.size:
        ds = ds.assign_coords(phi=("phi", phi, {"units": "rad"}))
        for name, values in prof.items():
            ds[name] = ((*dims, "phi"), values)
    if with_fields:
        ds = ds.assign_coords(
            field_y=("field_y", fy, {"units": "m"}), field_x=("field_x", fx, {"units": "m"})
        )
        for name, values in field_arrays.items():
            ds[name] = ((*dims, "field_y", "field_x"), values)
    ds.attrs.update(common)
    ds.attrs.update(_physical_attrs(common))
    ds.attrs["runs_present"] = len(records)
    ds.attrs["runs_planned"] = len(points)
    ds.attrs["ignored_files"] = ", ".join(ignored)
    ds.attrs["study_dir"] = str(study_dir)
    return ds.assign_coords(
        froude=(
            "speed",
            [froude(v, ds.attrs["gravity"], ds.attrs["d_intruder"]) for v in speeds],
            {"units": "1", "long_name": "Fr = V^2/(g d_I)"},
        )
    )


def _shape_order(shape: str) -> tuple[int, str]:
    order = ("circle", "half_circle", "inverted_half_circle")
    return (order.index(shape) if shape in order else len(order), shape)


def _physical_attrs(common: dict[str, Any]) -> dict[str, float]:
    """g, d_I and the mean grain diameter from the shared config (paper defaults if absent)."""
    g = float(common.get("config.container.gravity", 9.81))
    d_i = float(common.get("config.intruder.diameter", 0.0254))
    diam = common.get("config.grains.diameters", "[0.003, 0.0034]")
    d = json.loads(diam) if isinstance(diam, str) else list(diam)
    f = float(common.get("config.grains.fraction_small", 0.5))
    small, large = sorted(float(x) for x in d)
    return {"gravity": g, "d_intruder": d_i, "d_grain_mean": f * small + (1.0 - f) * large}


# --------------------------------------------------------------------------- seed averages
def _seed_mean_sem(mean: xr.DataArray, own_sem: xr.DataArray | None) -> tuple[Any, Any, Any]:
    """Mean over seeds, its standard error, seeds present (one seed: the run's own error)."""
    n = mean.count("seed")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        m = mean.mean("seed", skipna=True)
        sem = mean.std("seed", ddof=1, skipna=True) / np.sqrt(n.where(n > 0))
        if own_sem is not None:
            single = own_sem.where(mean.notnull()).mean("seed", skipna=True)
            sem = xr.where(n == 1, single, sem)
    return m, sem, n


def seed_consistency(ds: xr.Dataset) -> xr.Dataset:
    """Whether the seeds scatter as much as the runs' own time-block errors say, per cell.

    For each series ``X`` and grid cell with two or more seeds: ``X_chi2`` = sum over seeds of
    ``(x_i - x_w)^2 / sem_i^2`` (``x_w`` the error-weighted mean) and ``X_dof`` = seeds - 1;
    NaN and 0 where a cell has fewer than two seeds. For two seeds ``X_chi2`` is the squared
    seed difference in units of its combined error, ``(x_1 - x_0)^2 / (sem_0^2 + sem_1^2)``.
    Pooled over many cells (:func:`seed_consistency_table`), chi2/dof near 1 says the time
    errors are honest error bars of a run; above 1, beds differ by more than they say (the
    seed scatter dominates); below 1, they overstate it. This tests the ``X_err`` of
    :func:`average` with few seeds, where the seed scatter alone is not a usable error.
    """
    out = xr.Dataset(coords={k: v for k, v in ds.coords.items() if "seed" not in v.dims})
    for s in SUMMARY_SERIES:
        x, sem = ds[f"{s}_mean"], ds[f"{s}_sem"]
        w = (1.0 / sem**2).where(x.notnull() & (sem > 0))
        n = w.count("seed")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            xw = (w * x).sum("seed") / w.sum("seed")
            chi2 = (w * (x - xw) ** 2).sum("seed", min_count=1)
        out[f"{s}_chi2"] = chi2.where(n >= 2)
        out[f"{s}_dof"] = (n - 1).clip(min=0)
    return out


# chi2/dof above which a cell's seeds disagree: for two seeds, a gap beyond 2 combined errors
SEED_TAIL_CHI2_RED = 4.0


def seed_consistency_table(ds: xr.Dataset):
    """:func:`seed_consistency` pooled over the cells with two or more seeds, a row per series:
    ``cells``, ``dof``, ``chi2_red`` (sum of chi2 over sum of dof), ``scatter_ratio``
    (its square root: the seed scatter in units of the time errors) and ``cells_beyond_2``
    (cells whose chi2/dof exceeds ``SEED_TAIL_CHI2_RED``, 4: for two seeds a difference
    beyond 2 combined errors).
    A series without scatter to speak of (chi2/dof below 1e-6: one the runs impose) has no
    row; the table is empty where no cell has two seeds."""
    import pandas as pd

    check = seed_consistency(ds)
    rows = []
    for s in SUMMARY_SERIES:
        chi2, dof = check[f"{s}_chi2"], check[f"{s}_dof"]  # chi2 is NaN where dof is 0
        cells = int(chi2.count())
        if cells == 0:
            continue
        total_dof = int(dof.sum())
        chi2_red = float(chi2.sum()) / total_dof
        if chi2_red < 1e-6:  # imposed, not measured (the speed of a dragged intruder)
            continue
        beyond = int((chi2 / dof > SEED_TAIL_CHI2_RED).sum())
        rows.append((s, cells, total_dof, chi2_red, math.sqrt(chi2_red), beyond))
    columns = ["series", "cells", "dof", "chi2_red", "scatter_ratio", "cells_beyond_2"]
    return pd.DataFrame(rows, columns=columns)


def average(ds: xr.Dataset) -> xr.Dataset:
    """Mean and standard error over seeds of a :func:`combine` dataset.

    For each series ``X`` (drag, lift, lift_top, ..., contacts_bottom): ``X`` (mean),
    ``X_sem`` (over seeds), ``X_sem_time`` (the runs' own time-averaging errors carried to
    the mean, ``sqrt(sum sem_i^2)/n``) and ``X_err`` (the larger of the two: the error bar of
    figures and the sigma of fits, since with few seeds the seed scatter alone can come out
    far too small: two seeds agreeing by chance give a near-zero error); ``n_seeds``
    (seeds present, of ``drag``); ``profile_*`` with ``profile_*_sem``;
    ``field_*`` (means); ``wake_density`` with its error; other scalars as means.
    """
    out = xr.Dataset(coords={k: v for k, v in ds.coords.items() if "seed" not in v.dims})
    for s in SUMMARY_SERIES:
        m, sem, n = _seed_mean_sem(ds[f"{s}_mean"], ds[f"{s}_sem"])
        out[s], out[f"{s}_sem"] = m, sem
        own = ds[f"{s}_sem"].where(ds[f"{s}_mean"].notnull())
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            sem_time = np.sqrt((own**2).sum("seed", min_count=1)) / n.where(n > 0)
        out[f"{s}_sem_time"] = sem_time
        out[f"{s}_err"] = xr.where(sem.isnull() | (sem_time > sem), sem_time, sem)
        if s == "drag":
            out["n_seeds"] = n
    for name in (*PROFILES, "wake_density"):
        if name in ds:
            m, sem, _ = _seed_mean_sem(ds[name], None)
            out[name], out[f"{name}_sem"] = m, sem
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for name in (*FIELDS, *EXTRA_SCALARS):
            if name in ds:
                out[name] = ds[name].mean("seed", skipna=True)
    out.attrs = dict(ds.attrs)
    return out


# --------------------------------------------------------------------------- fits
@dataclass
class Fit:
    """A linear least-squares fit: parameter values, errors and covariance, chi-square."""

    names: tuple[str, ...]
    values: np.ndarray
    errors: np.ndarray
    cov: np.ndarray
    chi2: float
    dof: int
    weighted: bool

    @property
    def chi2_red(self) -> float:
        return self.chi2 / self.dof if self.dof > 0 else math.nan

    def __getitem__(self, name: str) -> tuple[float, float]:
        i = self.names.index(name)
        return float(self.values[i]), float(self.errors[i])


def linear_fit(
    design: np.ndarray, y: np.ndarray, sigma: np.ndarray | None, names: Sequence[str]
) -> Fit:
    """Least squares of ``y = design @ p`` (weighted by ``1/sigma^2`` where usable).

    Errors: ``(X^T W X)^-1`` scaled by the reduced chi-square when that exceeds 1 (weighted),
    or ``s^2 (X^T X)^-1`` with the residual variance ``s^2`` (unweighted); NaN without a
    degree of freedom for the residual variance.
    """
    X = np.asarray(design, dtype=float)
    y = np.asarray(y, dtype=float)
    n, p = X.shape
    if n < p:
        raise ValueError(f"{n} points cannot fix {p} parameters")
    weighted = sigma is not None and bool(np.all(np.isfinite(sigma)) and np.all(sigma > 0))
    w = 1.0 / np.asarray(sigma, dtype=float) ** 2 if weighted else np.ones(n)
    xtwx = X.T @ (w[:, None] * X)
    cov = np.linalg.pinv(xtwx)
    values = cov @ (X.T @ (w * y))
    resid = y - X @ values
    chi2 = float(np.sum(w * resid**2))
    dof = n - p
    if weighted:
        if dof > 0 and chi2 / dof > 1.0:
            cov = cov * (chi2 / dof)
    else:
        cov = cov * (chi2 / dof) if dof > 0 else np.full_like(cov, np.nan)
    errors = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    return Fit(tuple(names), values, errors, cov, chi2, dof, weighted)


Model = tuple[tuple[str, ...], Callable[[np.ndarray], np.ndarray]]
#: ``y = a + b V^2`` (quadratic drag law, Figs. 3-5 and 17).
QUADRATIC: Model = (("a", "b"), lambda v: np.column_stack([np.ones_like(v), v**2]))
#: ``y = c + e D`` (hydrostatic drag, Figs. 6-7).
LINEAR: Model = (("c", "e"), lambda d: np.column_stack([np.ones_like(d), d]))


def fit_along(avg: xr.Dataset, var: str, along: str, model: Model) -> xr.Dataset:
    """Fit ``var`` against coordinate ``along`` for each combination of the other grid dims.

    Returns ``<param>``, ``<param>_err``, ``chi2_red``, ``n_points`` and ``weighted`` over the
    remaining dims; NaN where fewer points than parameters are present.
    """
    names, features = model

    def fit(x: np.ndarray, y: np.ndarray, sigma: np.ndarray | None) -> Fit:
        return linear_fit(features(x), y, sigma, names)

    out = _fit_each(avg, var, along, names, fit, len(names))
    out.attrs["model"] = _model_text(names, along)
    return out


def _fit_each(
    avg: xr.Dataset,
    var: str,
    along: str,
    names: Sequence[str],
    fit: Callable[[np.ndarray, np.ndarray, np.ndarray | None], Fit],
    min_points: int,
) -> xr.Dataset:
    """``fit(x, y, sigma)`` of ``var`` against ``along`` for each combination of the other
    dims (sigma: the error bars where all are usable, else None); NaN below ``min_points``
    points or where the fit raises ``RuntimeError``/``ValueError`` (no convergence)."""
    cells = _Cells(avg, var, along)
    res = cells.empty(*names, *(f"{n}_err" for n in names), "chi2_red", "n_points", "weighted")
    for idx, x, y, s in cells:
        ok = np.isfinite(y)
        res["n_points"][idx] = ok.sum()
        if ok.sum() < min_points:
            continue
        sigma = s[ok] if s is not None and np.all(np.isfinite(s[ok]) & (s[ok] > 0)) else None
        try:
            result = fit(x[ok], y[ok], sigma)
        except (RuntimeError, ValueError):
            continue
        for name in names:
            res[name][idx], res[f"{name}_err"][idx] = result[name]
        res["chi2_red"][idx] = result.chi2_red
        res["weighted"][idx] = float(result.weighted)
    return cells.dataset(res)


class _Cells:
    """The curves of ``var`` against ``along``, one per combination of the other grid dims:
    iterating gives ``(index, x, y, error bars or None)``; :meth:`dataset` gathers per-cell
    results into a Dataset over those dims."""

    def __init__(self, avg: xr.Dataset, var: str, along: str) -> None:
        self.y = avg[var].transpose(..., along)
        err_name = f"{var}_err" if f"{var}_err" in avg else f"{var}_sem"
        self.err = avg[err_name].transpose(..., along) if err_name in avg else None
        self.x = avg[along].values
        self.dims = [d for d in self.y.dims if d != along]
        self.shape = tuple(avg.sizes[d] for d in self.dims)
        self.coords = {d: avg[d] for d in self.dims}
        self.var, self.along = var, along

    def empty(self, *keys: str) -> dict[str, np.ndarray]:
        """One NaN array per result key, shaped like the cells."""
        return {k: np.full(self.shape, np.nan) for k in keys}

    def __iter__(self) -> Iterator[tuple[tuple[int, ...], np.ndarray, np.ndarray, Any]]:
        for idx in np.ndindex(*self.shape):
            err = self.err.values[idx] if self.err is not None else None
            yield idx, self.x, self.y.values[idx], err

    def dataset(self, res: dict[str, np.ndarray]) -> xr.Dataset:
        out = xr.Dataset({k: (tuple(self.dims), v) for k, v in res.items()}, coords=self.coords)
        out.attrs.update(variable=self.var, along=self.along)
        return out


def _model_text(names: Sequence[str], along: str) -> str:
    sym = {"speed": "V", "depth": "D"}.get(along, along)
    return (
        f"{names[0]} + {names[1]} {sym}^2"
        if names == ("a", "b")
        else f"{names[0]} + {names[1]} {sym}"
    )


def fit_drag_speed(avg: xr.Dataset) -> xr.Dataset:
    """drag = a + b V^2 per (shape, depth)."""
    return fit_along(avg, "drag", "speed", QUADRATIC)


def power_fit(v: np.ndarray, y: np.ndarray, sigma: np.ndarray | None) -> Fit:
    """Least squares of ``y = a + b v^n`` with a free exponent ``n`` (a nonlinear fit).

    Started from the quadratic fit (n = 2), with ``n`` kept in (0.2, 6); errors follow
    :func:`linear_fit`'s convention (scaled up by the reduced chi-square when it exceeds 1,
    from the residual variance when unweighted). Needs 4 points for a residual degree of
    freedom; raises ``ValueError`` with fewer than 3.
    """
    from scipy.optimize import curve_fit

    v = np.asarray(v, dtype=float)
    y = np.asarray(y, dtype=float)
    if v.size < 3:
        raise ValueError(f"{v.size} points cannot fix 3 parameters")
    weighted = sigma is not None and bool(np.all(np.isfinite(sigma)) and np.all(sigma > 0))
    start = linear_fit(QUADRATIC[1](v), y, sigma if weighted else None, QUADRATIC[0])
    scale = float(np.max(v))  # fit in v / max(v): b keeps the size of the data

    def model(x: np.ndarray, a: float, b: float, n: float) -> np.ndarray:
        return a + b * (x / scale) ** n

    p0 = (start.values[0], start.values[1] * scale**2, 2.0)
    bounds = ([-np.inf, -np.inf, 0.2], [np.inf, np.inf, 6.0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # an undetermined covariance comes back as inf
        values, cov = curve_fit(
            model, v, y, p0=p0, sigma=sigma if weighted else None,
            absolute_sigma=weighted, bounds=bounds, maxfev=20000,
        )  # fmt: skip
    w = 1.0 / np.asarray(sigma, dtype=float) ** 2 if weighted else np.ones(v.size)
    chi2 = float(np.sum(w * (y - model(v, *values)) ** 2))
    dof = v.size - 3
    if weighted and dof > 0 and chi2 / dof > 1.0:
        cov = cov * (chi2 / dof)
    if not weighted and dof <= 0:
        cov = np.full_like(cov, np.nan)
    # back to b of y = a + b v^n (v in its own units)
    jac = np.diag([1.0, scale ** -values[2], 1.0])
    jac[1, 2] = -values[1] * scale ** -values[2] * math.log(scale)
    values = np.array([values[0], values[1] * scale ** -values[2], values[2]])
    cov = jac @ cov @ jac.T
    errors = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    return Fit(("a", "b", "n"), values, errors, cov, chi2, dof, weighted)


def fit_drag_power(avg: xr.Dataset) -> xr.Dataset:
    """drag = a + b V^n with a free exponent n, per (shape, depth); NaN below 4 speeds."""
    out = _fit_each(avg, "drag", "speed", ("a", "b", "n"), power_fit, 4)
    out.attrs["model"] = "a + b V^n"
    return out


def fit_drag_depth(avg: xr.Dataset) -> xr.Dataset:
    """drag = c + e D per (shape, speed)."""
    return fit_along(avg, "drag", "depth", LINEAR)


def fit_lift_speed(avg: xr.Dataset, part: str) -> xr.Dataset:
    """lift_<part> = a + b V^2 per (shape, depth), ``part`` = top or bottom."""
    if part not in ("top", "bottom"):
        raise ValueError(f"part must be top or bottom, got {part!r}")
    return fit_along(avg, f"lift_{part}", "speed", QUADRATIC)


# --------------------------------------------------------------------------- trail onset
def _finite_sorted(x: np.ndarray, y: np.ndarray, *more: np.ndarray) -> list[np.ndarray]:
    """``x, y, *more`` at the points where ``y`` is finite, in increasing ``x``."""
    ok = np.isfinite(np.asarray(y, float))
    cols = [np.asarray(a, float)[ok] for a in (x, y, *more)]
    order = np.argsort(cols[0])
    return [c[order] for c in cols]


def halfway_speed(speeds: np.ndarray, values: np.ndarray) -> float:
    """First speed where ``values`` falls halfway from the slowest-speed value to the mean of
    the fastest third; linear interpolation; NaN if it never falls, or below 3 points (with
    two, the halfway point is their midpoint whatever the data)."""
    v, y = _finite_sorted(speeds, values)
    if v.size < 3:
        return math.nan
    k = max(1, int(math.ceil(v.size / 3)))
    low, high = y[0], float(np.mean(y[-k:]))
    if not high < low:
        return math.nan
    target = 0.5 * (low + high)
    for i in range(1, v.size):
        if y[i] <= target:
            y0, y1 = y[i - 1], y[i]
            return float(v[i - 1] + (y0 - target) / (y0 - y1) * (v[i] - v[i - 1]))
    return math.nan


def parabola_vertex(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Vertex ``(x_v, y_v)`` of the parabola through three points (any spacing); NaN when
    they lie on a line."""
    (x0, x1, x2), (y0, y1, y2) = np.asarray(x, float), np.asarray(y, float)
    denom = (x0 - x1) * (x0 - x2) * (x1 - x2)
    a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / denom
    b = (x2**2 * (y0 - y1) + x1**2 * (y2 - y0) + x0**2 * (y1 - y2)) / denom
    if not (math.isfinite(a) and a != 0.0):
        return math.nan, math.nan
    xv = -b / (2.0 * a)
    yv = y1 + a * (xv - x1) ** 2 + (2.0 * a * x1 + b) * (xv - x1)
    return float(xv), float(yv)


def curve_extremum(x: np.ndarray, y: np.ndarray, kind: str) -> tuple[float, float, bool]:
    """Where a sampled curve has its minimum (``kind="min"``) or maximum: ``(at, value,
    interior)``.

    An extreme grid point with a neighbour on each side is refined to the vertex of the
    parabola through the three (kept within them); one at the end of the range is returned
    as it is, with ``interior`` False: the extremum may lie beyond the points run. NaN
    below 3 finite points.
    """
    xs, ys = _finite_sorted(x, y)
    if xs.size < 3:
        return math.nan, math.nan, False
    i = int(np.argmin(ys) if kind == "min" else np.argmax(ys))
    if i in (0, xs.size - 1):
        return float(xs[i]), float(ys[i]), False
    xv, yv = parabola_vertex(xs[i - 1 : i + 2], ys[i - 1 : i + 2])
    if not math.isfinite(xv):
        return float(xs[i]), float(ys[i]), True
    return float(np.clip(xv, xs[i - 1], xs[i + 1])), yv, True


def sign_change(
    x: np.ndarray, y: np.ndarray, err: np.ndarray | None = None, sigmas: float = 2.0
) -> tuple[float, float]:
    """The first sign change of a sampled curve, between points beyond ``sigmas`` error bars
    of zero: ``(at, direction)``.

    ``at`` interpolates linearly between the last such point of one sign and the first of
    the other; ``direction`` is +1 (negative to positive with growing x) or -1. Points
    within their errors of zero do not count, so noise about zero is not a sign change.
    Without error bars every nonzero point counts. NaN, NaN: no sign change.
    """
    e = np.zeros_like(np.asarray(y, float)) if err is None else np.asarray(err, float)
    xs, ys, es = _finite_sorted(x, y, np.where(np.isfinite(e), e, 0.0))
    sure = (np.abs(ys) > sigmas * es) & (ys != 0.0)
    xs, ys = xs[sure], ys[sure]
    for i in range(1, xs.size):
        if np.sign(ys[i]) != np.sign(ys[i - 1]):
            at = xs[i - 1] + ys[i - 1] / (ys[i - 1] - ys[i]) * (xs[i] - xs[i - 1])
            return float(at), float(np.sign(ys[i]))
    return math.nan, math.nan


def curve_features(avg: xr.Dataset, var: str, along: str) -> xr.Dataset:
    """Characteristic points of ``var`` against ``along`` for each combination of the other
    grid dims: ``min_at``, ``min_value``, ``min_interior``, the same for ``max``
    (:func:`curve_extremum`), ``zero_at`` and ``zero_direction`` (:func:`sign_change`, at 2
    error bars) and ``n_points``. The paper's characteristic numbers are such points: the deep
    circle's lift turning at 82.4 cm/s, the half circle's lift minimum near D = 18.8 cm and
    its change of sign near D = 15 cm at 61.8 cm/s."""
    cells = _Cells(avg, var, along)
    keys = ("min_at", "min_value", "min_interior", "max_at", "max_value", "max_interior")
    res = cells.empty(*keys, "zero_at", "zero_direction", "n_points")
    for idx, x, y, err in cells:
        res["n_points"][idx] = np.isfinite(y).sum()
        for kind in ("min", "max"):
            at, value, interior = curve_extremum(x, y, kind)
            res[f"{kind}_at"][idx], res[f"{kind}_value"][idx] = at, value
            res[f"{kind}_interior"][idx] = float(interior) if math.isfinite(at) else math.nan
        res["zero_at"][idx], res["zero_direction"][idx] = sign_change(x, y, err)
    return cells.dataset(res)


def rear_contact_fraction(avg: xr.Dataset) -> xr.DataArray:
    """Fraction of the contact number on the rear half ``|phi| > pi/2`` of the intruder."""
    n = avg["profile_contacts"]
    rear = n.where(np.abs(avg["phi"]) > 0.5 * np.pi).sum("phi", min_count=1)
    return rear / n.sum("phi", min_count=1)


def trail_onset(avg: xr.Dataset) -> xr.Dataset:
    """Estimated and measured trail-onset speeds per (shape, depth) (see the module doc)."""
    v = avg["speed"].values
    estimate = trail_onset_speed(
        avg.attrs["d_grain_mean"], avg.attrs["d_intruder"], avg.attrs["gravity"]
    )
    criteria = {"v_contacts": avg["contacts"]}
    if "profile_contacts" in avg:
        criteria["v_rear_contacts"] = rear_contact_fraction(avg)
    if "wake_density" in avg:
        criteria["v_wake_density"] = avg["wake_density"]
    out = xr.Dataset(coords={"shape": avg["shape"], "depth": avg["depth"]})
    shape = (avg.sizes["shape"], avg.sizes["depth"])
    out["v_estimate"] = (("shape", "depth"), np.full(shape, estimate))
    for name, da in criteria.items():
        arr = da.transpose("shape", "depth", "speed").values
        out[name] = (
            ("shape", "depth"),
            np.array(
                [[halfway_speed(v, arr[i, j]) for j in range(shape[1])] for i in range(shape[0])]
            ),
        )
    for var in out.data_vars.values():
        var.attrs["units"] = "m s-1"
    return out


# --------------------------------------------------------------------------- report
def _frame(ds: xr.Dataset, columns: Sequence[str]):
    """A flat table (pandas DataFrame) of ``columns`` over the dataset's dims."""
    df = ds[list(columns)].to_dataframe().reset_index()
    return df


def _features_frame(avg: xr.Dataset, var: str, along: str):
    """:func:`curve_features` as a flat table, without the rows too short to have any."""
    feats = curve_features(avg, var, along)
    df = _frame(feats, [str(n) for n in feats.data_vars])
    return df[df["n_points"] >= 3].reset_index(drop=True)


def _settle_cost_per_grain(study_dir: Path) -> float:
    """Mean core-seconds per grain of the beds this study settled (``beds/settle-*.json``):
    CPU time where recorded, else wall time x threads.

    A quick-scale bed has the full-scale height, so it settles for about as long in simulated
    time and its cost scales with the number of grains.
    """
    costs = []
    for path in sorted((study_dir / BEDS_DIR).glob(f"{SETTLE_PREFIX}*.json")):
        try:
            rec = json.loads(path.read_text())
            core_s = rec["cpu_s"] if "cpu_s" in rec else rec["wall_s"] * rec["threads"]
            costs.append(float(core_s) / float(rec["grains"]))
        except (OSError, ValueError, KeyError, TypeError, ZeroDivisionError):
            continue
    return float(np.mean(costs)) if costs else math.nan


def cost_table(ds: xr.Dataset) -> dict[str, float | str]:
    """Measured cost of the study and the projected cost of the full presets (core-hours).

    Throughput: drag particle-steps (grains x steps, summed over runs) per CPU second of the
    whole runs (relaxation, measurement and file writing included, so projections to the
    longer full-scale runs err high), where the runs recorded ``cpu_s``; otherwise the median
    drag-phase wall-clock throughput, which a busy machine makes too low.
    """
    from .spec import estimated_cost, preset_spec

    wall = ds["wall_s"].values
    done = np.isfinite(wall)
    cpu = ds["cpu_s"].values[done] if "cpu_s" in ds else np.full(int(done.sum()), np.nan)
    particle_steps = (ds["grains"] * ds["steps"]).values[done]
    if cpu.size and np.all(np.isfinite(cpu)):
        throughput = float(np.sum(particle_steps) / np.sum(cpu))
        basis = "CPU time of whole runs"
    else:
        rate = ds["particle_steps_per_s"].values[done]
        throughput = float(np.median(rate)) if rate.size else math.nan
        basis = "median drag-phase wall-clock rate"
    drag_cpu = ds["drag_cpu_s"].values[done] if "drag_cpu_s" in ds else np.full(cpu.shape, np.nan)
    timed = np.isfinite(drag_cpu) & np.isfinite(cpu)
    # where a run's CPU went: the drag loop (steps and measurements) against everything
    # else (bed loading, carving, relaxation, building the dataset); file writing is outside
    # cpu_s. Runs written before drag_cpu_s existed are left out of these two numbers.
    drag_throughput = (
        float(np.sum(particle_steps[timed]) / np.sum(drag_cpu[timed])) if timed.any() else math.nan
    )
    outside_drag = (
        float(1.0 - np.sum(drag_cpu[timed]) / np.sum(cpu[timed])) if timed.any() else math.nan
    )
    settle_per_grain = float(
        ds.attrs["settle_core_s_per_grain"]
        if "settle_core_s_per_grain" in ds.attrs  # a compact record keeps no beds
        else _settle_cost_per_grain(Path(ds.attrs.get("study_dir", ".")))
    )
    row: dict[str, float | str] = {
        "runs": float(done.sum()),
        "wall_core_hours": float(np.nansum(wall) / 3600.0),
        "cpu_core_hours": float(np.sum(cpu) / 3600.0) if np.isfinite(cpu).all() else math.nan,
        "particle_steps_per_core_s": throughput,
        "throughput_basis": basis,
        "drag_loop_particle_steps_per_core_s": drag_throughput,
        "cpu_fraction_outside_drag": outside_drag,
        "settle_core_s_per_grain": settle_per_grain,
    }
    for name in ("paper-speed", "paper-depth"):
        spec = preset_spec(name, "full")
        steps = sum(estimated_cost(spec.config(p)) for p in spec.points())
        grains = float(spec.params["grains"])
        drag_h = steps / throughput / 3600.0
        settle_h = len(spec.seeds) * settle_per_grain * grains / 3600.0
        row[f"{name}_runs_core_hours"] = drag_h
        row[f"{name}_beds_core_hours"] = settle_h
        row[f"{name}_core_hours"] = drag_h + (settle_h if math.isfinite(settle_h) else 0.0)
    return row


def load_study(study_dir: str | Path, *, fields: bool = True) -> tuple[xr.Dataset, xr.Dataset]:
    """The :func:`combine` and :func:`average` datasets of a study directory: from its run
    files, or from its compact record (``runs.csv`` + ``averaged.nc`` of
    :mod:`graindrag.study.record`, whose per-run table holds scalars only)."""
    from .record import is_compact, read_compact

    if is_compact(study_dir):
        return read_compact(study_dir)
    ds = combine(study_dir, fields=fields)
    return ds, average(ds)


def report_tables(study_dir: str | Path) -> dict[str, Any]:
    """Every report table of a study (run files or compact record) as pandas DataFrames,
    keyed by CSV stem."""
    import pandas as pd

    ds, avg = load_study(study_dir, fields=True)
    suffixes = ("", "_sem", "_sem_time", "_err")
    series = [f"{k}{x}" for k in SUMMARY_SERIES for x in suffixes]
    summary = _frame(avg, ["n_seeds", *series, "wake_density", "wake_density_sem"])
    runs = _frame(ds, [*SERIES_SCALARS, *EXTRA_SCALARS, "wake_density", "far_field", "run_file"])
    onset = trail_onset(avg)
    tables: dict[str, Any] = {
        "summary": summary,
        "runs": runs,
        "fit_drag_vs_speed": _frame(
            fit_drag_speed(avg), ["a", "a_err", "b", "b_err", "chi2_red", "n_points"]
        ),
        "fit_drag_power_vs_speed": _frame(
            fit_drag_power(avg), ["a", "a_err", "b", "b_err", "n", "n_err", "chi2_red", "n_points"]
        ),
        "fit_drag_vs_depth": _frame(
            fit_drag_depth(avg), ["c", "c_err", "e", "e_err", "chi2_red", "n_points"]
        ),
        "fit_lift_top_vs_speed": _frame(
            fit_lift_speed(avg, "top"), ["a", "a_err", "b", "b_err", "chi2_red", "n_points"]
        ),
        "fit_lift_bottom_vs_speed": _frame(
            fit_lift_speed(avg, "bottom"), ["a", "a_err", "b", "b_err", "chi2_red", "n_points"]
        ),
        "trail_onset": _frame(onset, [str(n) for n in onset.data_vars]),
        "lift_features_vs_speed": _features_frame(avg, "lift", "speed"),
        "lift_features_vs_depth": _features_frame(avg, "lift", "depth"),
        "seed_consistency": seed_consistency_table(ds),
        "cost": pd.DataFrame([cost_table(ds)]),
    }
    return tables


def write_report(study_dir: str | Path, tables: dict[str, Any] | None = None) -> list[Path]:
    """Write every table as ``STUDY_DIR/report/<name>.csv``; returns the paths."""
    tables = tables if tables is not None else report_tables(study_dir)
    out = Path(study_dir) / "report"
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, df in tables.items():
        path = out / f"{name}.csv"
        df.to_csv(path, index=False, float_format="%.6g")
        paths.append(path)
    return paths
