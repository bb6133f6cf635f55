"""``graindrag rft calibrate`` and ``graindrag rft predict``: :func:`register` adds them.

Like :mod:`graindrag.study.cli`, only typer and the standard library load at import time.
Exit codes: 0 success; 1 some calibration runs failed; 2 bad input.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from .. import cli_options as opts
from ..cli_errors import fail as _fail

Opt = typer.Option
rft_app = typer.Typer(
    no_args_is_help=True, help="Resistive force theory: calibrate from plate drags, predict."
)


@rft_app.command("calibrate")
def calibrate_cmd(
    out: Annotated[Path, Opt(help="calibration file (NetCDF); runs go to OUT's stem + .d/")],
    scale: Annotated[str, Opt(help="smoke, quick or full (see graindrag.rft.calibration)")] = (
        "quick"
    ),
    workers: Annotated[int | None, Opt(help="Dask worker processes (default 1)")] = 1,
    scheduler: Annotated[str | None, Opt(help="address of an existing Dask scheduler")] = None,
    runs: Annotated[Path | None, Opt(help="directory of the runs (default OUT.d)")] = None,
    reduce_only: Annotated[
        bool, Opt("--reduce-only", help="only reduce the runs already in the directory")
    ] = False,
    json_: opts.JsonFlag = False,
    quiet: opts.QuietFlag = False,
) -> None:
    """Run the plate grid (resumable, on Dask) and write alpha tables and fitted coefficients.

    Notes of the runs (a redone file, a failure) go to stderr; ``--quiet`` keeps only the
    failures."""
    from .calibration import calibrate, grid_for

    try:
        grid = grid_for(scale)
    except ValueError as exc:
        _fail(exc)
    if workers is not None and workers < 1:
        _fail(ValueError(f"--workers must be >= 1, got {workers}"))
    folder = runs if runs is not None else out.with_name(out.name + ".d")
    ds = calibrate(
        folder, scale, grid=grid, workers=workers, scheduler=scheduler, run=not reduce_only,
        report=opts.note_printer(quiet),
    )  # fmt: skip
    out.parent.mkdir(parents=True, exist_ok=True)
    ds.to_netcdf(out)
    from ..plotting import save
    from .figures import alpha_maps

    figures = save(alpha_maps(ds), out.with_suffix(""))
    summary = {
        "out": str(out),
        "runs": str(folder),
        "cells_filled": _filled(ds),
        "zeta": _num(ds["zeta"]),
        "correlation": _num(ds["correlation"]),
        "dynamic_coefficient": _num(ds["dynamic_coefficient"]),
        "bulk_density": _num(ds["bulk_density"]),
        "runs_failed": int(ds.attrs.get("runs_failed", 0)),
        "figures": [str(p) for p in figures],
    }
    li = _li_or_none(ds)
    summary["li"] = li
    if json_:
        print(json.dumps(summary))
    else:
        for k, v in summary.items():
            if k != "li":
                print(f"{k}: {v}")
        if li is not None:
            from .li import markdown

            print("\nLi, Zhang & Goldman's form:\n" + markdown(li))
    if summary["runs_failed"]:
        raise typer.Exit(1)


def _li_or_none(ds: Any) -> dict[str, Any] | None:
    """The Li-form summary of a calibration, or None when its fit has no coefficients."""
    from .li import li_form

    try:
        return li_form(ds)
    except ValueError:
        return None


def _filled(ds: Any) -> int:
    import numpy

    return int(numpy.isfinite(ds["alpha_x"].values).sum())


def _num(var: Any) -> float | None:
    v = float(var.values)
    return v if math.isfinite(v) else None


@rft_app.command("predict")
def predict_cmd(
    shape: Annotated[str | None, Opt(help="circle, half_circle, ..., polygon, plate")] = None,
    depth: Annotated[str | None, Opt(help='depth of the reference point, e.g. "3.75 cm"')] = None,
    speed: Annotated[str | None, Opt(help='speed, e.g. "103 cm/s"')] = None,
    angle: Annotated[
        str | None, Opt(help="intruder.angle_of_attack (ellipse axis, plate tilt)")
    ] = (None),
    direction: Annotated[str | None, Opt(help="drag.direction gamma (CCW from +x)")] = None,
    rft: Annotated[Path | None, Opt("--rft", help="calibration file of rft calibrate")] = None,
    generic: Annotated[
        float | None, Opt(help="use the generic coefficients times ZETA (N/m^2) instead")
    ] = None,
    config: opts.ConfigFile = None,
    set_: opts.SetItems = None,
    bins: Annotated[int, Opt(help="phi bins of the profile")] = 36,
    heave: Annotated[
        str, Opt(help='surface rise over the body, e.g. "1 cm": |z| from the heaved surface')
    ] = "0",
    depth_offset: Annotated[
        str, Opt(help='near-surface offset z0 ("0.5 cm"; "table": the table\'s own)')
    ] = "0",
    omega: Annotated[
        str, Opt(help='turning at OMEGA about the reference point (CCW), e.g. "-20 rad/s"')
    ] = "0",
    sinkage: Annotated[
        str | None,
        Opt(
            help="wheel, circle: depth of the rim's lowest point, e.g. \"1 cm\" (the DEM's "
            "sinkage): the centre at SINKAGE - diameter/2, above the surface when negative; "
            "instead of --depth"
        ),
    ] = None,
    json_: opts.JsonFlag = False,
) -> None:
    """RFT drag and lift (N, SI) of any shape, with the profile against phi; with --omega a
    turning body (a wheel, a leg): each element moves at v + omega x r, and the torque.

    ``--depth-offset`` rescales alpha by z_c / (z_c - z0) with z_c the table's
    ``calibration_depth`` (none for ``--generic``: alpha is then taken as it is)."""
    import numpy as np

    from ..experiment import motion_axes, outline_from_config
    from ..overrides import InputError
    from .integrate import generic_table, predict

    try:
        if (rft is None) == (generic is None):
            raise InputError("give exactly one of --rft FILE or --generic ZETA")
        given = {"shape": shape, "depth": depth, "speed": speed,
                 "intruder.angle_of_attack": angle, "drag.direction": direction}  # fmt: skip
        cfg = opts.config_from_cli(given, config=config, sets=set_)
        if generic is not None:
            table = generic_table(generic)
        elif rft is not None:  # exactly one of the two is given (checked above)
            import xarray as xr

            if not rft.is_file():
                raise InputError(f"--rft {rft}: no such file")
            table = xr.load_dataset(rft)
        outline = outline_from_config(cfg)
        ex, ey, _, _ = motion_axes(cfg)
        v = cfg.drag.speed
        from ..units import to_si
        from .integrate import offset_scale

        centre_depth = cfg.drag.depth
        if sinkage is not None:
            centre_depth = sinkage_depth(cfg, float(to_si(sinkage, "m")), depth_given=depth)

        h = float(to_si(heave, "m"))
        z0 = _offset(depth_offset, table)
        zc = table.attrs.get("calibration_depth") if z0 > 0.0 else None
        res = predict(
            outline, centre_depth, (v * ex, v * ey), table, bins=bins, depth_offset=z0,
            heave=(np.array([0.0]), np.array([h])) if h else None,
            alpha_scale=offset_scale(z0, float(zc)) if zc is not None else 1.0,
            omega=float(to_si(omega, "rad/s")),
        )  # fmt: skip
    except (InputError, ValueError, KeyError) as exc:
        _fail(exc)
    keys = ("drag", "lift", "drag_static", "drag_dynamic", "lift_static", "lift_dynamic",
            "torque")  # fmt: skip
    summary: dict[str, Any] = {k: float(res[k]) for k in keys}
    summary.update(
        omega=res.attrs["omega"],
        shape=cfg.intruder.shape,
        depth=centre_depth,
        speed=v,
        direction=cfg.drag.direction,
        heave=res.attrs["heave_max"],
        depth_offset=res.attrs["depth_offset"],
        alpha_scale=res.attrs["alpha_scale"],
        elements_active=res.attrs["elements_active"],
        profile={
            "phi": res["phi"].values.tolist(),
            "drag": res["profile_drag"].values.tolist(),
            "lift": res["profile_lift"].values.tolist(),
        },
    )
    if json_:
        print(json.dumps(summary))
        return
    for k in (*keys, "elements_active"):
        val = summary[k]
        print(f"{k}: {val:.6g}" if isinstance(val, float) else f"{k}: {val}", file=sys.stdout)


def sinkage_depth(cfg: Any, sinkage: float, depth_given: str | None = None) -> float:
    """Depth (m) of a wheel's or circle's centre whose rim's lowest point is ``sinkage`` below
    the surface, ``sinkage - diameter / 2``: the DEM's ``sinkage_mean`` (grousers, beyond the
    rim, do not enter it), so RFT can be run where the DEM wheel rode, centre above the
    surface included. InputError for another shape, a non-finite sinkage or both depths."""
    from ..overrides import InputError

    if depth_given is not None:
        raise InputError("give --depth or --sinkage, not both")
    if cfg.intruder.shape not in ("wheel", "circle"):
        raise InputError(
            f"--sinkage applies to intruder.shape 'wheel' or 'circle', got "
            f"{cfg.intruder.shape!r}: give --depth (of the reference point) instead"
        )
    radius = 0.5 * cfg.intruder.diameter
    if not (math.isfinite(sinkage) and sinkage > 0.0):
        raise InputError(f"--sinkage must be a depth > 0 m (the rim below the surface), got "
                         f"{sinkage!r}")  # fmt: skip
    return sinkage - radius


@rft_app.command("validate")
def validate_cmd(
    rft: Annotated[Path, Opt("--rft", help="calibration file of rft calibrate")],
    out: Annotated[Path, Opt(help="validation file (NetCDF); a Markdown table goes beside it")],
    runs: Annotated[Path | None, Opt(help="directory of the runs (default: the calibration's)")] = (
        None
    ),
    workers: Annotated[int | None, Opt(help="Dask worker processes (default 1)")] = 1,
    reduce_only: Annotated[
        bool, Opt("--reduce-only", help="only compare the runs already in the directory")
    ] = False,
    json_: opts.JsonFlag = False,
) -> None:
    """Direct DEM runs of other shapes on the calibration's bed against the RFT prediction.

    Prints the comparison as a Markdown table (also written beside OUT), or with --json one
    line naming the files written."""
    import xarray as xr

    from .validate import markdown, validate

    if not rft.is_file():
        _fail(ValueError(f"--rft {rft}: no such file"))
    table = xr.load_dataset(rft)
    folder = runs if runs is not None else Path(str(table.attrs["directory"]))
    res = validate(table, folder, workers=workers, run=not reduce_only)
    out.parent.mkdir(parents=True, exist_ok=True)
    res.to_netcdf(out)
    text = markdown(res)
    out.with_suffix(".md").write_text(text)
    figures: list[Path] = []
    if res.sizes.get("run", 0):
        from ..plotting import save
        from .figures import profile_figure

        figures = save(profile_figure(res), out.with_name(out.stem + "-profiles"))
    if json_:
        summary = {
            "out": str(out),
            "table": str(out.with_suffix(".md")),
            "runs": int(res.sizes.get("run", 0)),
            "figures": [str(p) for p in figures],
        }
        print(json.dumps(summary))
        return
    print(text)


def _load_table(rft: Path) -> Any:
    import xarray as xr

    if not rft.is_file():
        _fail(ValueError(f"--rft {rft}: no such file"))
    try:
        return xr.load_dataset(rft)
    except (OSError, ValueError) as exc:
        _fail(ValueError(f"--rft {rft}: not an RFT table ({exc})"))


def _offset(text: str, table: Any) -> float:
    """--depth-offset: a length, or "table" for the table's fitted ``depth_offset``."""
    from ..units import to_si

    if text.strip() != "table":
        return float(to_si(text, "m"))
    z0 = float(table["depth_offset"].values) if "depth_offset" in table else math.nan
    if not math.isfinite(z0):
        raise ValueError("--depth-offset table: the table has no fitted depth_offset")
    return max(z0, 0.0)


