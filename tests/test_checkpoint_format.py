"""Checkpoints are arrays + JSON: exact round trips, and crafted files cannot run code."""

from __future__ import annotations

import hashlib
import io
import math
import pickle
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from graindrag.checkpoint import MAGIC, CheckpointError, load_checkpoint, save_checkpoint
from graindrag.kernels.layout import A_STEPS
from graindrag.measure import FlowField, IntruderRecorder, SnapshotRecorder


def _signed(body: bytes, magic: bytes = MAGIC) -> bytes:
    """A file with a valid header and checksum around ``body`` (what an attacker can make)."""
    return magic + hashlib.sha256(body).hexdigest().encode() + b"\n" + body


class _Boom:
    """Unpickling this would create the file ``target``."""

    def __init__(self, target: Path) -> None:
        self.target = target

    def __reduce__(self):
        return (Path.touch, (self.target,))


def test_nested_payload_round_trips_exactly(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    payload = {
        "config": '{"a": 1}',
        "plan": {"steps": 1234, "t0": 0.1 + 0.2, "snap_steps": [5, 10], "flag": True},
        "loop": (1e-300, 7, math.inf),
        "sim": {
            "dyn": rng.standard_normal((7, 50)),
            "ids": np.arange(50, dtype=np.int64)[::-1].copy(),
            "stats": np.zeros(3, dtype=np.int32),
            "empty": np.empty((0, 4)),
            "step": np.int64(99),
            "fresh": np.bool_(False),
            "nan": math.nan,
        },
        "missing": None,
    }
    back = load_checkpoint(save_checkpoint(tmp_path / "c.ckpt", payload))
    assert back["config"] == payload["config"] and back["missing"] is None
    assert back["plan"] == payload["plan"]
    assert back["loop"] == payload["loop"] and isinstance(back["loop"], tuple)
    for name in ("dyn", "ids", "stats", "empty"):
        a, b = payload["sim"][name], back["sim"][name]
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), name
    assert back["sim"]["step"] == 99 and back["sim"]["fresh"] is False
    assert math.isnan(back["sim"]["nan"])


def test_objects_are_refused_on_save(tmp_path: Path) -> None:
    with pytest.raises(TypeError, match=r"payload.plan.obj has type _Boom"):
        save_checkpoint(tmp_path / "c.ckpt", {"plan": {"obj": _Boom(tmp_path / "x")}})
    with pytest.raises(TypeError, match="object array"):
        save_checkpoint(tmp_path / "c.ckpt", {"a": np.array([None, 1], dtype=object)})
    assert not (tmp_path / "c.ckpt").exists()


@pytest.mark.parametrize("magic", [MAGIC, b"GRAINDRAG-CHECKPOINT 1\n"])
def test_a_crafted_pickle_cannot_run_code(tmp_path: Path, magic: bytes) -> None:
    target = tmp_path / "pwned"
    path = tmp_path / "evil.ckpt"
    path.write_bytes(_signed(pickle.dumps({"x": _Boom(target)}), magic))
    with pytest.raises(CheckpointError, match="refused|never loaded"):
        load_checkpoint(path)
    assert not target.exists()


def test_an_npz_with_object_arrays_is_refused(tmp_path: Path) -> None:
    target = tmp_path / "pwned"
    buf = io.BytesIO()
    meta = np.frombuffer(b'{"x": {"__array__": "a0"}}', dtype=np.uint8)
    np.savez(buf, __meta__=meta, a0=np.array([_Boom(target), 1], dtype=object))
    path = tmp_path / "evil.ckpt"
    path.write_bytes(_signed(buf.getvalue()))
    with pytest.raises(CheckpointError, match="other than plain arrays"):
        load_checkpoint(path)
    assert not target.exists()
    # metadata pointing at a missing array, or no metadata at all: refused as well
    for entries in ({"__meta__": meta}, {"a0": np.zeros(2)}):
        buf = io.BytesIO()
        np.savez(buf, **entries)
        path.write_bytes(_signed(buf.getvalue()))
        with pytest.raises(CheckpointError):
            load_checkpoint(path)


def _same(a: xr.Dataset, b: xr.Dataset) -> None:
    assert set(a.variables) == set(b.variables)
    for name in a.variables:
        x, y = a[name].values, b[name].values
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), name
    assert a.attrs == b.attrs


def _filled_recorders() -> list:
    rng = np.random.default_rng(3)
    forces = IntruderRecorder(("curved", "flat"), 6, 0.125, 0.04)
    for k in range(5):
        forces.time.append(0.01 * (k + 1))
        forces.disp.append(0.001 * (k + 1))
        forces.totals.append(rng.standard_normal(A_STEPS + 1))
        forces.faces.append(rng.standard_normal((2, 3)))
        forces.prof.append(rng.standard_normal((6, 3)))
        forces.pose.append(tuple(rng.standard_normal(6)))
    flow = FlowField((0.03, 0.02), 0.005, 0.2)
    flow.count[:] = rng.integers(0, 5, flow.count.shape)
    flow.svx[:] = rng.standard_normal(flow.count.shape)
    flow.samples = 3
    snaps = SnapshotRecorder([10, 20, 30], 0.125)
    snaps.radius = np.full(4, 0.0015)
    snaps.records.append(
        {"time": 0.5, "ix": 0.1, "iy": 0.05, **{k: rng.standard_normal(4) for k in
         ("x", "y", "vx", "vy", "spin", "force")}}
    )  # fmt: skip
    return [forces, flow, snaps]


def test_recorder_state_survives_a_checkpoint(tmp_path: Path) -> None:
    recorders = _filled_recorders()
    path = save_checkpoint(tmp_path / "r.ckpt", {f"r{k}": r.state_dict() for k, r in
                                                 enumerate(recorders)})  # fmt: skip
    saved = load_checkpoint(path)
    for k, rec in enumerate(recorders):
        back = type(rec).from_state(saved[f"r{k}"])
        _same(rec.dataset(), back.dataset())
    # an empty recorder too (a checkpoint before the first sample)
    empty = IntruderRecorder(("surface",), 4, 0.0, 0.0)
    back = IntruderRecorder.from_state(load_checkpoint(
        save_checkpoint(tmp_path / "e.ckpt", {"r": empty.state_dict()}))["r"])  # fmt: skip
    assert back.samples == 0 and back.dataset().sizes["time"] == 0
