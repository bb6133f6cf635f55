"""Validation: RFT predictions against direct DEM runs of other shapes on the same bed.

``validate(table, out)`` runs (or resumes) circle, half circles, ellipses at three angles of
attack and two polygons at three depths at the quasi-static speed and at the dynamic speeds
(one depth), with the calibration's bed, via :func:`.calibration.run_studies`; then predicts each
run with the RFT table at the run's measured depth and speed, and tabulates the relative errors
of drag and lift (static RFT, and static + dynamic) and the angular profiles.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ..experiment import outline_from_config
from ..io import is_complete, read_result
from .calibration import Grid, run_studies
from .integrate import predict

#: Validation shapes on the calibration's small bed: label -> intruder parameters.
SHAPES: dict[str, dict[str, Any]] = {
    "circle": {"intruder.shape": "circle"},
    "half_circle": {"intruder.shape": "half_circle"},
    "inverted_half_circle": {"intruder.shape": "inverted_half_circle"},
    "ellipse0": {"intruder.shape": "ellipse", "intruder.angle_of_attack": 0.0},
    "ellipse30": {"intruder.shape": "ellipse", "intruder.angle_of_attack": math.radians(30)},
    "ellipse60": {"intruder.shape": "ellipse", "intruder.angle_of_attack": math.radians(60)},
    "triangle": {
        "intruder.shape": "polygon",
        "intruder.vertices": [[0.0075, 0.0], [-0.0075, 0.0065], [-0.0075, -0.0065]],
    },
    "diamond": {
        "intruder.shape": "polygon",
        "intruder.vertices": [[0.0075, 0.0], [0.0, 0.0075], [-0.0075, 0.0], [0.0, -0.0075]],
    },
}


def cells(grid: Grid, depths: list[float], dyn_depth: float) -> list[tuple[str, Any]]:
    """(name, StudySpec) per validation shape: depths at grid.speed, dynamic speeds at one."""
    from ..study.spec import RunPoint, StudySpec

    base = {k: v for k, v in grid.params.items() if not k.startswith("intruder.")}
    base.update({"intruder.diameter": grid.plate_length, "travel": 0.03,
                 "measure.transient": 0.01})  # fmt: skip
    out = []
    for label, params in SHAPES.items():
        shape = params["intruder.shape"]
        extra = [
            RunPoint(shape=shape, speed=v, depth=dyn_depth, seed=s)
            for v in grid.dynamic_speeds
            for s in grid.seeds
        ]
        spec = StudySpec(
            name=f"val-{label}",
            shapes=[shape],
            speeds=[grid.speed],
            depths=depths,
            seeds=grid.seeds,
            runs=extra,
            params={**base, **{k: v for k, v in params.items() if k != "intruder.shape"}},
        )
        out.append((f"val-{label}", spec))
    return out


def _rel(pred: float, dem: float) -> float:
    return (pred - dem) / abs(dem) if dem != 0.0 else math.nan


def validate(
    table: xr.Dataset,
    out: str | Path,
    *,
    grid: Grid | None = None,
    depths: list[float] | None = None,
    dyn_depth: float | None = None,
    workers: int | None = 1,
    run: bool = True,
) -> xr.Dataset:
    """Run (``run=True``) and compare; returns a Dataset over ``run`` (and ``phi``)."""
    if grid is None:
        grid = Grid(**json.loads(str(table.attrs["grid"])))
    depths = depths or [0.03, 0.04, 0.05]
    dyn_depth = dyn_depth if dyn_depth is not None else depths[1]
    specs = cells(grid, depths, dyn_depth)
    out = Path(out)
    if run:
        run_studies(specs, out, workers=workers)
    static = table.copy()
    static["dynamic_coefficient"] = ((), 0.0)
    rows: list[dict[str, Any]] = []
    prof: list[np.ndarray] = []
    from ..study.spec import run_name

    for name, spec in specs:
        for p in spec.points():
            path = out / "cells" / name / "runs" / run_name(p)
            if not is_complete(path):
                continue
            ds = read_result(path)
            cfg = spec.config(p)
            outline = outline_from_config(cfg)
            a = ds.attrs
            depth, v = float(a["depth_measured"]), float(a["speed"])
            bins = ds.sizes["phi"]
            full = predict(outline, depth, v, table, bins=bins)
            st = predict(outline, depth, v, static, bins=bins)
            mask = ds["in_average"].values == 1
            rows.append(
                {
                    "label": name.removeprefix("val-"),
                    "depth": depth,
                    "speed": v,
                    "dem_drag": float(a["drag_mean"]),
                    "dem_drag_sem": float(a["drag_sem"]),
                    "dem_lift": float(a["lift_mean"]),
                    "dem_lift_sem": float(a["lift_sem"]),
                    "rft_drag_static": float(st["drag"]),
                    "rft_lift_static": float(st["lift"]),
                    "rft_drag": float(full["drag"]),
                    "rft_lift": float(full["lift"]),
                }
            )
            prof.append(
                np.stack(
                    [
                        ds["profile_drag"].values[mask].mean(0),
                        ds["profile_lift"].values[mask].mean(0),
                        full["profile_drag"].values,
                        full["profile_lift"].values,
                    ]
                )
            )
    n = len(rows)
    data: dict[str, Any] = {}
    for key in rows[0] if rows else []:
        data[key] = ("run", np.array([r[key] for r in rows]))
    res = xr.Dataset(data, coords={"run": np.arange(n)})
    if n:
        for kind, suffix in (("static", "_static"), ("dynamic", "")):
            for q in ("drag", "lift"):
                res[f"err_{q}_{kind}"] = (
                    "run",
                    np.array([_rel(r[f"rft_{q}{suffix}"], r[f"dem_{q}"]) for r in rows]),
                )
        arr = np.array(prof)
        phi = np.linspace(-math.pi, math.pi, arr.shape[-1] + 1)
        res = res.assign_coords(phi=0.5 * (phi[1:] + phi[:-1]))
        for i, nm in enumerate(("dem_profile_drag", "dem_profile_lift", "rft_profile_drag",
                                "rft_profile_lift")):  # fmt: skip
            res[nm] = (("run", "phi"), arr[:, i], {"units": "N"})
    res.attrs["rft_table"] = str(table.attrs.get("directory", ""))
    return res


def markdown(res: xr.Dataset) -> str:
    """The relative-error table (percent) as Markdown."""
    head = (
        "| shape | depth (cm) | V (cm/s) | DEM drag (N) | RFT drag static | err | "
        "+dynamic err | DEM lift (N) | RFT lift static | err | +dynamic err |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for i in range(res.sizes.get("run", 0)):
        r = res.isel(run=i)

        def pct(x: Any) -> str:
            return f"{100 * float(x):+.0f}%"

        lines.append(
            f"| {str(r['label'].values)} | {100 * float(r['depth']):.2f} | "
            f"{100 * float(r['speed']):.0f} | "
            f"{float(r['dem_drag']):.3g} ± {float(r['dem_drag_sem']):.2g} | "
            f"{float(r['rft_drag_static']):.3g} | {pct(r['err_drag_static'])} | "
            f"{pct(r['err_drag_dynamic'])} | "
            f"{float(r['dem_lift']):.3g} ± {float(r['dem_lift_sem']):.2g} | "
            f"{float(r['rft_lift_static']):.3g} | {pct(r['err_lift_static'])} | "
            f"{pct(r['err_lift_dynamic'])} |"
        )
    return head + "\n".join(lines) + "\n"
