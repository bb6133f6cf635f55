"""What a study is: a grid of runs (or an explicit list) plus the parameters every run shares.

A study is ``shapes x speeds x depths x seeds`` (the grid) and/or an explicit list of runs,
each run being one :func:`graindrag.run` whose config is the shared parameters plus its
shape, speed, depth and seed. Every run has a deterministic file name from those four values,
``<shape>-V<cm/s>-D<cm>-s<seed>.nc`` (the default name of ``graindrag run``), so a study that
is started again finds what it already did.

TOML format of ``graindrag sweep STUDY.toml`` (every key optional; values may carry units)::

    name = "speed-scan"            # default: the file's stem (or the preset's name)
    preset = "paper-speed"         # start from a preset (paper-speed, paper-depth) ...
    scale = "quick"                # ... at this scale (full, quick); default full
    shapes = ["circle", "half_circle", "inverted_half_circle"]
    speeds = ["10.3 cm/s", "103 cm/s", "2.06 m/s"]
    depths = ["3.75 cm", "7.5 cm"]
    seeds = 5                      # a count (seeds 0..4) or a list: [0, 3, 7]

    [run]                          # shared by every run: the flags of `graindrag run` ...
    grains = 31276
    width = "100 cm"
    travel = "81 cm"
    threads = 1                    # per worker (the default in a study)
    "contact.mu_intruder" = 0.27   # ... and any section.name key of RunConfig,

    [run.measure]                  # or a table per config section
    snapshots = 4

    [[runs]]                       # explicit runs, added to the grid (if any)
    shape = "circle"
    speed = "309 cm/s"
    depth = "15 cm"
    seed = 0

Keys given on the command line (``--speeds``, ``--grains`` ...) replace the file's, which
replace the preset's. Threads default to 1 per run: a study gets its parallelism from Dask
workers, one run each.

Presets (:func:`preset_spec`) are named specs at a scale (``full``, ``quick``): a package
registers its own with :func:`register_preset`, and a lookup imports the modules of
:data:`PLUGIN_MODULES` first. The paper's designs (``paper-speed``, ``paper-depth``) live in
:mod:`graindrag.paper.presets`.

A study directory's ``study.json`` (:func:`graindrag.study.sweep.write_spec`) holds the spec
of the whole study: its axes are the union of the sweeps' (so ``--out DIR`` with new values
extends it) and ``sweeps`` lists the grid each sweep asked for (:class:`SweepGrid`), whose
cells are the study's runs (:meth:`StudySpec.points`). A ``study.json`` without ``sweeps``
(written before it existed) is its own axes' product, as then.
"""

from __future__ import annotations

import difflib
import importlib
import itertools
import math
import tomllib
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..config import Length, RunConfig, Shape, Speed, validation_message
from ..overrides import InputError, build_config, run_file_name

__all__ = [
    "PLUGIN_MODULES",
    "RunPoint",
    "StudySpec",
    "SweepGrid",
    "build_spec",
    "load_plugins",
    "load_study_file",
    "parse_list",
    "preset_names",
    "preset_spec",
    "register_preset",
    "run_name",
]

#: The axes of a grid, in the order of ``shape x speed x depth x seed``.
GRID_AXES = ("shapes", "speeds", "depths", "seeds")
STUDY_KEYS = ("name", "preset", "scale", "shapes", "speeds", "depths", "seeds", "run", "runs")


class SpecError(ValueError):
    """A study description that cannot be used (bad key, bad value, clashing run names)."""


