"""The ``graindrag`` command line: a thin layer over :mod:`graindrag.experiment`.

Values may carry units (``--speed "103 cm/s"``). A TOML file (``--config``) takes the same
names: the run flags at the top level (``speed = "103 cm/s"``) and any config section as a
table (``[contact] mu_intruder = 0.3``). Flags override the file. ``--set section.name=value``
reaches every other option. Bad input ends with a one-line error and exit code 2.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import (
    BarColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

from .cli_errors import fail as _fail
from .config import RunConfig
from .configure import InputError, build_config, default_output, load_toml, parse_sets

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="graindrag: intruders dragged through 2D granular media (soft-sphere DEM).",
)
err = Console(stderr=True)


def _progress_callback(progress: Progress):
    tasks: dict[str, TaskID] = {}

    def update(done: float, total: float, text: str) -> None:
        phase = text.split(",")[0]
        if phase not in tasks:
            tasks[phase] = progress.add_task(phase, total=total)
        progress.update(tasks[phase], completed=min(done, total), description=text)

    return update


def _make_progress(enabled: bool) -> Progress:
    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f}%"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        console=err,
        disable=not enabled,
        transient=False,
    )


def _json_clean(values: dict[str, Any]) -> dict[str, Any]:
    """NaN and infinities as null (JSON has neither)."""
    return {
        k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in values.items()
    }


def _table(values: dict[str, Any], title: str) -> Table:
    table = Table(title=title, show_header=False)
    for key, value in values.items():
        table.add_row(key, f"{value:.6g}" if isinstance(value, float) else str(value))
    return table


#: summary keys that only a frozen far field fills: a live one integrates every grain, so its
#: moving fraction is 1 and it freezes and wakes nothing
FROZEN_FIELD_KEYS = ("moving_fraction_mean", "frozen_events", "wake_events", "wake_rebuilds")


def _print_summary(summary: dict[str, Any], as_json: bool) -> None:
    """The run's summary: every key as JSON (the ``--json`` keys never change), or a table of
    the rows that apply to this run (no frozen-field counters for a live far field, no empty
    values)."""
    if as_json:
        print(json.dumps(_json_clean(summary), sort_keys=False))
        return
    live = summary.get("far_field") != "frozen"
    rows = {
        k: v for k, v in summary.items() if v is not None and not (live and k in FROZEN_FIELD_KEYS)
    }
    Console().print(_table(rows, "graindrag run"))


def execute(
    cfg: RunConfig,
    out: Path | None,
    *,
    as_json: bool,
    cache: Path | None,
    use_cache: bool,
    quiet: bool,
    resume: bool = False,
    checkpoint_every: int | None = None,
    checkpoint_wall: float | None = 600.0,
):
    """Run one experiment with a progress bar; returns the RunResult."""
    from .bed import BedError
    from .checkpoint import CheckpointError
    from .experiment import DragExperiment, RunInterrupted
    from .simulation import SimulationBlowup

    show = not quiet and sys.stderr.isatty()
    try:
        with _make_progress(show) as progress:
            exp = DragExperiment(
                cfg, cache=cache, use_cache=use_cache, progress=_progress_callback(progress)
            )
            result = exp.run(
                out,
                resume=resume,
                checkpoint_every=checkpoint_every,
                checkpoint_wall=checkpoint_wall,
            )
    except RunInterrupted as exc:
        err.print(f"[yellow]stopped:[/] {escape(str(exc))}", highlight=False, soft_wrap=True)
        raise typer.Exit(128 + exc.signum) from None
    except (BedError, SimulationBlowup, CheckpointError, ValueError) as exc:
        _fail(exc)
    _print_summary(result.summary, as_json)
    return result


Opt = typer.Option


@app.command()
def run(
    shape: Annotated[
        str | None, Opt(help="circle, half_circle, inverted_half_circle, ellipse, polygon, plate")
    ] = None,
    diameter: Annotated[
        str | None, Opt(help='intruder diameter, e.g. "2.54 cm" (reference length of every shape)')
    ] = None,
    speed: Annotated[str | None, Opt(help='drag speed, e.g. "103 cm/s" (SI if no unit)')] = None,
    depth: Annotated[
        str | None, Opt(help='depth below the settled surface, e.g. "3.75 cm"')
    ] = None,
    grains: Annotated[int | None, Opt(help="number of grains in the bed")] = None,
    width: Annotated[str | None, Opt(help='container width, e.g. "100 cm"')] = None,
    travel: Annotated[str | None, Opt(help="distance dragged (default 270 d_small)")] = None,
    seed: Annotated[int | None, Opt(help="bed seed (independent runs)")] = None,
    threads: Annotated[int | None, Opt(help="threads (default all cores)")] = None,
    dt: Annotated[
        str | None, Opt(help='time step, "auto" (t_c/numerics.dt_fraction) or a time')
    ] = None,
    far_field: Annotated[
        str | None, Opt(help="live (every grain integrated) or frozen (quiescent far field held)")
    ] = None,
    backend: Annotated[
        str | None, Opt(help="engine: cpu, or cuda (experimental, needs an NVIDIA GPU)")
    ] = None,
    out: Annotated[Path | None, Opt(help="result file (NetCDF)")] = None,
    config: Annotated[Path | None, Opt(help="TOML file with the same names")] = None,
    set_: Annotated[
        list[str] | None, Opt("--set", help="section.name=value (lists: [[0,0],[0.01,0],...])")
    ] = None,
    json_: Annotated[bool, Opt("--json", help="print a one-line JSON summary")] = False,
    cache_dir: Annotated[Path | None, Opt(help="settled-bed cache directory")] = None,
    no_cache: Annotated[bool, Opt("--no-cache", help="do not read or write the bed cache")] = False,
    quiet: Annotated[bool, Opt("--quiet", help="no progress bar")] = False,
    resume: Annotated[bool, Opt("--resume", help="continue from OUT.ckpt if present")] = False,
    checkpoint_every: Annotated[
        int | None, Opt(help="write a checkpoint every this many steps")
    ] = None,
    checkpoint_wall: Annotated[
        float, Opt(help="write a checkpoint every this many seconds of wall time (0: never)")
    ] = 600.0,
    motion: Annotated[str | None, Opt(help="velocity (default), force, spring or free")] = None,
    force: Annotated[
        str | None, Opt(help='force mode: "0.3 N" (along +x) or "0.3 N, -0.1 N"')
    ] = None,
    spring_k: Annotated[str | None, Opt(help='spring mode stiffness, e.g. "50 N/m"')] = None,
    launch_velocity: Annotated[
        str | None, Opt(help='free mode initial velocity, e.g. "1 m/s, -0.5 m/s"')
    ] = None,
    gravity_on_intruder: Annotated[str | None, Opt(help="yes (default) or no")] = None,
    lock: Annotated[
        str | None, Opt(help='locked dofs "y,rotation" (force/spring default), "none" (free)')
    ] = None,
    spin: Annotated[
        str | None, Opt(help='prescribed (velocity) or initial angular velocity, "10 rad/s"')
    ] = None,
    snapshot_every: Annotated[
        str | None, Opt(help='store a configuration every this much travel, e.g. "5 mm"')
    ] = None,
) -> None:
    """Run one drag experiment and write its result file."""
    try:
        flat: dict[str, Any] = load_toml(config) if config else {}
        given = {
            "shape": shape,
            "diameter": diameter,
            "speed": speed,
            "depth": depth,
            "grains": grains,
            "width": width,
            "travel": travel,
            "seed": seed,
            "threads": threads,
            "dt": dt,
            "far_field": far_field,
            "motion": motion,
            "force": force,
            "spring_k": spring_k,
            "launch_velocity": launch_velocity,
            "gravity_on_intruder": gravity_on_intruder,
            "lock": lock,
            "spin": spin,
            "measure.snapshot_every": snapshot_every,
            "backend": backend,
        }
        flat.update({k: v for k, v in given.items() if v is not None})
        flat.update(parse_sets(set_))
        cfg = build_config(flat, str(config) if config else "the command line")
        if out is None:
            out = default_output(cfg)
    except InputError as exc:
        _fail(exc)
    if checkpoint_every is not None and checkpoint_every < 1:
        _fail(InputError(f"--checkpoint-every must be >= 1 step, got {checkpoint_every}"))
    if checkpoint_wall < 0:
        _fail(InputError(f"--checkpoint-wall must be >= 0 s, got {checkpoint_wall}"))
    execute(
        cfg,
        out,
        as_json=json_,
        cache=cache_dir,
        use_cache=not no_cache,
        quiet=quiet,
        resume=resume,
        checkpoint_every=checkpoint_every,
        checkpoint_wall=checkpoint_wall if checkpoint_wall > 0 else None,
    )


#: the demo's run: it stops with the circle mid-box (its front 15 cm short of the right wall),
#: so the snapshot shows the flow around the body, not a heap against the wall
DEMO = {
    "grains": 4000,
    "width": "40 cm",
    "travel": "20 cm",
    "speed": "103 cm/s",
    "depth": "3.75 cm",
    "shape": "circle",
    "seed": 0,
}


@app.command()
def demo(
    out: Annotated[Path, Opt(help="directory for the result and figures")] = Path("graindrag-demo"),
    threads: Annotated[int | None, Opt(help="threads (default all cores)")] = None,
    json_: Annotated[bool, Opt("--json", help="print a one-line JSON summary")] = False,
    quiet: Annotated[bool, Opt("--quiet", help="no progress bar")] = False,
) -> None:
    """A small drag run (4,000 grains, circle at 1.03 m/s, 3.75 cm deep) with figures."""
    from .plotting import demo_figure, save

    flat = dict(DEMO)
    if threads is not None:
        flat["threads"] = threads
    try:
        cfg = build_config(flat, "the demo")
    except InputError as exc:
        _fail(exc)
    out.mkdir(parents=True, exist_ok=True)
    result = execute(cfg, out / "demo.nc", as_json=json_, cache=None, use_cache=True, quiet=quiet)
    fig = demo_figure(result.dataset)
    paths = save(fig, out / "demo")
    if not json_:
        err.print(f"figures: {', '.join(str(p) for p in paths)}")


@app.command()
def plot(
    result: Annotated[Path, typer.Argument(help="a result file written by graindrag run")],
    out: Annotated[Path | None, Opt(help="directory for the figures (default: beside it)")] = None,
) -> None:
    """Figures of one run: time series, snapshot with profiles, profiles, flow fields."""
    from .io import ResultFileError, read_result
    from .plotting import plot_fields, plot_profiles, plot_snapshot, plot_time_series, save

    try:
        ds = read_result(result)
    except ResultFileError as exc:
        _fail(exc)
    folder = out if out is not None else result.parent
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    figures = {"series": plot_time_series, "profiles": plot_profiles, "fields": plot_fields}
    if "grain_x" in ds:
        figures["snapshot"] = plot_snapshot
    for name, draw in figures.items():
        written += save(draw(ds), folder / f"{result.stem}-{name}")
    err.print("figures: " + ", ".join(str(p) for p in written))


@app.command()
def export(
    result: Annotated[Path, typer.Argument(help="a result file written by graindrag run")],
    out: Annotated[Path, Opt(help="output file: .xyz/.extxyz (OVITO) or .vtk (ParaView)")],
    snapshot: Annotated[int, Opt(help="snapshot index (negative: from the end)")] = -1,
) -> None:
    """Export a stored configuration for OVITO (extended XYZ) or ParaView (VTK)."""
    from .export import write_snapshot
    from .io import ResultFileError, read_result

    try:
        ds = read_result(result)
        if "grain_x" not in ds:
            raise InputError(f"{result} holds no snapshots (measure.snapshots = 0)")
        count = ds.sizes["snapshot"]
        if not -count <= snapshot < count:
            raise InputError(f"--snapshot must be in [{-count}, {count - 1}], got {snapshot}")
        paths = write_snapshot(ds, snapshot % count, out)
    except (ResultFileError, InputError, ValueError) as exc:
        _fail(exc)
    err.print("written: " + ", ".join(str(p) for p in paths))


def _show_result(path: Path, as_json: bool) -> None:
    """The summary table of ``graindrag run`` and the run's configuration, from the file."""
    from .experiment import summary_from_attrs
    from .io import ResultFileError, read_result

    try:
        ds = read_result(path)
    except ResultFileError as exc:
        _fail(exc)
    attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in ds.attrs.items()}
    summary = summary_from_attrs(ds)
    summary["output"] = str(path)  # where the file is now
    summary.update({k: attrs[k] for k in ("intruder_outline", "bed_source") if k in attrs})
    config = {k.removeprefix("config."): v for k, v in attrs.items() if k.startswith("config.")}
    if as_json:
        print(json.dumps({**_json_clean(summary), "config": _json_clean(config)}))
        return
    Console().print(_table(summary, f"graindrag run: {path}"))
    Console().print(_table(config, "configuration"))


