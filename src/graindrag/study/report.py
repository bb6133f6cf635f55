"""The report of a study: its tables (averages, fits, features, seed check, cost) as CSV.

:func:`load_study` reads a study directory (run files or compact record), :func:`report_tables`
builds every table, :func:`write_report` writes them to ``STUDY_DIR/report/``. The cost table
projects the cost of every registered preset (:func:`~.spec.preset_names`) at full scale
from the study's measured throughput.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ..experiment import SUMMARY_SERIES
from .combine import EXTRA_SCALARS, SERIES_SCALARS, _frame, combine
from .directory import _settle_cost_per_grain
from .features import curve_features, trail_onset
from .fits import fit_drag_depth, fit_drag_power, fit_drag_speed, fit_lift_speed
from .seeds import average, seed_consistency_table

__all__ = ["cost_table", "load_study", "report_tables", "write_report"]


def _features_frame(avg: xr.Dataset, var: str, along: str):
    """:func:`curve_features` as a flat table, without the rows too short to have any."""
    feats = curve_features(avg, var, along)
    df = _frame(feats, [str(n) for n in feats.data_vars])
    return df[df["n_points"] >= 3].reset_index(drop=True)


def cost_table(ds: xr.Dataset) -> dict[str, float | str]:
    """Measured cost of the study and the projected cost of each registered preset at full
    scale (:func:`~.spec.preset_names`; core-hours, keys ``<preset>_core_hours`` ...).

    Throughput: drag particle-steps (grains x steps, summed over runs) per CPU second of the
    whole runs (relaxation, measurement and file writing included, so projections to the
    longer full-scale runs err high), where the runs recorded ``cpu_s``; otherwise the median
    drag-phase wall-clock throughput, which a busy machine makes too low.
    """
    from .spec import estimated_cost, preset_names, preset_spec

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
    for name in preset_names():
        spec = preset_spec(name, "full")
        configs = spec.check()
        steps = sum(estimated_cost(cfg) for cfg in configs)
        grains = float(configs[0].bed.grains)  # one bed per seed, each of these grains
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
