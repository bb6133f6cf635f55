"""Execute a study on Dask distributed: one task per run, one result file per task.

Layout of a study directory ``OUT``::

    OUT/study.json        the spec of the last sweep (``graindrag sweep --out OUT`` resumes it)
    OUT/runs/*.nc         one result file per run, named by :func:`~.spec.run_name`
    OUT/runs/*.nc.ckpt    the checkpoint of a run in flight (gone once its file is written)
    OUT/beds/             the settled-bed cache shared by all workers (``bed-<key>.npz``)

Scheduling: by default a ``LocalCluster`` with one single-threaded worker process per core
(each run is given ``threads = 1``); ``scheduler="tcp://HOST:PORT"`` connects to an existing
scheduler instead (dask-jobqueue, Kubernetes ...), in which case ``OUT`` must be on a file
system every worker sees. Runs are grouped by the bed they need (every parameter that shapes
the settled bed: grains, seed, box, contact law, numerics; with the default
``bed.insertion = "carve"`` one bed per seed serves every shape, depth and speed): one
settling task per bed goes first and the runs of that bed depend on it, so each bed is settled
once and never by two workers at the same time. Runs are then started longest first (the
estimated particle-steps, :func:`~.spec.estimated_cost`), which keeps the workers busy to the
end, after the runs that left a checkpoint (:func:`run_order`).

Restarting: a run whose file is complete (:func:`graindrag.io.is_complete`) and whose stored
config equals the one the study asks for is skipped; a missing, truncated, corrupt or stale
file is redone (and overwritten atomically, so the old file stays readable until the new one
is on disk). Each task writes its own file as soon as it finishes, and checkpoints the run in
flight every :data:`RUN_CHECKPOINT_WALL` seconds beside it, so Ctrl-C or a lost machine loses
at most that much of each run in flight: the next sweep continues it from its checkpoint, bit
for bit, with its CPU and wall time carried over (a checkpoint another version or config
wrote is deleted and the run starts afresh). A worker that dies mid-run has its task
rescheduled by Dask on another worker (up to ``distributed.scheduler.allowed-failures``
times, default 3), which continues it from its checkpoint; a task that raises an
unexpected exception is retried ``retries`` times. A run that fails for a reason retrying
cannot cure (the depth does not fit the bed, a blow-up, a bad parameter) is reported and
not retried.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.util
import json
import math
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from ..config import RunConfig, flatten_for_attrs
from ..io import result_attrs
from .spec import RunPoint, StudySpec, estimated_cost, run_name

__all__ = [
    "RunState",
    "RunTask",
    "SweepSummary",
    "bed_group",
    "config_mismatch",
    "cpu_left",
    "plan",
    "run_done",
    "run_order",
    "run_states",
    "run_task",
    "settle_task",
    "sweep",
    "work_done",
]

RUNS_DIR = "runs"
BEDS_DIR = "beds"
SPEC_FILE = "study.json"
SETTLE_PREFIX = "settle-"
#: Retries of a task that raised (a worker that dies is rescheduled independently of this).
DEFAULT_RETRIES = 2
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


@dataclass
class SweepSummary:
    """What a sweep did; ``as_json()`` is the one line ``graindrag sweep --json`` prints."""

    runs_total: int
    runs_done_now: int
    runs_skipped: int
    out: Path
    failed: dict[str, str] = field(default_factory=dict)
    wall_s: float = 0.0
    dashboard: str | None = None

    def as_json(self) -> str:
        return json.dumps(
            {
                "runs_total": self.runs_total,
                "runs_done_now": self.runs_done_now,
                "runs_skipped": self.runs_skipped,
                "out": str(self.out),
            }
        )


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


def _token(cfg: RunConfig, path: Path) -> str:
    """Dask key part of a run: the same run into the same file gets the same key, so two
    clients of one scheduler share it instead of computing it twice."""
    return _short_hash(json.dumps([cfg.model_dump(), str(path)], sort_keys=True, default=str))


# --------------------------------------------------------------------------- worker tasks
def settle_task(cfg_data: dict[str, Any], cache: str) -> str:
    """Settle (or find in the cache) the intruder-free bed of a run; returns its key.

    A bed actually settled here leaves ``settle-<key>.json`` (grains, settling steps, wall and
    CPU time) beside it in the cache, from which the report projects the cost of larger studies.
    """
    from ..bed import settled_bed
    from ..simulation import resolve_threads

    cfg = RunConfig.model_validate(cfg_data)
    t0, cpu0 = time.perf_counter(), time.process_time()
    bed = settled_bed(cfg, cache=cache)
    if not bed.from_cache:
        record = {
            "key": bed.key,
            "grains": int(bed.state.n),
            "settle_time": bed.settle_time,
            "settle_steps": bed.settle_steps,
            "wall_s": time.perf_counter() - t0,
            "cpu_s": time.process_time() - cpu0,
            "threads": resolve_threads(cfg.numerics.threads),
        }
        path = Path(cache) / f"{SETTLE_PREFIX}{bed.key}.json"
        tmp = path.with_name(f".{path.name}.{os.getpid()}.partial")
        tmp.write_text(json.dumps(record) + "\n")
        os.replace(tmp, path)
    return bed.key


#: Wall seconds between the checkpoints of a sweep's run in flight: the most of a run that a
#: killed sweep loses. A paper-scale speed-design checkpoint (31,276 grains) is 7.9 MB and
#: takes 0.03-0.05 s to write at the start of a run, under 0.1% of the interval.
RUN_CHECKPOINT_WALL = 300.0


def run_task(
    cfg_data: dict[str, Any], path: str, cache: str, bed_key: str | None = None
) -> dict[str, Any]:
    """Run one experiment on a worker and write its result file; returns a small record.

    ``status`` is ``done`` or ``failed`` with ``error`` for failures retrying cannot cure;
    ``reused`` marks a file that was already complete when the task began (another sweep on
    the same directory, or an earlier attempt whose worker died after writing): the sweep
    counts it as skipped, not as done now.
    ``bed_key`` only orders the task after its settling task.
    """
    from ..bed import BedError
    from ..checkpoint import CheckpointError, checkpoint_path
    from ..experiment import DragExperiment
    from ..simulation import SimulationBlowup

    del bed_key
    cfg = RunConfig.model_validate(cfg_data)
    out = Path(path)
    record: dict[str, Any] = {"path": str(out), "worker_pid": os.getpid()}
    if run_done(out, cfg):
        return {**record, "status": "done", "reused": True}
    experiment = DragExperiment(cfg, cache=cache)
    try:
        try:
            result = experiment.run(out, resume=True, checkpoint_wall=RUN_CHECKPOINT_WALL)
        except CheckpointError:  # another version's or config's checkpoint: start afresh
            checkpoint_path(out).unlink(missing_ok=True)
            result = experiment.run(out, resume=True, checkpoint_wall=RUN_CHECKPOINT_WALL)
    except (BedError, SimulationBlowup, ValueError) as exc:
        return {**record, "status": "failed", "error": f"{type(exc).__name__}: {exc}"}
    # the run's CPU seconds (a busy machine stretches wall_s, not cpu_s) are in its summary,
    # summed over a resumed run's processes: the report projects larger studies from them
    s = result.summary
    keep = (
        "drag_mean",
        "lift_mean",
        "contacts_mean",
        "cpu_s",
        "wall_s",
        "drag_wall_s",
        "particle_steps_per_s",
        "bed_from_cache",
    )
    return {**record, "status": "done", "reused": False, **{k: s[k] for k in keep}}


# --------------------------------------------------------------------------- the sweep
def _dashboard_text(client: Any) -> str | None:
    """The dashboard address, or why there is none."""
    link = getattr(client, "dashboard_link", None)
    if importlib.util.find_spec("bokeh") is None:
        return None if link is None else f"{link} (needs bokeh: pip install bokeh)"
    return link


#: Dask settings of the sweep's own LocalCluster (not of a ``--scheduler`` cluster). A run is
#: minutes of one Numba call per chunk of steps, so Dask's fine-grained monitoring buys
#: nothing, yet at its defaults (a 20 ms event-loop tick in every server, a 10 ms stack
#: profiler in every worker, 100 ms nanny memory polls, 500 ms system monitor) it costs about
#: 15% of one core on an idle 2-worker cluster; with these, under 2%
#: (``benchmarks/dask_overhead.py``). Memory limits still hold, checked every second.
LOCAL_CLUSTER_QUIET: dict[str, Any] = {
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.worker.profile.enabled": False,
}


def _open_client(workers: int | None, scheduler: str | None) -> tuple[Any, Any]:
    """(client, cluster): a LocalCluster of single-threaded processes, or a remote scheduler."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        return Client(scheduler), None
    import dask

    from ..simulation import available_threads

    n = workers or max(1, min(available_threads(), os.cpu_count() or 1))
    # without bokeh there is no dashboard, but the scheduler's HTTP server still binds a port:
    # a free one then, so a second study on the same machine does not warn about 8787
    dashboard = ":8787" if importlib.util.find_spec("bokeh") is not None else ":0"
    # read when the scheduler, nannies and workers start (the nannies hand it to their workers)
    with _workers_ignore_sigint(), dask.config.set(LOCAL_CLUSTER_QUIET):
        cluster = LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, dashboard_address=dashboard
        )
    return Client(cluster), cluster