def _show_study(folder: Path, as_json: bool) -> None:
    """The runs of a study directory and their state (done, partial, missing)."""
    from .study.spec import SpecError
    from .study.sweep import cpu_left, read_spec, run_states, work_done

    try:
        spec = read_spec(folder)
        if spec is None:
            raise InputError(
                f"{folder} is a directory without study.json: give a result file (.nc) or the "
                "directory of a study made by graindrag sweep"
            )
        states = run_states(spec, folder)
    except (InputError, SpecError, ValueError) as exc:
        _fail(exc)
    counts = {s: sum(1 for r in states if r.state == s) for s in ("done", "partial", "missing")}
    work, left = work_done(states), cpu_left(states)
    if as_json:
        runs = [
            {
                "name": r.task.name,
                "state": r.state,
                "note": r.note,
                "progress": r.progress,
                **r.task.point.model_dump(),
            }
            for r in states
        ]
        head = {"study": spec.name, "out": str(folder), **counts, "work_done": work}
        head["cpu_s_left"] = left if math.isfinite(left) else None
        print(json.dumps({**head, "runs": runs}))
        return
    table = Table(title=f"study {spec.name!r} in {folder}")
    for column in ("run", "state", "note"):
        table.add_column(column)
    for r in states:
        table.add_row(r.task.name, r.state, r.note or "")
    Console().print(table)
    line = ", ".join(f"{n} {s}" for s, n in counts.items())
    line += f"; {work:.1%} of the work done (estimated particle-steps; checkpoints by their share)"
    if math.isfinite(left):
        line += f", ~{left / 3600:.1f} CPU core-hours left at the finished runs' rate"
    Console().print(line, highlight=False)