class RunPoint(BaseModel):
    """One run of a study: the four values that vary between runs."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    shape: Shape
    speed: Speed = Field(gt=0.0)
    depth: Length = Field(gt=0.0)
    seed: int = Field(ge=0)


def run_name(point: RunPoint) -> str:
    """``<shape>-V<cm/s>-D<cm>-s<seed>.nc``, the same name ``graindrag run`` gives by default."""
    return run_file_name(point.shape, point.speed, point.depth, point.seed)


def _unique(values: Iterable[Any]) -> list[Any]:
    """Values in first-seen order without repeats."""
    out: list[Any] = []
    for v in values:
        if v not in out:
            out.append(v)
    return out


class SweepGrid(BaseModel):
    """The cells one sweep asked for: its grid ``shapes x speeds x depths x seeds`` and its
    explicit runs (what ``study.json`` records per sweep, :attr:`StudySpec.sweeps`)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    shapes: list[Shape] = []
    speeds: list[Speed] = []
    depths: list[Length] = []
    seeds: list[int] = []
    runs: list[RunPoint] = []

    def points(self) -> list[RunPoint]:
        """The grid's cells (shape, depth, seed, speed order), then the explicit runs."""
        grid = [
            RunPoint(shape=sh, speed=v, depth=d, seed=s)
            for sh, d, s, v in itertools.product(self.shapes, self.depths, self.seeds, self.speeds)
        ]
        return _unique([*grid, *self.runs])


class StudySpec(BaseModel):
    """A study: the grid (shapes x speeds x depths x seeds), explicit runs, shared parameters.

    ``params`` holds the shared run parameters with the names of ``graindrag run``'s flags
    (``grains``, ``width``, ``travel``, ``threads`` ...) or dotted ``section.name`` keys;
    ``threads`` defaults to 1. ``preset``/``scale`` only record where the spec came from.
    ``sweeps``, which only a study directory's record sets, lists the grid each sweep on it
    asked for: then those cells are the study's runs, and the axes (their union) are the
    values a new sweep of the directory starts from.
    """

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    name: str = "study"
    shapes: list[Shape] = ["circle"]
    speeds: list[Speed] = []
    depths: list[Length] = []
    seeds: list[int] = [0]
    runs: list[RunPoint] = []
    params: dict[str, Any] = {}
    preset: str | None = None
    scale: Literal["full", "quick"] | None = None
    sweeps: list[SweepGrid] = []

    @field_validator("seeds", mode="before")
    @classmethod
    def _seed_count(cls, value: Any) -> Any:
        """``seeds = 5`` means seeds 0..4."""
        if isinstance(value, int) and not isinstance(value, bool):
            if value < 1:
                raise ValueError(f"a seed count must be >= 1, got {value}")
            return list(range(value))
        return value

    @field_validator("speeds", "depths")
    @classmethod
    def _positive(cls, values: list[float]) -> list[float]:
        for v in values:
            if not v > 0.0:
                raise ValueError(f"speeds and depths must be > 0, got {v}")
        return _unique(values)

    @field_validator("shapes")
    @classmethod
    def _shapes(cls, values: list[str]) -> list[str]:
        return _unique(values)

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, values: list[int]) -> list[int]:
        if any(s < 0 for s in values):
            raise ValueError(f"seeds must be >= 0, got {values}")
        return _unique(values)

    @model_validator(mode="after")
    def _distinct_names(self) -> StudySpec:
        seen: dict[str, RunPoint] = {}
        for p in self.points():
            name = run_name(p)
            if name in seen and seen[name] != p:
                raise ValueError(
                    f"runs {seen[name]} and {p} would share the file name {name}; "
                    "use speeds/depths that differ in the first 6 significant digits"
                )
            seen[name] = p
        return self

    def grid(self) -> SweepGrid:
        """This spec's own axes and explicit runs, as one sweep asks for them."""
        return SweepGrid(**self.model_dump(include={*GRID_AXES, "runs"}))

    def points(self) -> list[RunPoint]:
        """Every run: the grid (shape, depth, seed, speed order) then the explicit runs; for a
        recorded study (``sweeps``) the cells its sweeps asked for, each file name once."""
        if not self.sweeps:
            return self.grid().points()
        cells: dict[str, RunPoint] = {}
        for sweep in self.sweeps:
            for p in sweep.points():
                cells.setdefault(run_name(p), p)
        return list(cells.values())

    def run_params(self) -> dict[str, Any]:
        """Shared flat parameters with the study default ``threads = 1``."""
        return {"threads": 1, **self.params}

    def config(self, point: RunPoint) -> RunConfig:
        """The full, validated config of one run (``InputError`` on a bad parameter)."""
        flat = {
            **self.run_params(),
            "shape": point.shape,
            "speed": point.speed,
            "depth": point.depth,
            "seed": point.seed,
        }
        origin = f"the study {self.name!r} ({run_name(point)})"
        cfg = build_config(flat, origin)
        try:
            cfg.check_drag_path()  # a study's runs are drags: refuse a bad path before any work
        except ValueError as exc:
            raise InputError(f"{exc} (in {origin})") from None
        return cfg

    def check(self) -> list[RunConfig]:
        """Validate every run's config now (before any work starts); returns them."""
        points = self.points()
        if not points:
            raise SpecError(
                f"study {self.name!r} has no runs: give speeds and depths (the grid) or runs"
            )
        return [self.config(p) for p in points]