@contextlib.contextmanager
def _workers_ignore_sigint() -> Iterator[None]:
    """Start worker processes with SIGINT ignored (an ignored signal stays ignored across
    exec, and Python then installs no handler), so Ctrl-C in a terminal, which signals the
    whole process group, reaches only the sweep, which then closes the cluster in order."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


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


def union_spec(old: StudySpec, new: StudySpec) -> StudySpec | None:
    """The study two sweeps on one directory make together, or None if they are not one
    (or their union is not a valid study).

    Sweeps of the same name, preset, scale and shared parameters are parts of one study
    (e.g. one shape first, the others later): its grid is the union of their axes, and
    its explicit runs the union of theirs. A grid with no speeds or depths has no points,
    so it adds nothing to the other's axes.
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
    try:
        return StudySpec.model_validate(data)
    except ValueError:  # e.g. two speeds of the union would share a file name
        return None


def write_spec(spec: StudySpec, out: Path) -> Path:
    """Record the spec in ``out/study.json`` (atomically) so ``--out OUT`` alone resumes it.

    A study already recorded there that ``spec`` extends (:func:`union_spec`) is kept and
    extended, so that a report of the directory sees every part of it; any other is
    replaced.
    """
    out.mkdir(parents=True, exist_ok=True)
    path = out / SPEC_FILE
    try:
        old = read_spec(out)
    except ValueError:  # a corrupt or foreign study.json: replaced
        old = None
    if old is not None:
        spec = union_spec(old, spec) or spec
    tmp = out / f".{SPEC_FILE}.{os.getpid()}.partial"
    tmp.write_text(spec.model_dump_json(indent=2) + "\n")
    os.replace(tmp, path)
    return path


