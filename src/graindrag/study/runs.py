"""Planning a study's runs and reading their state: which are done, partial or missing, how
much of the work is done and what is left, and the order a sweep starts them in.

A run is done when its result file is complete (:func:`graindrag.io.is_complete`) and its
stored config equals the one the study asks for (:func:`config_mismatch`); a missing,
truncated, corrupt or stale file is redone.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

from ..config import RunConfig, flatten_for_attrs
from ..io import result_attrs
from .directory import RUNS_DIR
from .spec import RunPoint, StudySpec, estimated_cost, run_name

__all__ = [
    "IGNORED_CONFIG_KEYS",
    "RunState",
    "RunTask",
    "bed_group",
    "config_mismatch",
    "cpu_left",
    "plan",
    "run_done",
    "run_order",
    "run_states",
    "stored_config_matches",
    "work_done",
]

#: Keys whose stored and requested values may differ without making a run stale.
# the engine that made a run does not make it another run: GPU and CPU files count alike
IGNORED_CONFIG_KEYS: frozenset[str] = frozenset({"numerics.backend"})


@dataclass
class RunTask:
    """One planned run: its point in the grid, full config, result path and cost weight."""

    point: RunPoint
    config: RunConfig
    path: Path
    cost: float

    @property
    def name(self) -> str:
        return self.path.name


# --------------------------------------------------------------------------- planning
def _scalar(value: Any) -> Any:
    """A NetCDF attr as a plain Python value (numpy scalars and 1-element arrays unwrapped)."""
    if hasattr(value, "item") and getattr(value, "size", 1) == 1:
        return value.item()
    return value


def _same_value(stored: Any, wanted: Any) -> bool:
    """Equality of an attr read back from NetCDF and the freshly flattened config value."""
    stored = _scalar(stored)
    if isinstance(wanted, float) or isinstance(stored, float):
        try:
            return math.isclose(float(stored), float(wanted), rel_tol=1e-12, abs_tol=0.0)
        except (TypeError, ValueError):
            return False
    return stored == wanted


def config_mismatch(path: Path, cfg: RunConfig) -> str | None:
    """Why the ``config.*`` attrs of result file ``path`` are not ``cfg`` (None: they are).

    Never raises: a file that cannot be opened gives the reason as text.
    """
    try:
        attrs = result_attrs(path, complete=False)
    except Exception as exc:
        return f"cannot be read ({type(exc).__name__}: {exc})"
    return _attrs_mismatch(attrs, cfg)


def _attrs_mismatch(attrs: dict[str, Any], cfg: RunConfig) -> str | None:
    """:func:`config_mismatch` on attrs already read."""
    stored = {k[7:]: _scalar(v) for k, v in attrs.items() if k.startswith("config.")}
    wanted = flatten_for_attrs(cfg)
    defaults = _default_attrs()
    for key in sorted((set(stored) | set(wanted)) - IGNORED_CONFIG_KEYS):
        if key not in stored:
            # an option added after the file was written describes, at its default, the
            # behaviour the file was made with (the same rule as the report's)
            if key in defaults and _same_value(defaults[key], wanted[key]):
                continue
            return f"made without config.{key}"
        if key not in wanted:
            return f"has config.{key}, which this graindrag does not know"
        if not _same_value(stored[key], wanted[key]):
            return f"config.{key} is {stored[key]!r}, the study asks for {wanted[key]!r}"
    return None


@functools.cache
def _default_attrs() -> dict[str, Any]:
    """``config.*`` attrs of the default RunConfig (for options a file predates)."""
    return flatten_for_attrs(RunConfig())


def stored_config_matches(path: Path, cfg: RunConfig) -> bool:
    """Whether the ``config.*`` attrs of result file ``path`` equal ``cfg``; never raises."""
    return config_mismatch(path, cfg) is None


UNREADABLE = "incomplete or corrupt"


def _file_state(path: Path, cfg: RunConfig) -> tuple[dict[str, Any] | None, str | None]:
    """One read of the file at ``path``: its attrs if it is the complete result of exactly
    this config, else why the next sweep redoes it ((None, None): no file there)."""
    if not path.exists():
        return None, None
    try:
        attrs = result_attrs(path)
    except Exception:
        return None, UNREADABLE
    reason = _attrs_mismatch(attrs, cfg)
    return (attrs, None) if reason is None else (None, reason)


def run_done(path: Path, cfg: RunConfig) -> bool:
    """A complete result file of exactly this run's config is already at ``path``."""
    return _file_state(path, cfg)[0] is not None