@rft_app.command("show")
def show_cmd(
    table: Annotated[
        Path, typer.Argument(help="RFT table (rft calibrate's file, or docs/rft/*.nc)")
    ],
    json_: opts.JsonFlag = False,
) -> None:
    """The table's coefficients in Li, Zhang & Goldman's form, with zeta and the generic
    values (Markdown, or with --json one object)."""
    from .li import li_form, markdown

    ds = _load_table(table)
    try:
        form = li_form(ds)
    except (KeyError, ValueError) as exc:
        _fail(ValueError(f"{table}: {exc}"))
    form["table"] = str(table)
    form["source"] = str(ds.attrs.get("source", ds.attrs.get("title", "")))
    if json_:
        print(json.dumps(form))
        return
    print(markdown(form), end="")


@rft_app.command("predict-study")
def predict_study_cmd(
    study: Annotated[Path, typer.Argument(help="study directory or committed record")],
    rft: Annotated[Path, Opt("--rft", help="RFT table (rft calibrate's file, docs/rft/*.nc)")],
    out: Annotated[Path, Opt("-o", "--out", help="CSV file of the cell-by-cell comparison")] = (
        Path("rft-vs-dem.csv")
    ),
    surface: Annotated[
        str, Opt(help="settled: |z| from the settled surface; heaved: from the cell's measured one")
    ] = "settled",
    depth_offset: Annotated[
        str,
        Opt(help='near-surface offset z0 ("0.5 cm"; "table": the table\'s fitted depth_offset)'),
    ] = "0",
    calibration_depth: Annotated[
        str | None, Opt(help="plate depth of the table's calibration (default: its attribute)")
    ] = None,
    lambda_by_tilt: Annotated[
        bool,
        Opt("--lambda-by-tilt", help="DRFT with the table's lambda per tilt class (theta to v)"),
    ] = False,
    json_: opts.JsonFlag = False,
) -> None:
    """RFT against every (shape, speed, depth) cell of a study: a CSV of predicted against
    measured drag and lift (DEM errors: SEM across seeds) and a summary of the fractions of
    cells within 15% and 30%, the DRFT 20% target and the lift-sign agreement."""
    from ..units import to_si
    from .compare import judge, predict_study
    from .compare import lambda_by_tilt as tilt_lambda

    table = _load_table(rft)
    try:
        z0 = _offset(depth_offset, table)
        zc = float(to_si(calibration_depth, "m")) if calibration_depth is not None else None
        by_tilt = tilt_lambda(table) if lambda_by_tilt else None
        df = predict_study(study, table, surface=surface, depth_offset=z0,  # type: ignore[arg-type]
                           calibration_depth=zc, dynamic_by_angle=by_tilt)  # fmt: skip
        summary = judge(df)
    except (ValueError, KeyError) as exc:
        _fail(exc)
    out.parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(out, index=False, float_format="%.6g")
    summary.update(out=str(out), study=str(study), rft=str(rft), surface=surface,
                   depth_offset=z0, lambda_by_tilt=lambda_by_tilt)  # fmt: skip
    if json_:
        print(json.dumps(summary))
        return
    print(f"{summary['cells']} cells -> {out}")
    for shape, classes in summary["drag"].items():
        for label, d in classes.items():
            f15, f30 = d["within_15"], d["within_30"]
            print(f"{shape:22s} {label:8s} drag within 15%: {f15['pass']}/{f15['cells']}, "
                  f"within 30%: {f30['pass']}/{f30['cells']}, "
                  f"median |err| {100 * d['median_abs_err']:.0f}%")  # fmt: skip
    d = summary["drft_within_20"]["all"]
    print(f"DRFT drag within 20% (V <= 309 cm/s): {d['pass']}/{d['cells']}")
    d = summary["lift_sign"]["all"]
    print(f"lift sign right (DEM lift beyond 2 SE): {d['pass']}/{d['cells']}")


def register(app: typer.Typer) -> None:
    """Add the ``rft`` command group to the main app."""
    app.add_typer(rft_app, name="rft")
