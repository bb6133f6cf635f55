"""Sweeps on Dask: a tiny study completes, survives a killed worker, skips what is done and
redoes a half-written file."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import study_faults
from study_helpers import TINY_FLAGS, tiny_spec
from typer.testing import CliRunner

from graindrag.cli import app
from graindrag.io import is_complete
from graindrag.study.spec import run_name
from graindrag.study.sweep import (
    config_mismatch,
    plan,
    run_done,
    run_order,
    stored_config_matches,
    sweep,
)

pytest.importorskip("distributed")
cloudpickle = pytest.importorskip("cloudpickle")

EXPECTED = sorted(run_name(p) for p in tiny_spec().points())


def _sweep_cli(out: Path, *extra: str) -> tuple[dict, subprocess.CompletedProcess]:
    """``graindrag sweep`` of the tiny study as a subprocess; its JSON line and the process."""
    args = [
        sys.executable,
        "-m",
        "graindrag",
        "sweep",
        "--speeds",
        "0.5 m/s,150 cm/s",
        "--depths",
        "1.5 cm",
        "--seeds",
        "0-1",
        *TINY_FLAGS,
        "--out",
        str(out),
        "--workers",
        "2",
        "--json",
        "--quiet",
        *extra,
    ]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = [ln for ln in proc.stdout.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stdout  # --json: one line on stdout, nothing else
    return json.loads(lines[0]), proc


def _files(out: Path) -> list[str]:
    return sorted(p.name for p in (out / "runs").iterdir())


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> tuple[Path, dict]:
    """The tiny study (2 speeds x 2 seeds) run once by the CLI on its own 2-worker cluster."""
    out = tmp_path_factory.mktemp("sweep") / "tiny"
    summary, _ = _sweep_cli(out)
    return out, summary


def test_tiny_study_completes_on_local_cluster(finished) -> None:
    out, summary = finished
    assert summary == {
        "runs_total": 4,
        "runs_done_now": 4,
        "runs_skipped": 0,
        "out": str(out.resolve()),
    }
    assert _files(out) == EXPECTED
    assert all(is_complete(out / "runs" / name) for name in EXPECTED)
    # one bed per seed, shared by both speeds, settled by its own task
    assert len(list((out / "beds").glob("bed-*.npz"))) == 2
    assert len(list((out / "beds").glob("settle-*.json"))) == 2


def test_second_invocation_does_no_work(finished, tmp_path) -> None:
    out = tmp_path / "tiny"
    shutil.copytree(finished[0], out)

    def stamps() -> dict[str, int]:  # every run file and bed, by name
        return {p.name: p.stat().st_mtime_ns for d in ("runs", "beds") for p in (out / d).iterdir()}

    before = stamps()
    summary, proc = _sweep_cli(out)
    assert summary["runs_done_now"] == 0 and summary["runs_skipped"] == 4
    assert summary["runs_total"] == 4
    assert "4 runs: 0 done now, 4 already done, 0 failed" in proc.stderr
    # no run file rewritten, no bed settled
    assert stamps() == before
    # nothing to do, so no cluster is needed: a scheduler nobody listens on is never contacted
    summary, _ = _sweep_cli(out, "--scheduler", "tcp://127.0.0.1:9")
    assert summary["runs_skipped"] == 4
    # --out alone resumes the study recorded in study.json
    args = [sys.executable, "-m", "graindrag", "sweep", "--out", str(out), "--json"]
    again = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout.strip().splitlines()[-1])["runs_skipped"] == 4


def test_half_written_file_is_redone(finished, tmp_path, client) -> None:
    out = tmp_path / "tiny"
    shutil.copytree(finished[0], out)
    victim = out / "runs" / EXPECTED[1]
    size = victim.stat().st_size
    with open(victim, "r+b") as fh:  # a writer that died half-way (no atomic rename)
        fh.truncate(size // 2)
    assert not is_complete(victim)
    others = {n: (out / "runs" / n).stat().st_mtime_ns for n in EXPECTED if n != victim.name}
    notes: list[str] = []
    summary = sweep(tiny_spec(), out, client=client, report=notes.append)
    assert f"redoing {victim.name}: incomplete or corrupt" in notes, notes
    assert (summary.runs_done_now, summary.runs_skipped, summary.failed) == (1, 3, {})
    assert is_complete(victim) and victim.stat().st_size > size // 2
    assert {n: (out / "runs" / n).stat().st_mtime_ns for n in others} == others


@pytest.mark.slow
def test_killed_worker_is_rescheduled(tmp_path, client) -> None:
    out = tmp_path / "killed"
    cloudpickle.register_pickle_by_value(study_faults)  # workers cannot import tests/
    pids_before = set(client.run(os.getpid).values())
    summary = sweep(tiny_spec(), out, client=client, runner=study_faults.die_once)
    marker = (out / "killed-once").read_text().split()
    assert int(marker[0]) in pids_before  # a worker really died ...
    client.wait_for_workers(2, timeout=60)
    assert int(marker[0]) not in set(client.run(os.getpid).values())  # ... and was replaced
    assert (summary.runs_total, summary.runs_done_now, summary.runs_skipped) == (4, 4, 0)
    assert summary.failed == {}
    # every run present exactly once, complete, and no temporary files left behind
    assert _files(out) == EXPECTED
    assert all(
        run_done(out / "runs" / n, t.config)
        for n, t in zip(EXPECTED, sorted(plan(tiny_spec(), out), key=lambda t: t.name), strict=True)
    )
    assert sweep(tiny_spec(), out, client=client).runs_done_now == 0


def test_file_of_other_parameters_is_stale(finished) -> None:
    out = finished[0]
    task = plan(tiny_spec(), out)[0]
    assert config_mismatch(task.path, task.config) is None
    other = plan(tiny_spec(params={"grains": 400, "width": "8 cm", "travel": "1.9 cm"}), out)[0]
    assert other.path == task.path and not stored_config_matches(task.path, other.config)
    assert config_mismatch(task.path, other.config) == (
        "config.drag.travel is 0.02, the study asks for 0.019"
    )


def test_cli_on_an_existing_scheduler(tmp_path, client) -> None:
    """``--scheduler tcp://...`` runs on that cluster (and leaves it running)."""
    out = tmp_path / "remote"
    args = [
        "sweep",
        "--speeds",
        "1 m/s",
        "--depths",
        "1.5 cm",
        "--seeds",
        "3",
        *TINY_FLAGS,
        "--out",
        str(out),
        "--scheduler",
        client.scheduler.address,
        "--json",
    ]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout.strip().splitlines()[-1]) == {
        "runs_total": 1,
        "runs_done_now": 1,
        "runs_skipped": 0,
        "out": str(out.resolve()),
    }
    assert _files(out) == ["circle-V100-D1.5-s3.nc"]
    assert len(client.scheduler_info()["workers"]) == 2  # the cluster is still there


