"""Movies: the file decodes, one frame per stored snapshot, and a frame is ``graindrag plot``'s
snapshot picture; ``measure.snapshot_every`` plans one snapshot per that much travel."""

from __future__ import annotations

import math
from types import SimpleNamespace

import imageio.v3 as iio
import numpy as np
import pytest
import xarray as xr
from matplotlib.figure import Figure
from PIL import Image
from typer.testing import CliRunner

from graindrag.cli import app
from graindrag.config import RunConfig
from graindrag.experiment import DragExperiment
from graindrag.io import read_result
from graindrag.movie import (
    FRAME_DPI,
    FRAME_SIZE,
    MovieError,
    frame_figure,
    render_frame,
    write_movie,
)
from graindrag.plotting import PNG_DPI, plot_snapshot

#: Compared pictures are box-averaged onto this grid (pixels) before differencing, which
#: removes the antialiasing differences of drawing the same disks at 150 and 160 dpi.
GRID = (160, 80)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> xr.Dataset:
    """400 grains in an 8 cm box, 2 cm of travel, a snapshot every 4 mm: 5 snapshots."""
    folder = tmp_path_factory.mktemp("movie")
    out = folder / "run.nc"
    res = CliRunner().invoke(
        app,
        ["run", "--grains", "400", "--width", "8 cm", "--travel", "2 cm", "--depth", "1.5 cm",
         "--speed", "1 m/s", "--threads", "1", "--snapshot-every", "4 mm", "--quiet",
         "--cache-dir", str(folder / "beds"), "--out", str(out), "--json"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    return read_result(out)


def decode(path) -> np.ndarray:
    """Every frame of a movie file as (frames, height, width, 3) uint8."""
    if str(path).endswith(".gif"):
        return iio.imread(path, index=None)[..., :3]
    return iio.imread(path, plugin="FFMPEG")


def region(image: np.ndarray, fig: Figure, xlim, ylim) -> np.ndarray:
    """The part of ``image`` (``fig`` as last drawn) that shows the data rectangle ``xlim`` x
    ``ylim`` (cm) of the figure's first axes, box-averaged onto the :data:`GRID`."""
    corners = fig.axes[0].transData.transform([(xlim[0], ylim[0]), (xlim[1], ylim[1])])
    (x0, y0), (x1, y1) = corners
    height = image.shape[0]
    # 2% inset: the axes' spines and ticks sit on the edge of the data rectangle
    dx, dy = 0.02 * (x1 - x0), 0.02 * (y1 - y0)
    rows = slice(int(round(height - y1 + dy)), int(round(height - y0 - dy)))
    cols = slice(int(round(x0 + dx)), int(round(x1 - dx)))
    return np.asarray(Image.fromarray(image[rows, cols]).resize(GRID, Image.BOX), float)


def plotted(ds: xr.Dataset, index: int, **kwargs) -> tuple[np.ndarray, Figure]:
    """``graindrag plot``'s snapshot figure drawn at the dpi of the PNG it writes, and its
    pixels (one draw: the layout, hence ``transData``, belongs to these pixels)."""
    fig = plot_snapshot(ds, index, **kwargs)
    fig.set_dpi(PNG_DPI)
    return render_frame(fig), fig


def difference(movie_frame: np.ndarray, frame_fig: Figure, ds, index: int, **kwargs) -> float:
    """Mean |RGB difference| (0-255) between a movie frame and plot's snapshot ``index``, over
    the data rectangle plot shows."""
    still, fig = plotted(ds, index, **kwargs)
    xlim, ylim = fig.axes[0].get_xlim(), fig.axes[0].get_ylim()
    a = region(movie_frame, frame_fig, xlim, ylim)
    b = region(still, fig, xlim, ylim)
    return float(np.abs(a - b).mean())


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
@pytest.mark.parametrize(
    ("camera", "window"), [("lab", None), ("intruder", (0.06, 0.03))], ids=["lab", "intruder"]
)
def test_movie_decodes_one_frame_per_snapshot_and_matches_plot(
    tiny_run: xr.Dataset, tmp_path, suffix, camera, window
) -> None:
    ds = tiny_run
    path = write_movie(ds, tmp_path / f"m{suffix}", frame=camera, window=window, fps=5)
    frames = decode(path)
    width, height = (round(FRAME_DPI * s) for s in FRAME_SIZE)
    assert frames.shape == (ds.sizes["snapshot"], height, width, 3) == (5, 720, 1280, 3)
    first = frame_figure(ds, 0, frame=camera, window=window)
    # H.264 (yuv420p) and GIF's 256-colour palette are lossy: measured 0.2-1.2 of 255
    codec = np.abs(render_frame(first).astype(float) - frames[0]).mean()  # draws ``first``
    print(f"codec {codec:.3g}")
    assert codec < 3.0
    same = difference(frames[0], first, ds, 0, window=window)
    other = difference(frames[0], first, ds, 1, window=window)
    recoloured = difference(frames[0], first, ds, 0, window=window, color_by="speed")
    # measured: same 2.2-4.5 (codec, and the disks drawn at 150 vs 160 dpi on 3-px cells of
    # the grid); the next snapshot 38-51 and the same grains coloured by speed 16-17
    print(f"same {same:.3g} other {other:.3g} recoloured {recoloured:.3g}")
    assert same < 7.0
    assert other > 3 * same and recoloured > 3 * same


def test_movie_cli_and_errors(tiny_run: xr.Dataset, tmp_path) -> None:
    nc = tmp_path / "r.nc"
    from graindrag.io import write_result

    write_result(tiny_run, nc)
    out = tmp_path / "spin.gif"
    res = CliRunner().invoke(app, ["movie", str(nc), "-o", str(out), "--color", "spin"])
    assert res.exit_code == 0, res.output
    assert decode(out).shape[0] == 5
    for args, text in (
        (["--color", "pressure"], "color"),
        (["--frame", "wall"], "frame"),
        (["--fps", "0"], "fps"),
        (["-o", str(tmp_path / "m.avi")], ".mp4 or .gif"),
    ):
        cmd = ["movie", str(nc), "-o", str(tmp_path / "m.gif"), *args]
        res = CliRunner().invoke(app, cmd)
        assert res.exit_code == 2 and text in res.output, res.output
    with pytest.raises(MovieError, match="no snapshots"):
        write_movie(tiny_run.drop_dims(["snapshot", "grain"]), tmp_path / "m.gif")


def fake_start(step: int = 1000) -> tuple[SimpleNamespace, SimpleNamespace]:
    """The few attributes of a Simulation and a SettledBed that ``plan`` reads."""
    sim = SimpleNamespace(
        step=step,
        time=0.5,
        intruder_position=(0.04, 0.02),
        far_field_counters=lambda: [0] * 5,
        rebuilds=0,
    )
    return sim, SimpleNamespace(from_cache=True)


@pytest.mark.parametrize("spacing", [0.004, 0.0025, 0.0015])
def test_snapshot_every_plans_one_per_spacing(spacing: float) -> None:
    cfg = RunConfig.model_validate(
        {"bed": {"grains": 400}, "container": {"width": 0.08}, "drag": {"travel": 0.02,
         "depth": 0.015}, "measure": {"snapshot_every": spacing}}
    )  # fmt: skip
    exp = DragExperiment(cfg)
    sim, bed = fake_start()
    plan = exp.plan(sim, bed, 0.05)
    steps = np.array(plan["snap_steps"])
    travel = (steps - sim.step) * exp.dt * cfg.drag.speed
    count = math.floor(0.02 / spacing + 1e-9)
    assert steps.size == count
    # each at the sample nearest to j * spacing (within half a sample, 0.5 mm), the last one
    # at most at the last sample (the travel is not a whole number of samples)
    sample_travel = plan["every"] * exp.dt * cfg.drag.speed
    last = (plan["steps"] // plan["every"]) * sample_travel
    wanted = np.minimum(spacing * np.arange(1, count + 1), last)
    np.testing.assert_allclose(travel, wanted, rtol=0, atol=0.5 * sample_travel)
    assert np.all((steps - sim.step) % plan["every"] == 0)  # on sample steps
    assert steps[-1] <= sim.step + plan["steps"]


def test_snapshots_default_unchanged() -> None:
    cfg = RunConfig.model_validate(
        {"bed": {"grains": 400}, "container": {"width": 0.08}, "drag": {"travel": 0.02,
         "depth": 0.015}}
    )  # fmt: skip
    exp = DragExperiment(cfg)
    sim, bed = fake_start()
    plan = exp.plan(sim, bed, 0.05)
    samples = plan["steps"] // plan["every"]
    expected = [sim.step + plan["every"] * round(samples * k / 4) for k in (1, 2, 3, 4)]
    assert plan["snap_steps"] == expected


@pytest.mark.parametrize(
    ("spacing", "text"),
    [("0.1 mm", "must be in"), ("3 cm", "must be in"), ("-1 mm", "greater than 0")],
)
def test_snapshot_every_bad_values(spacing: str, text: str) -> None:
    # a negative spacing is a bad field (a ValidationError, a ValueError); one outside the
    # travel is refused by the drag protocol's path check (before any simulation)
    with pytest.raises(ValueError, match=text) as info:
        RunConfig.model_validate(
            {"bed": {"grains": 400}, "container": {"width": 0.08},
             "drag": {"travel": 0.02, "depth": 0.015}, "measure": {"snapshot_every": spacing}}
        ).check_drag_path()  # fmt: skip
    assert "snapshot_every" in str(info.value)


def test_snapshot_every_caps_the_count() -> None:
    with pytest.raises(ValueError, match="at most 1000"):
        RunConfig.model_validate(
            {"drag": {"travel": 0.9, "speed": 1.0},
             "measure": {"snapshot_every": 0.0008, "sample_interval": 0.0005}}
        ).check_drag_path()  # fmt: skip