# --------------------------------------------------------------------------- presets
#: A preset: its spec at a scale (one of :data:`SCALES`, checked before the call).
PresetBuilder = Callable[[str], StudySpec]
#: The scales a preset is asked for: ``full`` (its design) and ``quick`` (cut down).
SCALES: tuple[str, ...] = ("full", "quick")
#: Modules that plug into the study when imported: presets (:func:`register_preset`) and the
#: runs a compact record keeps (:func:`graindrag.study.record.register_run_picker`). A lookup
#: imports them first (:func:`load_plugins`), so a name resolves without an import by hand.
PLUGIN_MODULES: list[str] = ["graindrag.paper"]
_PRESETS: dict[str, PresetBuilder] = {}
_LOADED: set[str] = set()


def register_preset(name: str, builder: PresetBuilder) -> None:
    """Make ``name`` a preset of ``graindrag sweep --preset``: ``builder(scale)`` returns its
    spec at ``scale`` (``full`` or ``quick``). Registering a name again replaces it."""
    _PRESETS[name] = builder


def load_plugins() -> None:
    """Import each of :data:`PLUGIN_MODULES` not yet loaded (one that fails to import raises)."""
    for module in PLUGIN_MODULES:
        if module not in _LOADED:
            importlib.import_module(module)
            _LOADED.add(module)


def preset_names() -> list[str]:
    """The registered presets, in the order they were registered."""
    load_plugins()
    return list(_PRESETS)


def preset_spec(name: str, scale: str = "full") -> StudySpec:
    """The preset ``name`` (e.g. ``paper-speed``, ``paper-depth``) at ``scale`` (full, quick)."""
    names = preset_names()
    if name not in names:
        raise SpecError(f"unknown preset {name!r}{_suggest(name, names)}")
    if scale not in SCALES:
        raise SpecError(f"unknown scale {scale!r}: use {' or '.join(SCALES)}")
    return _PRESETS[name](scale)


#: Names of the paper's presets that this module held before :mod:`graindrag.paper`: read
#: from there (kept for one release).
_MOVED_TO_PAPER = frozenset(
    {
        "PAPER_DEPTHS",
        "PAPER_DEPTH_SPEEDS",
        "PAPER_SEEDS",
        "PAPER_SPEEDS",
        "PAPER_SPEED_DEPTHS",
        "PRESETS",
        "QUICK",
        "QUICK_TRAVEL",
        "QUICK_WIDTH",
        "SHAPES3",
        "Scale",
    }
)


