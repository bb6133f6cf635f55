"""Execute a study on Dask distributed: one task per run, one result file per task.

The directory it writes is :mod:`~.directory`'s; which runs are done and which to start first,
:mod:`~.runs`'.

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
import importlib.util
import json
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..config import RunConfig

# the planning and record names lived here before runs.py and directory.py: kept importable
from .directory import (  # noqa: F401
    BEDS_DIR,
    RUNS_DIR,
    SETTLE_PREFIX,
    SPEC_FILE,
    _axis_union,
    _same_grid_value,
    read_spec,
    union_spec,
    write_spec,
)
from .runs import (  # noqa: F401
    IGNORED_CONFIG_KEYS,
    UNREADABLE,
    RunState,
    RunTask,
    _attrs_mismatch,
    _file_state,
    _short_hash,
    bed_group,
    config_mismatch,
    cpu_left,
    plan,
    run_done,
    run_order,
    run_states,
    stored_config_matches,
    work_done,
)
from .spec import StudySpec

__all__ = [
    "RunState",
    "RunTask",
    "SweepSummary",
    "bed_group",
    "config_mismatch",
    "cpu_left",
    "plan",
    "read_spec",
    "run_done",
    "run_order",
    "run_states",
    "run_task",
    "settle_task",
    "sweep",
    "work_done",
    "write_spec",
]

#: Retries of a task that raised (a worker that dies is rescheduled independently of this).
DEFAULT_RETRIES = 2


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