def test_cli_input_errors(tmp_path) -> None:
    runner = CliRunner()
    res = runner.invoke(app, ["sweep", "--out", str(tmp_path / "none")])
    assert res.exit_code == 2 and "STUDY.toml" in res.output
    res = runner.invoke(app, ["sweep", "--preset", "paper-sped"])
    assert res.exit_code == 2 and "paper-speed" in res.output
    res = runner.invoke(app, ["sweep", "--speeds", "1 m/s", "--depths", "1 cm", "--seeds", "2-1"])
    assert res.exit_code == 2 and "range" in res.output
    res = runner.invoke(
        app,
        ["sweep", "--speeds", "1 m/s", "--depths", "1 cm", "--width", "5 cm", "--travel", "10 cm"],
    )
    # a 5 cm box cannot even hold the intruder at its start (1.5 d_I = 3.81 cm + 1.27 cm)
    assert res.exit_code == 2 and "right wall" in res.output


def test_workers_write_files_under_a_local_lock(client) -> None:
    """xarray would take a scheduler-held distributed.Lock per file inside a worker."""
    cloudpickle.register_pickle_by_value(study_faults)
    plain, local = client.submit(study_faults.write_lock_modules, pure=False).result()
    assert plain.startswith("distributed")  # what xarray does by default in a worker
    assert not local.startswith("distributed")  # what io.write_result does


class _Done:
    """A finished future's stand-in: ``result()`` gives the task's record."""

    def __init__(self, record: dict) -> None:
        self.record = record

    def result(self) -> dict:
        return self.record


def test_runs_finished_by_another_sweep_count_as_skipped(tmp_path) -> None:
    from graindrag.study.sweep import SweepSummary, _collect

    tasks = plan(tiny_spec(), tmp_path)
    records = [{"status": "done", "reused": False}, {"status": "done", "reused": True}]
    records += [{"status": "failed", "error": "BedError: x"}, {"status": "done", "reused": False}]
    futures = {_Done(r): t for r, t in zip(records, tasks, strict=True)}
    summary = SweepSummary(runs_total=4, runs_done_now=0, runs_skipped=0, out=tmp_path)
    _collect(list(futures), futures, summary, False, lambda text: None)
    assert (summary.runs_done_now, summary.runs_skipped) == (2, 1)
    assert list(summary.failed) == [tasks[2].name]


def _worker_monitoring(dask_worker) -> tuple[bool, float]:
    """(stack profiler on, event-loop tick in s) of a worker, run there by ``client.run``."""
    return "profile" in dask_worker.periodic_callbacks, dask_worker._tick_interval