def plan(spec: StudySpec, out: Path) -> list[RunTask]:
    """Every run of ``spec`` with its config and result path under ``out/runs``."""
    runs = Path(out) / RUNS_DIR
    configs = spec.check()
    return [
        RunTask(point=p, config=cfg, path=runs / run_name(p), cost=estimated_cost(cfg))
        for p, cfg in zip(spec.points(), configs, strict=True)
    ]


class RunState(NamedTuple):
    """A planned run's state: ``done``, ``partial`` or ``missing``, a note saying why,
    ``progress``, the share of its drag done (1 done; a checkpoint's share; else 0), and
    ``cpu_s``, the CPU seconds of a done run (NaN otherwise, or where its file has none)."""

    task: RunTask
    state: str
    note: str | None
    progress: float
    cpu_s: float = math.nan


def run_states(spec: StudySpec, out: Path) -> list[RunState]:
    """Each planned run with its state: ``done`` (a complete file of this config),
    ``partial`` (a checkpoint, which the next sweep continues, with how far it got and when
    it was written; or an incomplete file, or a checkpoint it cannot use: the next sweep
    redoes those) or ``missing`` (no file, or one of another config, which the next sweep
    redoes)."""
    from ..checkpoint import CheckpointError, checkpoint_path
    from ..experiment import checkpoint_progress

    states: list[RunState] = []
    for task in plan(spec, out):
        ckpt = checkpoint_path(task.path)
        attrs, reason = _file_state(task.path, task.config)
        if attrs is not None:
            cpu = attrs.get("cpu_s", math.nan)
            states.append(RunState(task, "done", None, 1.0, float(cpu)))
        elif ckpt.exists():
            age = (time.time() - ckpt.stat().st_mtime) / 60
            try:
                done = checkpoint_progress(task.path, task.config)
            except CheckpointError as exc:
                note = f"{exc}: the next sweep starts the run afresh"
                states.append(RunState(task, "partial", note, 0.0))
                continue
            note = f"checkpoint at {done:.0%} of the drag, written {age:.0f} min ago"
            states.append(RunState(task, "partial", note, done))
        elif reason == UNREADABLE:
            states.append(RunState(task, "partial", f"{UNREADABLE} file", 0.0))
        else:
            states.append(RunState(task, "missing", reason, 0.0))
    return states


def run_order(todo: Sequence[RunTask]) -> list[RunTask]:
    """The order a sweep starts its runs in: those with a checkpoint first (a killed sweep's
    runs in flight, at most one per worker: each finishes, and lands in the record, before
    new work starts), then longest first, which keeps the workers busy to the end."""
    from ..checkpoint import checkpoint_path

    return sorted(todo, key=lambda t: (not checkpoint_path(t.path).exists(), -t.cost))


def work_done(states: Sequence[RunState]) -> float:
    """The share of a study's estimated work (particle-steps, :attr:`RunTask.cost`) done:
    finished runs whole, checkpointed ones by their progress."""
    total = sum(s.task.cost for s in states)
    return sum(s.task.cost * s.progress for s in states) / total if total > 0 else 1.0


def cpu_left(states: Sequence[RunState]) -> float:
    """CPU seconds the rest of a study should take: each run's work left (particle-steps,
    as in :func:`work_done`) at the CPU seconds per particle-step of the finished runs at
    its speed, or of all finished runs where none at its speed is. The rate per step falls
    with the speed (more list rebuilds: at paper scale 1.96e7 particle-steps per CPU second
    at 10.3 cm/s, 1.1e7 at 309), hence by speed. NaN before any run is done; the rates are
    of the machine that ran them."""
    done = [s for s in states if s.state == "done" and math.isfinite(s.cpu_s) and s.cpu_s > 0]
    if not done:
        return math.nan

    def rate(runs: Sequence[RunState]) -> float:
        return sum(s.cpu_s for s in runs) / sum(s.task.cost for s in runs)

    overall = rate(done)
    by_speed: dict[float, list[RunState]] = {}
    for s in done:
        by_speed.setdefault(s.task.point.speed, []).append(s)
    rates = {v: rate(runs) for v, runs in by_speed.items()}
    return sum(
        s.task.cost * (1.0 - s.progress) * rates.get(s.task.point.speed, overall) for s in states
    )


def bed_group(cfg: RunConfig) -> str:
    """A key shared by runs that need the same intruder-free settled bed.

    Built from every section except drag, intruder and measure, which never shape the bed;
    it may split runs that do share a bed (then the second settling task finds the bed in the
    cache), never merge runs that do not.
    """
    data = cfg.model_dump(exclude={"drag", "intruder", "measure"})
    text = json.dumps(data, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _short_hash(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:16]


