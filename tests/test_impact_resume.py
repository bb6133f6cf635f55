"""The impact protocol on the shared Experiment base: checkpoints and resume in the library,
bit for bit, and its own parameter checks only (a drop never travels the drag path)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from graindrag.checkpoint import CheckpointError, checkpoint_path, load_checkpoint, save_checkpoint
from graindrag.cli import app
from graindrag.experiment import DragExperiment, RunResult
from graindrag.impact import ImpactExperiment, _RestWatch, impact
from graindrag.io import is_complete, read_result
from graindrag.measure import IntruderRecorder
from graindrag.overrides import build_config, config_from_overrides

# 1,600 grains in 16 cm settle to ~9.7 cm; the default drag travel (81 cm) is far longer
# than the box, which a drop does not care about
SMALL = {"grains": 1600, "width": 0.16, "seed": 3, "threads": 1}
# what differs between two equal runs: the clocks, and whether the bed came from the cache
VARIES = ("wall_s", "drag_wall_s", "bed_from_cache")


class Stop(Exception):
    pass


@pytest.fixture(scope="module")
def beds(tmp_path_factory: pytest.TempPathFactory):
    return tmp_path_factory.mktemp("impact-beds")


@pytest.fixture(scope="module")
def whole(beds) -> RunResult:
    """The uninterrupted drop (it also settles the bed the others reuse)."""
    return impact(config_from_overrides(**SMALL), speed=1.0, cache=beds)


def _interrupted(cfg, beds, out, reports: int = 3, **kwargs) -> None:
    """A drop stopped at its ``reports``-th progress report (every 50 samples), with a
    checkpoint at every sample before it."""
    calls = {"n": 0}

    def stop(_done: float, _total: float, text: str) -> None:
        if text == "impact":
            calls["n"] += 1
            if calls["n"] == reports:
                raise Stop

    with pytest.raises(Stop):
        ImpactExperiment(cfg, cache=beds, progress=stop, **kwargs).run(out, checkpoint_every=1)
    assert checkpoint_path(out).exists() and not out.exists()


def _same_value(a: object, b: object) -> bool:
    """Equal, NaN equal to NaN (a summary value, or a file attribute read back)."""
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    return bool(np.array_equal(a, b, equal_nan=True))


def test_interrupted_impact_resumes_bitwise(whole, beds, tmp_path) -> None:
    cfg = config_from_overrides(**SMALL)
    out = tmp_path / "drop.nc"
    _interrupted(cfg, beds, out, speed=1.0)
    saved = load_checkpoint(checkpoint_path(out))
    assert saved["protocol"] == {"name": "impact", "height": 0.0, "speed": 1.0}
    # 15 ms in, the body is in the bed: the rest watch's state travels with the checkpoint
    assert saved["watchers"]["rest"]["touched"] is True
    times: list[float] = []
    resumed = ImpactExperiment(
        cfg, speed=1.0, cache=beds, progress=lambda t, *_: times.append(t)
    ).run(out, resume=True)
    # it continued from the checkpoint: its first report is the one the stop interrupted
    # (a run from scratch would give the same result, but report 5 ms first)
    assert times[0] > 0.01
    assert is_complete(out) and not checkpoint_path(out).exists()
    a, b = whole.dataset, resumed.dataset
    assert list(a.data_vars) == list(b.data_vars)
    for name in a.data_vars:
        assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name
    assert whole.summary["at_rest"] and whole.summary["penetration"] > 0.0
    for key, value in whole.summary.items():
        if key not in (*VARIES, "output"):
            assert _same_value(resumed.summary[key], value), key
    assert resumed.summary["output"] == str(out)
    # the file: the same attributes as the uninterrupted run's, no ``output`` (as before)
    attrs = read_result(out).attrs
    assert "output" not in attrs and attrs["title"] == "graindrag impact run"
    for key, value in whole.dataset.attrs.items():
        if key not in VARIES:
            assert _same_value(attrs[key], value), key

    # resuming the finished file does no work and gives the same summary, in the same order
    reports: list[float] = []
    again = impact(cfg, speed=1.0, out=out, resume=True, progress=lambda t, *_: reports.append(t))
    assert reports == []
    assert list(again.summary) == list(resumed.summary)
    for key, value in resumed.summary.items():
        assert _same_value(again.summary[key], value), key
    assert again.summary["at_rest"] is True and again.summary["bed_from_cache"] is True


def test_a_checkpoint_of_another_drop_or_protocol_is_refused(beds, tmp_path) -> None:
    cfg = config_from_overrides(**SMALL, travel=0.1, **{"drag.motion": "free"})
    out = tmp_path / "drop.nc"
    _interrupted(cfg, beds, out, reports=1, speed=1.0)
    with pytest.raises(CheckpointError, match="different configuration"):
        impact(cfg, speed=2.0, out=out, cache=beds, resume=True)
    # the same configuration as a (free) drag run: the protocol tells them apart
    with pytest.raises(CheckpointError, match="different configuration"):
        DragExperiment(cfg, cache=beds).run(out, resume=True)
    assert checkpoint_path(out).exists()  # refused, not removed


def test_rest_watch_state_round_trips(tmp_path) -> None:
    rec = IntruderRecorder(("body",), 4, 0.0, 0.0, 0.0)
    for touched, rest in ((True, 0.25), (False, None)):
        watch = _RestWatch(rec, 0.01, 0.0127, 1.0)
        watch.touched, watch.rest_since = touched, rest
        back = load_checkpoint(save_checkpoint(tmp_path / "w.ckpt", {"w": watch.state_dict()}))
        other = _RestWatch(rec, 0.01, 0.0127, 1.0)
        other.load_state(back["w"])
        assert (other.touched, other.rest_since) == (touched, rest)


ISSUE_DROP = {"shape": "circle", "grains": 3000, "width": "30 cm", "motion": "free"}


def test_the_drag_path_does_not_stop_an_impact() -> None:
    """``graindrag impact --shape circle --speed "1 m/s" --grains 3000 --width "30 cm"``:
    the default travel (81 cm) exceeds the box, which only the drag protocol refuses."""
    cfg = build_config(ISSUE_DROP)
    assert ImpactExperiment(cfg, speed=1.0).dt > 0.0
    with pytest.raises(ValueError, match=r"drag\.travel=0\.81 m .*right wall: travel must be <"):
        DragExperiment(cfg)


def test_the_impact_command_accepts_it_and_run_refuses_it_early(monkeypatch, tmp_path) -> None:
    seen: dict[str, object] = {}

    def fake_run(self: ImpactExperiment, out=None, **kwargs: object) -> RunResult:
        seen.update(speed=self.speed, width=self.cfg.container.width, out=out)
        return RunResult(dataset=xr.Dataset(), summary={"penetration": 0.01})

    monkeypatch.setattr(ImpactExperiment, "run", fake_run)
    args = ["--shape", "circle", "--grains", "3000", "--width", "30 cm", "--quiet", "--json"]
    res = CliRunner().invoke(app, ["impact", "--speed", "1 m/s", *args])
    assert res.exit_code == 0, res.output
    assert seen == {"speed": 1.0, "width": 0.3, "out": None}
    # `graindrag run` of the same box still fails, with the parameter and its range, before
    # it settles anything
    cache = tmp_path / "beds"
    res = CliRunner().invoke(app, ["run", *args, "--cache-dir", str(cache)])
    assert res.exit_code == 2
    assert "drag.travel=0.81 m" in res.output and "travel must be < 0.2" in res.output
    assert not cache.exists() or not any(cache.iterdir())
