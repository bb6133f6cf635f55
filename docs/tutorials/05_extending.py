# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Extending: a new shape and a new motion mode
#
# Shapes and motion modes are registries: one table each, `graindrag.shapes` and
# `graindrag.motion.MODES`. The config's `intruder.shape` and `drag.motion`, the dispatch
# to the outline and to the kernel's motion parameters, the CLI help and the tables below all
# read them. The registries as they stand:

# %%
from IPython.display import Markdown

from graindrag.motion import mode_table
from graindrag.shapes import shape_table

Markdown(shape_table() + "\n\n" + mode_table())

# %% [markdown]
# ## A shape: the rounded square
#
# A shape is one function of named parameters that returns an `Outline`, registered with
# `register_shape`. Its parameter names are `intruder.*` options, passed straight from the
# config (give `from_config=` to map them otherwise, `check=` to refuse a config the shape
# cannot build). The outline is built of exact pieces, `segment` and `arc`, chained
# counter-clockwise; the reference point (the origin) is the centre of mass when the body is
# free to turn. The cell below is all a module `rounded_square.py` needs to hold:

# %%
import math

from graindrag.intruder import Outline, arc, segment
from graindrag.shapes import register_shape


@register_shape(
    "rounded_square",
    "square of side d, corners rounded to radius d/8, turned by angle_of_attack",
)
def rounded_square(diameter: float, angle_of_attack: float = 0.0) -> Outline:
    """Side k (k = 0..3) faces the direction angle_of_attack + k pi/2; face 4: the corners."""
    half, r = 0.5 * diameter, 0.125 * diameter
    c = half - r  # corner centres sit at (+-c, +-c)
    pieces = []
    for k in range(4):
        t = angle_of_attack + 0.5 * math.pi * k
        u = (math.cos(t), math.sin(t))  # outward normal of side k
        v = (-u[1], u[0])  # its counter-clockwise tangent
        start = (half * u[0] - c * v[0], half * u[1] - c * v[1])
        end = (half * u[0] + c * v[0], half * u[1] + c * v[1])
        pieces.append(segment(start, end, face=k))
        corner = (c * (u[0] + v[0]), c * (u[1] + v[1]))
        pieces.append(arc(corner, r, t, 0.5 * math.pi, face=4))
    faces = ("front", "top", "back", "bottom", "corners")
    return Outline.from_pieces(pieces, faces, name="rounded_square")


# %% [markdown]
# ## A motion mode: sinking
#
# A mode is one builder registered with `register_mode`: it names one of the kernel's mode
# codes, the dofs it locks by default and a description, and turns the `drag` options into
# the mode's `Motion` (the generic part, mass, inertia, gravity and locks, comes in as `base`)
# and the intruder's initial velocity. Every mode is a parameter set of one force law, a
# constant load plus a spring whose far end moves at a constant velocity, so a mode built of
# these needs no kernel change. This one releases the intruder at rest and lets it move
# vertically only, under its weight, the vertical part of `drag.force` and the grains. It too
# is a whole module:

# %%
from dataclasses import replace

from graindrag.kernels.motion import MODE_FORCE
from graindrag.motion import register_mode


@register_mode(
    "sink",
    MODE_FORCE,
    ("x", "rotation"),
    "released at rest; moves vertically only, under its weight, drag.force and the grains",
)
def sink(cfg, base):
    return replace(base, force=(0.0, float(cfg.drag.force[1]))), (0.0, 0.0)


# %% [markdown]
# Both are now names like the built-in ones, in every place that reads the registries:

# %%
from pydantic import ValidationError

from graindrag.config import SHAPES, RunConfig, validation_message
from graindrag.motion import mode_names_text

print(SHAPES)
print(mode_names_text())
cfg = RunConfig.model_validate(
    {"intruder": {"shape": "rounded_square"}, "drag": {"motion": "sink"}}
)
print(cfg.intruder.shape, cfg.drag.motion, "accepted")
try:
    RunConfig.model_validate({"intruder": {"shape": "rounded_triangle"}})
except ValidationError as exc:
    print(validation_message(exc))

# %% [markdown]
# ## A tiny run with both
#
# The rounded square, pushed down with 0.2 N on top of its weight, starts 1.5 cm below the
# surface of a 400-grain bed, about 6 cm deep, and sinks for 40 ms. In a responding mode `drag.speed` is the
# expected speed, which sets the time step and the sampling; `drag.duration` is the run time.
# Then the same square is dragged at 1 m/s for comparison, in the built-in velocity mode.

# %%
# %matplotlib inline
import tempfile
from pathlib import Path

import graindrag
from graindrag.plotting import plot_snapshot

work = Path(tempfile.mkdtemp(prefix="graindrag-tutorial-"))
common = dict(
    shape="rounded_square",
    depth="1.5 cm",
    grains=400,
    width="8 cm",
    travel="2 cm",
    seed=0,
    threads=1,
)
sunk = graindrag.run(
    motion="sink",
    speed="0.2 m/s",
    out=work / "sink.nc",
    **common,
    **{"drag.force": "0 N, -0.2 N", "drag.duration": "40 ms"},
)
dragged = graindrag.run(motion="velocity", speed="1 m/s", out=work / "drag.nc", **common)

ds = sunk.dataset
y, t = ds["y_intruder"].values, 1000 * ds["time"].values
print(f"sink: {100 * (y[0] - y[-1]):.2f} cm down from t = {t[0]:.0f} ms to {t[-1]:.0f} ms")
print(f"      x stays at {100 * float(ds['x_intruder'][0]):.2f} cm (locked)")
s = dragged.summary
print(f"drag: {s['drag_mean']:.3f} ± {s['drag_sem']:.3f} N, lift {s['lift_mean']:+.3f} N")

# %% [markdown]
# The result files are like any other: the outline and its faces are stored, the force on
# each face of the dragged square is in `face_drag`, and the summary names the mode.

# %%
faces = dragged.dataset["face_drag"].where(dragged.dataset["in_average"] == 1).mean("time")
print(faces.to_series().round(4))
print(sunk.summary["motion"], sunk.summary["shape"])

# %%
plot_snapshot(sunk.dataset)

# %% [markdown]
# Outside a notebook, put each entry in a module and import it before the config is built,
# for instance at the top of a script; an installed package names that module as an entry
# point of the group `graindrag.extensions`, and the command line and every process then
# find its entries by themselves ([Extending](../../extending/)). A name that is not
# registered is refused with the list of those that are.
