"""A study directory: where a sweep puts what, and ``study.json``, the study it records.

Layout of a study directory ``OUT``::

    OUT/study.json        the study's spec and the cells each sweep asked for (resumed by
                          ``graindrag sweep --out OUT``, counted by ``graindrag show OUT``)
    OUT/runs/*.nc         one result file per run, named by :func:`~.spec.run_name`
    OUT/runs/*.nc.ckpt    the checkpoint of a run in flight (gone once its file is written)
    OUT/beds/             the settled-bed cache shared by all workers (``bed-<key>.npz``)

Sweeps of one study (same name, preset, scale and shared parameters) may share a directory,
each asking for part of it (one shape first, other shapes and speeds later): ``study.json``
then holds the union of their axes, from which a new sweep of the directory starts, and in
``sweeps`` the grid each one asked for (:class:`~.spec.SweepGrid`), whose cells alone are the
study's runs: ``graindrag show``, its cost estimate and the report count no cell that no
sweep asked for. A ``study.json`` written before ``sweeps`` existed reads as its axes' product.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from .spec import StudySpec, SweepGrid, run_name

__all__ = [
    "BEDS_DIR",
    "RUNS_DIR",
    "SETTLE_PREFIX",
    "SPEC_FILE",
    "asked_grids",
    "read_spec",
    "union_spec",
    "write_spec",
]

RUNS_DIR = "runs"
BEDS_DIR = "beds"
SPEC_FILE = "study.json"
SETTLE_PREFIX = "settle-"

#: What must agree for two sweeps on one directory to be parts of one study.
_STUDY_IDENTITY = {"name", "params", "preset", "scale"}


def _same_grid_value(a: Any, b: Any) -> bool:
    """Equal, or floats equal to the 6 significant digits of a run's file name."""
    if isinstance(a, float) and isinstance(b, float):
        return f"{a:.6g}" == f"{b:.6g}"
    return bool(a == b)


def _axis_union(first: list[Any], second: list[Any]) -> list[Any]:
    out = list(first)
    for v in second:
        if not any(_same_grid_value(v, w) for w in out):
            out.append(v)
    return sorted(out) if all(isinstance(v, int | float) for v in out) else out


def asked_grids(spec: StudySpec) -> list[SweepGrid]:
    """The grids ``spec`` asks for: its recorded ``sweeps``, or else its own axes and runs
    (a spec of one sweep, or a ``study.json`` older than ``sweeps``), less empty ones."""
    grids = spec.sweeps or [spec.grid()]
    return [g for g in grids if g.points()]


def union_spec(old: StudySpec, new: StudySpec) -> StudySpec | None:
    """The study two sweeps on one directory make together, or None if they are not one
    (or their union is not a valid study).

    Sweeps of the same name, preset, scale and shared parameters are parts of one study
    (e.g. one shape first, the others later): its axes are the union of theirs, its
    explicit runs too, and its ``sweeps`` the grids each asked for (:func:`asked_grids`; one
    whose cells are all asked for already adds none), whose cells are the study's runs. A
    grid with no speeds or depths has no points, so it adds nothing to the other's axes.
    """
    if old.model_dump(include=_STUDY_IDENTITY) != new.model_dump(include=_STUDY_IDENTITY):
        return None
    data = new.model_dump()
    grids = [g for g in (old, new) if g.speeds and g.depths]
    for axis in ("shapes", "speeds", "depths", "seeds"):
        values: list[Any] = []
        for g in grids:
            values = _axis_union(values, getattr(g, axis))
        data[axis] = values if grids else getattr(new, axis)
    runs = list(old.runs)
    runs += [p for p in new.runs if p not in runs]
    data["runs"] = runs
    sweeps = asked_grids(old)
    cells = {run_name(p) for g in sweeps for p in g.points()}
    for grid in asked_grids(new):
        names = {run_name(p) for p in grid.points()}
        if not names <= cells:
            sweeps.append(grid)
            cells |= names
    data["sweeps"] = [g.model_dump() for g in sweeps]
    try:
        return StudySpec.model_validate(data)
    except ValueError:  # e.g. two speeds of the union would share a file name
        return None


def write_spec(spec: StudySpec, out: Path) -> Path:
    """Record the spec in ``out/study.json`` (atomically) so ``--out OUT`` alone resumes it.

    A study already recorded there that ``spec`` extends (:func:`union_spec`) is kept and
    extended, so that a report of the directory sees every part of it; any other is
    replaced. Either way the record lists the grid each sweep asked for (``sweeps``).
    """
    out.mkdir(parents=True, exist_ok=True)
    path = out / SPEC_FILE
    try:
        old = read_spec(out)
    except ValueError:  # a corrupt or foreign study.json: replaced
        old = None
    union = union_spec(old, spec) if old is not None else None
    spec = union or spec.model_copy(update={"sweeps": asked_grids(spec)})
    tmp = out / f".{SPEC_FILE}.{os.getpid()}.partial"
    tmp.write_text(spec.model_dump_json(indent=2) + "\n")
    os.replace(tmp, path)
    return path


def read_spec(out: Path) -> StudySpec | None:
    """The spec recorded in ``out/study.json``, if any (its points: the cells its sweeps
    asked for)."""
    path = Path(out) / SPEC_FILE
    if not path.is_file():
        return None
    return StudySpec.model_validate_json(path.read_text())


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