def read_spec(out: Path) -> StudySpec | None:
    """The spec recorded in ``out/study.json``, if any."""
    path = Path(out) / SPEC_FILE
    if not path.is_file():
        return None
    return StudySpec.model_validate_json(path.read_text())


Reporter = Callable[[str], None]


def sweep(
    spec: StudySpec,
    out: str | os.PathLike[str],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    client: Any = None,
    cache: str | os.PathLike[str] | None = None,
    retries: int = DEFAULT_RETRIES,
    progress: bool = False,
    report: Reporter | None = None,
    runner: Callable[..., dict[str, Any]] = run_task,
    batch: int | None = None,
) -> SweepSummary:
    """Run every run of ``spec`` not yet done into ``out``; returns what was done.

    ``client`` (a ``distributed.Client``) is used as is; otherwise one is opened on
    ``scheduler`` or on a new LocalCluster of ``workers`` processes (default: the cores) and
    closed at the end. ``cache`` defaults to ``out/beds``. ``progress`` draws a rich progress
    bar on stderr; ``report`` receives one-line notes (dashboard link, failures). ``runner``
    replaces :func:`run_task` (same signature), e.g. to inject faults in tests.
    ``batch``: run on this process's GPU instead of Dask, up to ``batch`` runs at a time in
    one batched engine (every run needs ``numerics.backend="cuda"``; see :func:`_run_batched`).
    """
    t0 = time.perf_counter()
    note = report or (lambda text: None)
    out = Path(out).resolve()
    tasks = plan(spec, out)
    write_spec(spec, out)
    cache_path = str(Path(cache).resolve() if cache is not None else out / BEDS_DIR)
    todo = []
    for t in tasks:
        attrs, reason = _file_state(t.path, t.config)
        if attrs is not None:
            continue
        todo.append(t)
        if reason:
            note(f"redoing {t.name}: {reason}")
    summary = SweepSummary(
        runs_total=len(tasks), runs_done_now=0, runs_skipped=len(tasks) - len(todo), out=out
    )
    if not todo:
        summary.wall_s = time.perf_counter() - t0
        return summary
    todo = run_order(todo)
    if batch is not None:
        _run_batched(todo, cache_path, batch, summary, progress, note, runner)
        summary.wall_s = time.perf_counter() - t0
        return summary
    from distributed import as_completed

    own = client is None
    cluster = None
    if own:
        client, cluster = _open_client(workers, scheduler)
    futures: dict[Any, RunTask] = {}
    try:
        summary.dashboard = _dashboard_text(client)
        if summary.dashboard:
            note(f"dashboard: {summary.dashboard}")
        beds: dict[str, Any] = {}
        top = len(todo) + 1
        for task in todo:
            group = bed_group(task.config)
            if group not in beds:
                beds[group] = client.submit(
                    settle_task,
                    task.config.model_dump(),
                    cache_path,
                    key=f"graindrag-bed-{group}-{_short_hash(cache_path)}",
                    priority=top + 1,
                    retries=retries,
                    pure=False,
                )
        for rank, task in enumerate(todo):
            fut = client.submit(
                runner,
                task.config.model_dump(),
                str(task.path),
                cache_path,
                beds[bed_group(task.config)],
                key=f"graindrag-run-{task.path.stem}-{_token(task.config, task.path)}",
                priority=top - rank,
                retries=retries,
                pure=False,
            )
            futures[fut] = task
        _collect(as_completed(futures), futures, summary, progress, note)
    except BaseException as exc:
        if isinstance(exc, KeyboardInterrupt) and own:
            _quiet_shutdown()
        for fut in futures:
            fut.cancel()
        raise
    finally:
        if own:
            client.close()
            if cluster is not None:
                cluster.close()
    summary.wall_s = time.perf_counter() - t0
    return summary


