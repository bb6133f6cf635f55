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
# # A custom intruder outline
#
# Besides the paper's circle and half circles, an intruder can be any simple polygon
# (`shape="polygon"` with `intruder.vertices`, in m about the reference point) or an ellipse
# tilted by an angle of attack. Outlines are exact (segments, arcs, ellipses), so a contact
# sees the true surface, not a chain of disks. Options without a top-level name go in as
# dotted `section.name` keys.

# %%
# %matplotlib inline
import math
import tempfile
from pathlib import Path

from matplotlib.figure import Figure

import graindrag
from graindrag.plotting import outline_patch, plot_snapshot

work = Path(tempfile.mkdtemp(prefix="graindrag-tutorial-"))
half = 0.0127  # m: the outlines below fit in the paper's 2.54 cm intruder
wedge = [(half, 0.0), (-half, half), (-half, -half)]  # a triangle pointing along +x
common = dict(
    speed="1 m/s",
    depth="2 cm",
    grains=900,
    width="12 cm",
    travel="4 cm",
    seed=0,
    threads=1,
)
runs = {
    "wedge, tip first": dict(shape="polygon", **{"intruder.vertices": wedge}),
    "wedge, base first": dict(
        shape="polygon", **{"intruder.vertices": [(-x, y) for x, y in wedge]}
    ),
    "ellipse, +20°": dict(
        shape="ellipse",
        **{
            "intruder.semi_major": half,
            "intruder.semi_minor": half / 2,
            "intruder.angle_of_attack": math.radians(20),
        },
    ),
    "ellipse, -20°": dict(
        shape="ellipse",
        **{
            "intruder.semi_major": half,
            "intruder.semi_minor": half / 2,
            "intruder.angle_of_attack": math.radians(-20),
        },
    ),
}
results = {
    name: graindrag.run(out=work / f"run{k}.nc", **common, **extra)
    for k, (name, extra) in enumerate(runs.items())
}
for name, r in results.items():
    s = r.summary
    print(
        f"{name:18s} drag {s['drag_mean']:.3f} ± {s['drag_sem']:.3f} N, "
        f"lift {s['lift_mean']:+.3f} ± {s['lift_sem']:.3f} N"
    )

# %% [markdown]
# The outlines as stored in each result file (`intruder_outline_x/y`, about the reference
# point), drawn with the same helper the snapshots use:

# %%
fig = Figure(figsize=(8, 2.4), layout="constrained")
for ax, (name, r) in zip(fig.subplots(1, len(results)), results.items(), strict=True):
    ax.add_patch(outline_patch(r.dataset, 0.0, 0.0, facecolor="0.6", edgecolor="k"))
    ax.set_xlim(-1.5, 1.5)
    ax.set_ylim(-1.5, 1.5)
    ax.set_aspect("equal")
    ax.set_title(name, fontsize="small")
    ax.annotate("", xy=(1.4, -1.3), xytext=(0.6, -1.3), arrowprops={"arrowstyle": "->"})
fig  # noqa: B018 - the notebook shows it

# %% [markdown]
# A polygon's faces are its edges (`edge0`, `edge1`, ...) in counter-clockwise order from
# the first vertex, so the force on each flank is in `face_drag` / `face_lift`. For the
# tip-first wedge `edge0` is the upper flank (tip to upper corner), `edge1` the flat back
# and `edge2` the lower flank; the faces add up to the total:

# %%
ds = results["wedge, tip first"].dataset
used = ds["in_average"] == 1
faces = ds[["face_drag", "face_lift"]].where(used).mean("time")
print(faces.to_dataframe())
total = ds["lift"].where(used).mean("time")
assert abs(float(faces["face_lift"].sum("face") - total)) < 1e-12

# %% [markdown]
# The tilted ellipse at the end of its travel:

# %%
plot_snapshot(results["ellipse, +20°"].dataset)

# %% [markdown]
# The same outlines run from the command line with `--shape polygon --set
# 'intruder.vertices=...'` or a TOML file (`[intruder] vertices = [[0.0127, 0], ...]`), and in
# studies through the shared `params` (`"intruder.vertices": [...]`).
