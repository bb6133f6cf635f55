"""The open Python API: own measurements, beds and outlines go through a real (tiny) run."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import graindrag
from graindrag.bed import BedError, settled_bed
from graindrag.overrides import build_config

TINY = {"grains": 400, "width": 0.08, "travel": 0.02, "depth": 0.015, "speed": 1.0,
        "threads": 1, "seed": 4}  # fmt: skip


class IntruderTrack:
    """A user's recorder: the intruder's x at every sample (optionally failing at sample n)."""

    def __init__(self, fail_at: int | None = None) -> None:
        self.x: list[float] = []
        self.fail_at = fail_at

    def __call__(self, sim: graindrag.Simulation) -> None:
        self.x.append(sim.intruder_position[0])
        if self.fail_at is not None and len(self.x) == self.fail_at:
            raise RuntimeError("stopped by the test")

    def dataset(self) -> xr.Dataset:
        return xr.Dataset({"track_x": ("time", np.array(self.x), {"units": "m"})})

    def state_dict(self) -> dict:
        return {"x": np.array(self.x)}

    @classmethod
    def from_state(cls, state: dict) -> IntruderTrack:
        track = cls()
        track.x = [float(v) for v in state["x"]]
        return track


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("beds")


@pytest.fixture(scope="module")
def reference(cache: Path, tmp_path_factory: pytest.TempPathFactory) -> graindrag.RunResult:
    out = tmp_path_factory.mktemp("ref") / "ref.nc"
    return graindrag.run(**TINY, cache=cache, out=out, observers=[IntruderTrack()])


def _same_data(a: xr.Dataset, b: xr.Dataset) -> None:
    assert set(a.data_vars) == set(b.data_vars)
    for name in a.data_vars:
        x, y = a[name].values, b[name].values
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), name


def test_public_names() -> None:
    from graindrag import bed, intruder, io, measure

    assert graindrag.read_result is io.read_result
    assert graindrag.Outline is intruder.Outline and graindrag.segment is intruder.segment
    assert graindrag.Recorder is measure.Recorder and graindrag.load_bed is bed.load_bed
    assert isinstance(measure.IntruderRecorder(("surface",), 4, 0.0, 0.0), graindrag.Recorder)
    assert set(graindrag.__all__) <= set(dir(graindrag))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = graindrag.nope


def test_observer_variables_land_in_the_result_file(reference: graindrag.RunResult) -> None:
    ds = graindrag.read_result(reference.path)
    track = ds["track_x"].values
    assert ds["track_x"].attrs["units"] == "m" and track.size == ds.sizes["time"] > 10
    x_start = 1.5 * 0.0254
    # the intruder moves at exactly 1 m/s: its x is the start plus the recorded displacement
    np.testing.assert_allclose(track - x_start, ds["displacement"].values, rtol=0, atol=1e-12)


def test_observer_checks(cache: Path) -> None:
    with pytest.raises(TypeError, match=r"observers\[0\] \(int\) is not a recorder"):
        graindrag.run(**TINY, cache=cache, observers=[3])

    class Clash(IntruderTrack):
        def dataset(self) -> xr.Dataset:
            return xr.Dataset({"drag": ("time", np.array(self.x))})

    with pytest.raises(ValueError, match="'forces' and 'observer0' both write the variable"):
        graindrag.run(**TINY, cache=cache, observers=[Clash()])


def test_bed_from_arrays_is_the_same_run(reference: graindrag.RunResult, cache: Path) -> None:
    base = settled_bed(build_config(TINY), cache=cache)
    s = base.state
    from graindrag.kernels.layout import VX, VY, W, X, Y

    bed = graindrag.bed_from_arrays(
        s.dyn[X], s.dyn[Y], s.radius, s.mass, width=TINY["width"], vx=s.dyn[VX], vy=s.dyn[VY],
        spin=s.dyn[W],
    )  # fmt: skip
    assert bed.surface_height == base.surface_height
    again = graindrag.run(**TINY, bed=bed, observers=[IntruderTrack()], cache=cache)
    _same_data(reference.dataset, again.dataset)
    assert again.dataset.attrs["bed_source"] == bed.key
    with pytest.raises(BedError, match="inside the box"):
        graindrag.bed_from_arrays(s.dyn[X] + 1.0, s.dyn[Y], s.radius, s.mass, width=0.08)
    with pytest.raises(BedError, match="insertion='carve'"):
        graindrag.DragExperiment(build_config({**TINY, "bed.insertion": "settle_with"}), bed=bed)


def test_bed_file_and_resume_with_a_stateful_observer(
    reference: graindrag.RunResult, cache: Path, tmp_path: Path
) -> None:
    path = graindrag.save_bed(settled_bed(build_config(TINY), cache=cache), tmp_path / "b.npz")
    out = tmp_path / "r.nc"
    exp = graindrag.DragExperiment(
        build_config(TINY), bed=str(path), observers=[IntruderTrack(fail_at=8)]
    )
    with pytest.raises(RuntimeError, match="stopped by the test"):
        exp.run(out, checkpoint_every=1)  # a checkpoint at every sample
    assert (tmp_path / "r.nc.ckpt").exists() and not out.exists()
    given = IntruderTrack()
    resumed = graindrag.run(**TINY, bed=path, out=out, resume=True, observers=[given])
    _same_data(reference.dataset, resumed.dataset)
    # it continued from the checkpoint: the observer was rebuilt from its saved state, so the
    # instance passed in saw nothing (a run from scratch would have filled it)
    assert given.x == []
    assert resumed.dataset.attrs["bed_source"] == str(path)
    with pytest.raises(BedError, match="not a graindrag bed"):
        graindrag.load_bed(out)


def test_custom_outline_runs_like_the_builtin_shape(cache: Path) -> None:
    r = 0.5 * 0.0254
    own = graindrag.Outline.from_pieces(
        [graindrag.arc((0, 0), r, 0.0, math.pi, face=0), graindrag.segment((-r, 0), (r, 0), 1)],
        ("curved", "flat"),
        "my_half_disk",
    )
    mine = graindrag.run(**TINY, cache=cache, outline=own)
    builtin = graindrag.run(**{**TINY, "shape": "half_circle"}, cache=cache)
    _same_data(builtin.dataset, mine.dataset)
    assert mine.dataset.attrs["intruder_outline"] == "custom (my_half_disk)"
    assert list(mine.dataset["face"].values) == ["curved", "flat"]
    with pytest.raises(ValueError):  # the pieces do not close
        graindrag.Outline.from_pieces([graindrag.arc((0, 0), r, 0.0, math.pi)])
    with pytest.raises(ValueError, match="theta_span"):
        graindrag.arc((0, 0), r, 0.0, 7.0)
