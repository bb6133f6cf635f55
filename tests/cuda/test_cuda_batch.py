"""Lockstep batching of threads (batch.Broker) and the batched sweep path, on the simulator."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

from graindrag.batch import Broker
from graindrag.config import RunConfig
from graindrag.study import sweep as sweep_mod
from graindrag.study.spec import build_spec


def assert_bitwise_same(a, b) -> None:
    assert a.step == b.step
    for name in ("frc", "acc", "faces", "prof", "ist"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    np.testing.assert_array_equal(a.state.dyn, b.state.dyn)


def test_threads_through_a_broker_equal_each_alone(sim_factory) -> None:
    """Three threads with their own observer schedules and step counts share engine calls."""
    kw = [dict(seed=12, n=20, shape="circle"), dict(seed=13, n=16, shape="ellipse", dt=1e-6),
          dict(seed=14, n=12, shape=None)]  # fmt: skip
    plans = [(7, 3), (5, 2), (4, 4)]  # (steps, observer interval)
    alone = []
    for k, (steps, every) in zip(kw, plans, strict=True):
        sim = sim_factory(**k)
        sim.attach(lambda s: None, every=every)
        sim.run(steps)
        alone.append(sim)
    broker = Broker()
    broker.reserve(3)  # the first call waits for all three threads
    batched = [sim_factory(**k) for k in kw]
    errors: list[BaseException] = []

    def work(sim, steps: int, every: int) -> None:
        broker.join()
        try:
            sim.attach(lambda s: None, every=every)
            sim.run(steps)
        except BaseException as exc:  # pragma: no cover - reported below
            errors.append(exc)
        finally:
            broker.leave()

    threads = [
        threading.Thread(target=work, args=(sim, *plan))
        for sim, plan in zip(batched, plans, strict=True)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    assert not errors
    assert broker.largest == 3  # the first calls of all three ran as one batch
    # lockstep: (3, 2, 4 steps) for all three, then the third is done: (3, 2), then (1, 1)
    assert broker.batches == 3
    for a, b in zip(alone, batched, strict=True):
        assert_bitwise_same(a, b)


def test_batched_sweep_runs_every_task_through_the_broker(
    tmp_path: Path, monkeypatch, sim_factory
) -> None:
    """The sweep's batched path: beds first, then the runs as threads in shared engine calls.

    Settling and the drag are replaced by a few steps of a small cuda simulation each (a real
    run takes minutes of simulated GPU time).
    """
    make_sim = sim_factory
    seen: list[tuple[str, int]] = []
    lock = threading.Lock()

    def fake_settle(cfg_data, cache):
        make_sim(int(cfg_data["bed"]["seed"]) + 20, n=10, shape=None).run(2)
        return "key"

    def fake_run(cfg_data, path, cache, bed_key=None):
        cfg = RunConfig.model_validate(cfg_data)
        sim = make_sim(cfg.bed.seed + 30, n=12, shape="circle")
        sim.run(3)
        with lock:
            seen.append((Path(path).name, sim.step))
        return {"status": "done", "path": path}

    monkeypatch.setattr(sweep_mod, "settle_task", fake_settle)
    spec = build_spec(
        grid={"shapes": ["circle"], "speeds": ["1 m/s"], "depths": ["2 cm"], "seeds": [0, 1, 2]},
        params={"grains": 200, "width": "10 cm", "travel": "3 cm", "numerics.backend": "cuda"},
    )
    notes: list[str] = []
    summary = sweep_mod.sweep(
        spec, tmp_path / "study", runner=fake_run, batch=3, report=notes.append
    )
    assert summary.runs_done_now == 3 and not summary.failed
    assert sorted(step for _, step in seen) == [3, 3, 3]
    assert any("up to 3 runs each" in n for n in notes)


def test_batched_sweep_needs_the_cuda_backend(tmp_path: Path) -> None:
    spec = build_spec(
        grid={"shapes": ["circle"], "speeds": ["1 m/s"], "depths": ["2 cm"], "seeds": [0]},
        params={"grains": 200, "width": "10 cm", "travel": "3 cm"},
    )
    with pytest.raises(ValueError, match="numerics.backend='cuda'"):
        sweep_mod.sweep(spec, tmp_path / "study", batch=2)