def _run_batched(
    todo: list[RunTask],
    cache_path: str,
    batch: int,
    summary: SweepSummary,
    progress: bool,
    note: Reporter,
    runner: Callable[..., dict[str, Any]],
) -> None:
    """The runs as threads of this process, their GPU steps batched (:class:`..batch.Broker`).

    Up to ``batch`` runs go at once, each in its own thread doing exactly what a Dask worker
    does (:func:`settle_task` for each bed first, then :func:`run_task`: the usual per-run
    result files, so the study stays resumable and mixes with CPU-made files); every engine
    call of the running threads is gathered into one batch. A finished run's slot is taken by
    the next one (longest first).
    """
    from concurrent.futures import ThreadPoolExecutor, as_completed

    from ..batch import Broker

    if batch < 1:
        raise ValueError(f"batch must be >= 1 run, got {batch}")
    for t in todo:
        if t.config.numerics.backend != "cuda":
            raise ValueError(
                f"batch={batch} runs on the GPU: every run needs numerics.backend='cuda', "
                f"{t.name} has {t.config.numerics.backend!r} (--backend cuda)"
            )
    broker = Broker()

    def joined(fn: Callable[..., Any], *args: Any) -> Any:
        broker.join()
        try:
            return fn(*args)
        finally:
            broker.leave()

    beds = {bed_group(t.config): t for t in todo}
    with ThreadPoolExecutor(max_workers=batch, thread_name_prefix="graindrag-gpu") as pool:
        broker.reserve(min(batch, len(beds)))
        for fut in [
            pool.submit(joined, settle_task, t.config.model_dump(), cache_path)
            for t in beds.values()
        ]:
            try:
                fut.result()
            except Exception as exc:  # the runs of that bed then fail with the reason
                note(f"settling failed: {type(exc).__name__}: {exc}")
        broker.reserve(min(batch, len(todo)))
        futures = {
            pool.submit(joined, runner, t.config.model_dump(), str(t.path), cache_path): t
            for t in todo
        }
        _collect(as_completed(futures), futures, summary, progress, note)
    note(f"gpu: {broker.batches} batched engine calls, up to {broker.largest} runs each")


def _quiet_shutdown() -> None:
    """Silence Dask's and tornado's logs while an interrupted sweep tears its cluster down:
    the cancellation of runs in flight is intended, its tracebacks tell the user nothing."""
    import logging

    for name in ("distributed", "tornado"):
        logging.getLogger(name).setLevel(logging.CRITICAL)


def _collect(
    completed: Any,
    futures: dict[Any, RunTask],
    summary: SweepSummary,
    progress: bool,
    note: Reporter,
) -> None:
    """Wait for every run, counting done/failed, with a cost-weighted progress bar."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    n = len(futures)
    total_cost = sum(t.cost for t in futures.values())
    bar = Progress(
        TextColumn("runs {task.fields[done]}/" + str(n)),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f}%"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        disable=not progress,
    )
    with bar:
        tid = bar.add_task("sweep", total=total_cost, done="0")
        for finished, fut in enumerate(completed, start=1):
            task = futures[fut]
            try:
                record = fut.result()
            except Exception as exc:  # KilledWorker after too many deaths, retries spent
                record = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
            if record.get("status") == "done" and record.get("reused"):
                # another sweep on the same directory finished it after this one planned
                summary.runs_skipped += 1
            elif record.get("status") == "done":
                summary.runs_done_now += 1
            else:
                summary.failed[task.name] = str(record.get("error"))
                note(f"run {task.name} failed: {record.get('error')}")
            bar.update(tid, advance=task.cost, done=str(finished))
            if hasattr(fut, "release"):  # a Dask future (not a thread's, see _run_batched)
                fut.release()
