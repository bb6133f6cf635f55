"""Movies of one run from the snapshots stored in its result file (MP4 or animated GIF).

Each frame is one stored snapshot drawn by :func:`graindrag.plotting.draw_snapshot` (grains at
true size coloured by contact force, speed or spin, the intruder filled on top), the picture
``graindrag plot`` shows, so a frame and a still agree. The colour scale of each frame is that
frame's own (0 to the 99th percentile, like every still), so a frame never saturates.

Two cameras (``frame``):

* ``"lab"``: fixed. The window is ``graindrag plot``'s view of the first snapshot (the whole bed
  when it is at most 30 cm wide, else every grain), raised so that the highest grain of any
  frame fits; the intruder crosses it.
* ``"intruder"``: moves with the intruder, which stays at the centre of a ``window`` (default
  30 cm x 15 cm) while the grains stream past.

MP4 goes through imageio-ffmpeg (its wheel ships the ffmpeg encoder; H.264, yuv420p), GIF
through Pillow. Store enough frames with ``measure.snapshot_every`` (``graindrag run
--snapshot-every "5 mm"``): the default ``measure.snapshots = 4`` makes a four-frame movie.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

import numpy as np
import xarray as xr
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .io import read_result
from .plotting import COLOR_BY, SNAPSHOT_WIDTH, _window_mask, draw_snapshot

__all__ = ["FRAMES", "MovieError", "frame_figure", "lab_limits", "render_frame", "write_movie"]

#: Cameras a movie can use.
FRAMES = ("lab", "intruder")
#: Frame size in inches and dots per inch: 1280 x 720 pixels, both multiples of 16 as H.264's
#: macro blocks want (no rescaling by the encoder).
FRAME_SIZE = (8.0, 4.5)
FRAME_DPI = 160
#: Default window (width, height) of the intruder-frame camera, in m.
INTRUDER_WINDOW = (0.30, 0.15)
SUFFIXES = (".mp4", ".gif")

Camera = Literal["lab", "intruder"]


class MovieError(ValueError):
    """A movie that cannot be made: no snapshots, a bad option, an unknown file type."""


def _snapshot_count(ds: xr.Dataset) -> int:
    return int(ds.sizes["snapshot"]) if "snapshot" in ds.dims and "grain_x" in ds else 0


def lab_limits(ds: xr.Dataset) -> tuple[float, float, float, float]:
    """The fixed lab-frame window (x0, x1, y0, y1) in m: ``graindrag plot``'s view of the first
    snapshot, its top raised to the highest grain of any snapshot."""
    r = ds["grain_radius"].values
    x, y = ds["grain_x"].values, ds["grain_y"].values
    first = ds.isel(snapshot=0)
    ix, iy = float(first["snapshot_intruder_x"]), float(first["snapshot_intruder_y"])
    _, (x0, x1, y0, y1) = _window_mask(x[0], y[0], r, ix, iy, None)
    if float(np.max(x[0] + r) - np.min(x[0] - r)) > SNAPSHOT_WIDTH:  # wide bed: every grain
        x0, x1 = float(np.min(x - r)), float(np.max(x + r))
    return x0, x1, y0, max(y1, float(np.max(y + r)))


def frame_figure(
    ds: xr.Dataset,
    index: int,
    *,
    color_by: str = "force",
    frame: Camera = "lab",
    window: tuple[float, float] | None = None,
    limits: tuple[float, float, float, float] | None = None,
) -> Figure:
    """Frame ``index`` as a figure of :data:`FRAME_SIZE` inches (one snapshot axes).

    ``limits`` (lab frame only) is the precomputed :func:`lab_limits`, passed by
    :func:`write_movie` so that it is computed once per movie.
    """
    if color_by not in COLOR_BY:
        raise MovieError(f"color must be one of {', '.join(COLOR_BY)}, got {color_by!r}")
    if frame not in FRAMES:
        raise MovieError(f"frame must be one of {', '.join(FRAMES)}, got {frame!r}")
    count = _snapshot_count(ds)
    if count == 0:
        raise MovieError("the result holds no snapshots (measure.snapshots = 0)")
    fig = Figure(figsize=FRAME_SIZE, dpi=FRAME_DPI, layout="constrained")
    ax = fig.subplots()
    if frame == "intruder":
        draw_snapshot(fig, ax, ds, index, window or INTRUDER_WINDOW, color_by)
        return fig
    x0, x1, y0, y1 = limits if limits is not None else lab_limits(ds)
    snap = ds.isel(snapshot=index)
    ix, iy = float(snap["snapshot_intruder_x"]), float(snap["snapshot_intruder_y"])
    # a window centred on the intruder that holds the whole lab window, then the lab limits
    half_w = max(ix - x0, x1 - ix)
    half_h = max(iy - y0, y1 - iy)
    draw_snapshot(fig, ax, ds, index, (2.0 * half_w, 2.0 * half_h), color_by)
    ax.set_xlim(100.0 * x0, 100.0 * x1)
    ax.set_ylim(100.0 * y0, 100.0 * y1)
    return fig


def render_frame(fig: Figure) -> np.ndarray:
    """The figure's pixels as an (height, width, 3) uint8 RGB array."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def write_movie(
    result: xr.Dataset | str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    color_by: str = "force",
    fps: float = 10.0,
    frame: Camera = "lab",
    window: tuple[float, float] | None = None,
) -> Path:
    """Write a movie of every stored snapshot of ``result`` (a dataset or a result file) to
    ``out`` (``.mp4`` or ``.gif``), one frame per snapshot at ``fps`` frames per second."""
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in SUFFIXES:
        raise MovieError(f"output must end in .mp4 or .gif, got {out.name!r}")
    if not (np.isfinite(fps) and 0.1 <= fps <= 120.0):
        raise MovieError(f"fps must be in [0.1, 120] frames per second, got {fps}")
    if window is not None and not all(np.isfinite(w) and w > 0 for w in window):
        raise MovieError(f"window must be (width, height) > 0 in m, got {window}")
    ds = result if isinstance(result, xr.Dataset) else read_result(result)
    count = _snapshot_count(ds)
    if count == 0:
        raise MovieError("the result holds no snapshots (measure.snapshots = 0)")
    limits = lab_limits(ds) if frame == "lab" else None
    frames = (
        render_frame(
            frame_figure(ds, k, color_by=color_by, frame=frame, window=window, limits=limits)
        )
        for k in range(count)
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    import imageio.v2 as imageio  # here: only movies need imageio and its ffmpeg

    if suffix == ".mp4":
        writer = imageio.get_writer(
            out, format="FFMPEG", mode="I", fps=fps, codec="libx264", pixelformat="yuv420p",
            macro_block_size=16, ffmpeg_log_level="error",
        )  # fmt: skip
        with writer:
            for image in frames:
                writer.append_data(image)
    else:
        import imageio.v3 as iio

        with iio.imopen(out, "w", plugin="pillow") as gif:
            for image in frames:
                gif.write(image, duration=1000.0 / fps, loop=0)  # type: ignore[call-arg]  # pillow's
    return out