def test_own_local_cluster_runs_without_fine_grained_monitoring() -> None:
    """The sweep's LocalCluster starts with LOCAL_CLUSTER_QUIET: no worker profiler, 1 s ticks
    in the scheduler and the workers, and leaves the caller's Dask config as it was."""
    import dask

    from graindrag.study.sweep import _open_client

    default_tick = dask.config.get("distributed.admin.tick.interval")
    client, cluster = _open_client(1, None)
    try:
        assert list(client.run(_worker_monitoring).values()) == [(False, 1.0)]
        assert cluster.scheduler._tick_interval == 1.0
        for nanny in cluster.workers.values():
            assert nanny.memory_manager.memory_monitor_interval == 1.0
    finally:
        client.close()
        cluster.close()
    assert dask.config.get("distributed.admin.tick.interval") == default_tick
    assert dask.config.get("distributed.worker.profile.enabled") is True  # Dask's default


class _Killed(Exception):
    """Stands for a kill in the middle of a run."""


class _StopAfterCheckpoint:
    """Observer that stops the run (as a kill would) once its first checkpoint is on disk."""

    def __init__(self, ckpt: Path) -> None:
        self.ckpt = ckpt
        self.calls = 0

    def __call__(self, sim) -> None:
        self.calls += 1
        if self.calls > 2 and self.ckpt.exists():
            raise _Killed("stopped after the first checkpoint")

    def dataset(self):
        import xarray as xr

        return xr.Dataset()


def test_run_task_continues_a_killed_run_and_starts_afresh_over_a_stale_checkpoint(
    tmp_path,
) -> None:
    """A sweep's run continues from the checkpoint a killed attempt left (bit for bit, its
    CPU and wall time carried over); a checkpoint it cannot use is deleted, not a failure."""
    from graindrag.checkpoint import checkpoint_path, load_checkpoint, save_checkpoint
    from graindrag.experiment import DragExperiment, checkpoint_progress
    from graindrag.io import read_result
    from graindrag.study.sweep import run_task

    cache = str(tmp_path / "beds")
    cfg = plan(tiny_spec(), tmp_path)[0].config
    ref = run_task(cfg.model_dump(), str(tmp_path / "ref.nc"), cache)
    assert ref["status"] == "done" and not ref["reused"]
    drag_ref = read_result(tmp_path / "ref.nc")["drag"].values

    killed = tmp_path / "killed.nc"
    ckpt = checkpoint_path(killed)
    stop = _StopAfterCheckpoint(ckpt)
    with pytest.raises(_Killed):
        DragExperiment(cfg, cache=cache, observers=[stop]).run(killed, checkpoint_every=1)
    assert ckpt.exists() and not killed.exists()
    payload = load_checkpoint(ckpt)
    spent = payload["spent"]
    assert 0 < spent["cpu_drag"] <= spent["cpu"] and 0 < spent["wall_drag"] <= spent["wall"]
    # how far the killed attempt got, as `graindrag show` reports it: the first checkpoint
    # comes after the first sample of the drag, well before its end
    share = (payload["sim"]["step"] - payload["plan"]["start_step"]) / payload["plan"]["steps"]
    assert checkpoint_progress(killed, cfg) == share and 0 < share < 0.5
    # mark the time the killed attempt spent, so that the result shows it was carried over
    payload["spent"] = {k: v + 1e5 for k, v in spent.items()}
    payload.pop("graindrag_version")
    save_checkpoint(ckpt, payload)
    t0 = time.perf_counter()
    done = run_task(cfg.model_dump(), str(killed), cache)
    took = time.perf_counter() - t0
    assert done["status"] == "done" and not ckpt.exists()
    assert np.array_equal(read_result(killed)["drag"].values, drag_ref)
    assert 1e5 + spent["wall"] <= done["wall_s"] <= 1e5 + spent["wall"] + took
    assert done["cpu_s"] >= 1e5 + spent["cpu"]

    stale = tmp_path / "stale.nc"
    save_checkpoint(checkpoint_path(stale), {"config": "{}", "plan": {}})
    again = run_task(cfg.model_dump(), str(stale), cache)
    assert again["status"] == "done" and not checkpoint_path(stale).exists()
    assert np.array_equal(read_result(stale)["drag"].values, drag_ref)


def test_runs_with_a_checkpoint_start_first_then_the_longest(tmp_path: Path) -> None:
    """0.5 m/s runs cost more than the 1.5 m/s ones; a 1.5 m/s run a killed sweep left
    in flight goes before both, the others keep longest first (seed order among equals)."""
    tasks = plan(tiny_spec(), tmp_path)
    cost = {t.point.speed: t.cost for t in tasks}
    assert cost[0.5] > cost[1.5]
    order = [(t.point.speed, t.point.seed) for t in run_order(tasks)]
    assert order == [(0.5, 0), (0.5, 1), (1.5, 0), (1.5, 1)]
    resumed = next(t for t in tasks if (t.point.speed, t.point.seed) == (1.5, 1))
    resumed.path.parent.mkdir(parents=True, exist_ok=True)
    (resumed.path.parent / (resumed.path.name + ".ckpt")).write_bytes(b"in flight")
    order = [(t.point.speed, t.point.seed) for t in run_order(tasks)]
    assert order == [(1.5, 1), (0.5, 0), (0.5, 1), (1.5, 0)]