@app.command()
def show(
    path: Annotated[Path, typer.Argument(help="a result file (.nc) or a study directory")],
    json_: Annotated[bool, Opt("--json", help="print one line of JSON")] = False,
) -> None:
    """Summary and configuration of a stored run, or the runs of a study and their state."""
    if path.is_dir():
        _show_study(path, json_)
    else:
        _show_result(path, json_)


@app.command()
def impact(
    height: Annotated[str, Opt(help='drop height of the lowest point, e.g. "5 cm"')] = "0",
    speed: Annotated[str, Opt(help='downward speed at that height, e.g. "1 m/s"')] = "0",
    shape: Annotated[str | None, Opt(help="intruder shape (default circle)")] = None,
    grains: Annotated[int | None, Opt(help="number of grains in the bed")] = None,
    width: Annotated[str | None, Opt(help='container width, e.g. "20 cm"')] = None,
    seed: Annotated[int | None, Opt(help="bed seed")] = None,
    threads: Annotated[int | None, Opt(help="threads (default all cores)")] = None,
    lock: Annotated[str | None, Opt(help='locked dofs, e.g. "x,rotation" (default none)')] = None,
    out: Annotated[Path | None, Opt(help="result file (NetCDF)")] = None,
    config: Annotated[Path | None, Opt(help="TOML file with the run names")] = None,
    set_: Annotated[list[str] | None, Opt("--set", help="section.name=value")] = None,
    json_: Annotated[bool, Opt("--json", help="print a one-line JSON summary")] = False,
    cache_dir: Annotated[Path | None, Opt(help="settled-bed cache directory")] = None,
    quiet: Annotated[bool, Opt("--quiet", help="no progress bar")] = False,
) -> None:
    """Drop a free intruder onto a settled bed; stops when it is at rest (graindrag.impact)."""
    from .bed import BedError
    from .impact import ImpactExperiment
    from .simulation import SimulationBlowup
    from .units import to_si

    try:
        flat: dict[str, Any] = load_toml(config) if config else {}
        given = {
            "shape": shape, "grains": grains, "width": width, "seed": seed,
            "threads": threads, "lock": lock,
        }  # fmt: skip
        flat.update({k: v for k, v in given.items() if v is not None})
        flat.update(parse_sets(set_))
        flat["motion"] = "free"
        cfg = build_config(flat, str(config) if config else "the command line")
        h = to_si(height, "m")
        v = to_si(speed, "m/s")
    except (InputError, ValueError) as exc:
        _fail(exc)
    show = not quiet and sys.stderr.isatty()
    try:
        with _make_progress(show) as progress:
            exp = ImpactExperiment(
                cfg, height=h, speed=v, cache=cache_dir, progress=_progress_callback(progress)
            )
            result = exp.run(out)
    except (BedError, SimulationBlowup, ValueError) as exc:
        _fail(exc)
    _print_summary(result.summary, json_)


