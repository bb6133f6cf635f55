"""The ``graindrag`` command line: a thin layer over :mod:`graindrag.experiment`.

Values may carry units (``--speed "103 cm/s"``). A TOML file (``--config``) takes the same
names: the run flags at the top level (``speed = "103 cm/s"``) and any config section as a
table (``[contact] mu_intruder = 0.3``). Flags override the file. ``--set section.name=value``
reaches every other option. Bad input ends with a one-line error and exit code 2.
"""

from __future__ import annotations

import difflib
import json
import math
import sys
import tomllib
from pathlib import Path
from typing import Annotated, Any

import typer
from pydantic import ValidationError
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from .config import RunConfig, validation_message

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="graindrag: intruders dragged through 2D granular media (soft-sphere DEM).",
)
err = Console(stderr=True)

RUN_FLAGS = ("shape", "speed", "depth", "grains", "width", "travel", "seed", "threads", "dt")
ALIASES = {
    "shape": "intruder.shape",
    "diameter": "intruder.diameter",
    "speed": "drag.speed",
    "depth": "drag.depth",
    "travel": "drag.travel",
    "start_x": "drag.start_x",
    "grains": "bed.grains",
    "seed": "bed.seed",
    "width": "container.width",
    "threads": "numerics.threads",
    "dt": "numerics.dt",
}


class InputError(ValueError):
    """Bad input from the command line or a config file."""


def _suggest(name: str, options: list[str]) -> str:
    close = difflib.get_close_matches(name, options, n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _section_fields(section: str) -> list[str]:
    model = RunConfig.model_fields[section].annotation
    return list(model.model_fields)  # type: ignore[union-attr]


def nested_from_flat(flat: dict[str, Any], origin: str) -> dict[str, dict[str, Any]]:
    """Turn run-flag names and dotted keys into RunConfig sections, checking every name."""
    sections = list(RunConfig.model_fields)
    out: dict[str, dict[str, Any]] = {}
    for key, value in flat.items():
        dotted = ALIASES.get(key, key)
        if "." not in dotted:
            raise InputError(
                f"unknown key {key!r} in {origin}{_suggest(key, list(ALIASES) + sections)}"
            )
        section, name = dotted.split(".", 1)
        if section not in sections:
            raise InputError(
                f"unknown section {section!r} in {origin}{_suggest(section, sections)}"
            )
        fields = _section_fields(section)
        if name not in fields:
            raise InputError(f"unknown key {section}.{name} in {origin}{_suggest(name, fields)}")
        out.setdefault(section, {})[name] = value
    return out


def load_toml(path: Path) -> dict[str, Any]:
    """Flat ``name -> value`` mapping from a TOML file (tables become dotted names)."""
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"config file {path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"config file {path} is not valid TOML: {exc}") from None
    flat: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            for sub, v in value.items():
                flat[f"{key}.{sub}"] = v
        else:
            flat[key] = value
    return flat


def parse_sets(items: list[str] | None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items or []:
        if "=" not in item:
            raise InputError(f"--set needs section.name=value, got {item!r}")
        key, value = item.split("=", 1)
        out[key.strip()] = value.strip()
    return out


def build_config(flat: dict[str, Any], origin: str = "the command line") -> RunConfig:
    """Validated RunConfig, or InputError with every problem on one line each."""
    nested = nested_from_flat(flat, origin)
    try:
        return RunConfig.model_validate(nested)
    except ValidationError as exc:
        raise InputError(validation_message(exc)) from None


def _progress_callback(progress: Progress):
    tasks: dict[str, int] = {}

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


def _print_summary(summary: dict[str, Any], as_json: bool) -> None:
    if as_json:
        clean = {
            k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in summary.items()
        }
        print(json.dumps(clean, sort_keys=False))
        return
    table = Table(title="graindrag run", show_header=False)
    for key, value in summary.items():
        table.add_row(key, f"{value:.6g}" if isinstance(value, float) else str(value))
    Console().print(table)


def _fail(exc: Exception) -> None:
    err.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False, soft_wrap=True)
    raise typer.Exit(2)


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
    speed: Annotated[str | None, Opt(help='drag speed, e.g. "103 cm/s" (SI if no unit)')] = None,
    depth: Annotated[
        str | None, Opt(help='depth below the settled surface, e.g. "3.75 cm"')
    ] = None,
    grains: Annotated[int | None, Opt(help="number of grains in the bed")] = None,
    width: Annotated[str | None, Opt(help='container width, e.g. "100 cm"')] = None,
    travel: Annotated[str | None, Opt(help="distance dragged (default 270 d_small)")] = None,
    seed: Annotated[int | None, Opt(help="bed seed (independent runs)")] = None,
    threads: Annotated[int | None, Opt(help="threads (default all cores)")] = None,
    dt: Annotated[str | None, Opt(help='time step, "auto" (t_c/50) or a time')] = None,
    out: Annotated[Path | None, Opt(help="result file (NetCDF)")] = None,
    config: Annotated[Path | None, Opt(help="TOML file with the same names")] = None,
    set_: Annotated[list[str] | None, Opt("--set", help="section.name=value")] = None,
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
) -> None:
    """Run one drag experiment and write its result file."""
    try:
        flat: dict[str, Any] = load_toml(config) if config else {}
        given = {
            "shape": shape,
            "speed": speed,
            "depth": depth,
            "grains": grains,
            "width": width,
            "travel": travel,
            "seed": seed,
            "threads": threads,
            "dt": dt,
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


def default_output(cfg: RunConfig) -> Path:
    """``graindrag-out/<shape>-V<cm/s>-D<cm>-s<seed>.nc``."""
    v = cfg.drag.speed * 100
    d = cfg.drag.depth * 100
    return Path("graindrag-out") / f"{cfg.intruder.shape}-V{v:g}-D{d:g}-s{cfg.bed.seed}.nc"


DEMO = {
    "grains": 4000,
    "width": "40 cm",
    "travel": "30 cm",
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