def __getattr__(name: str) -> Any:
    """The paper's preset constants under their old names (:mod:`graindrag.paper.presets`)."""
    if name in _MOVED_TO_PAPER:
        from ..paper import presets

        return getattr(presets, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --------------------------------------------------------------------------- building a spec
def _suggest(name: str, options: list[str]) -> str:
    close = difflib.get_close_matches(name, options, n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _flatten_params(table: dict[str, Any], origin: str) -> dict[str, Any]:
    """``[run]`` with nested section tables -> flat names and dotted keys."""
    flat: dict[str, Any] = {}
    for key, value in table.items():
        if isinstance(value, dict):
            for sub, v in value.items():
                if isinstance(v, dict):
                    raise SpecError(f"{origin}: [run.{key}.{sub}] nests too deep")
                flat[f"{key}.{sub}"] = v
        else:
            flat[key] = value
    return flat


def load_study_file(path: Path) -> dict[str, Any]:
    """The raw keys of a study TOML file (checked names; values validated later)."""
    try:
        data = tomllib.loads(Path(path).read_text())
    except FileNotFoundError:
        raise SpecError(f"study file {path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"study file {path} is not valid TOML: {exc}") from None
    for key in data:
        if key not in STUDY_KEYS:
            raise SpecError(f"unknown key {key!r} in {path}{_suggest(key, list(STUDY_KEYS))}")
    if "run" in data:
        if not isinstance(data["run"], dict):
            raise SpecError(f"{path}: 'run' must be a table of run parameters")
        data["params"] = _flatten_params(data.pop("run"), str(path))
    data.setdefault("name", Path(path).stem)
    return data


def parse_list(text: str | None) -> list[str] | None:
    """Comma-separated CLI values (``"10.3 cm/s, 1 m/s"``) as stripped strings."""
    if text is None:
        return None
    items = [t.strip() for t in text.split(",")]
    if not all(items):
        raise SpecError(f"empty item in the list {text!r}")
    return items


def parse_seeds(text: str | None) -> list[int] | None:
    """``"0,1,2"`` or inclusive ranges ``"0-4"`` (mixable: ``"0-2,7"``)."""
    items = parse_list(text)
    if items is None:
        return None
    seeds: list[int] = []
    for item in items:
        try:
            if "-" in item:
                lo, hi = (int(v) for v in item.split("-", 1))
                if hi < lo:
                    raise ValueError
                seeds.extend(range(lo, hi + 1))
            else:
                seeds.append(int(item))
        except ValueError:
            raise SpecError(f"cannot read {item!r} as a seed or a range like 0-4") from None
    return seeds


def build_spec(
    *,
    study_file: Path | None = None,
    preset: str | None = None,
    scale: str | None = None,
    grid: dict[str, Any] | None = None,
    params: dict[str, Any] | None = None,
    base: StudySpec | None = None,
) -> StudySpec:
    """Merge base or preset <- study file <- command line (later wins) into a validated spec.

    ``grid`` may hold ``shapes``, ``speeds``, ``depths``, ``seeds``, ``name`` (None = not
    given); ``params`` run parameters (flat names or dotted keys; None values ignored);
    ``base`` a spec to start from when no preset is named (the one a study directory records:
    it keeps the cells of its sweeps unless a grid axis is given, which makes the spec the
    product of the base's axes and the given ones).
    """
    data: dict[str, Any] = base.model_dump() if base is not None else {}
    file_data = load_study_file(study_file) if study_file is not None else {}
    preset = preset or file_data.pop("preset", None)
    file_scale = file_data.pop("scale", None)
    scale = scale or file_scale
    if preset is not None:
        data = preset_spec(preset, scale or "full").model_dump()
    elif scale not in (None, "full") and base is None:
        raise SpecError(f"--scale {scale} applies to a preset; give --preset or 'preset ='")
    if any(k in file_data for k in (*GRID_AXES, "runs")) or any(
        (grid or {}).get(k) is not None for k in GRID_AXES
    ):
        data["sweeps"] = []  # a new grid: this sweep asks for its product, not the record's
    shared = dict(data.get("params", {}))
    shared.update(file_data.pop("params", {}))
    data.update(file_data)
    data.update({k: v for k, v in (grid or {}).items() if v is not None})
    shared.update({k: v for k, v in (params or {}).items() if v is not None})
    data["params"] = shared
    try:
        return StudySpec.model_validate(data)
    except ValidationError as exc:
        raise SpecError(validation_message(exc)) from None


def estimated_cost(cfg: RunConfig) -> float:
    """Particle-steps of the drag phase, ``grains * travel / (V dt)``: weights for scheduling
    (longest first) and for the progress bar's ETA."""
    from ..experiment import drag_dt

    steps = math.ceil(cfg.resolved_travel() / (cfg.drag.speed * drag_dt(cfg)))
    return float(cfg.bed.grains) * steps