@app.command()
def movie(
    result: Annotated[Path, typer.Argument(help="a result file written by graindrag run")],
    out: Annotated[Path, Opt("--out", "-o", help="the movie: .mp4 (H.264) or .gif")],
    color: Annotated[str, Opt(help="colour grains by force, speed or spin")] = "force",
    fps: Annotated[float, Opt(help="frames (stored snapshots) per second")] = 10.0,
    frame: Annotated[str, Opt(help="camera: lab (fixed) or intruder (follows it)")] = "lab",
) -> None:
    """A movie of the snapshots stored in a result file (see ``--snapshot-every``)."""
    from .io import ResultFileError
    from .movie import MovieError, write_movie

    try:
        path = write_movie(result, out, color_by=color, fps=fps, frame=frame)  # type: ignore[arg-type]
    except (ResultFileError, MovieError) as exc:
        _fail(exc)
    err.print(f"written: {path}")


def _register_study_commands() -> None:
    """``sweep``, ``report`` and ``figures`` live in :mod:`graindrag.study.cli`."""
    from .study.cli import register

    register(app)


_register_study_commands()


def _register_rft_commands() -> None:
    """The ``rft`` group (calibrate, predict) lives in :mod:`graindrag.rft.cli`."""
    from .rft.cli import register

    register(app)


_register_rft_commands()


def main() -> None:  # pragma: no cover - console entry
    app()
