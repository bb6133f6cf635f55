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
# # A small sweep: its fits and figures
#
# A study is a grid of runs, `shapes x speeds x depths x seeds`, executed on Dask (here a
# `LocalCluster` of two single-threaded workers), one result file per run. The grid below
# is tiny: one circle, four speeds, one depth, two seeds (bed seeds, i.e. independent beds),
# 700 grains in a 10 cm box and 3 cm of travel, so that it runs in a minute. `graindrag
# sweep --preset paper-speed` is the same thing at the paper's size.

# %%
# %matplotlib inline
import os
import tempfile
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from graindrag.study.analysis import average, combine, fit_drag_speed
from graindrag.study.figures import draw_all
from graindrag.study.spec import StudySpec
from graindrag.study.sweep import sweep

work = Path(tempfile.mkdtemp(prefix="graindrag-tutorial-"))
spec = StudySpec(
    name="tiny-speed",
    shapes=["circle"],
    speeds=["0.5 m/s", "1 m/s", "1.5 m/s", "2 m/s"],
    depths=["2 cm"],
    seeds=[0, 1],
    params={"grains": 700, "width": "10 cm", "travel": "3 cm"},
)
print(len(spec.points()), "runs:", [p.speed for p in spec.points()][:4], "m/s ...")

# %% [markdown]
# `sweep` settles each bed once (one settling task per seed, the runs of that seed depend
# on it), writes every finished run at once, and skips what is already complete when it is
# started again. `cache` shares the settled beds with the other tutorials.

# %%
summary = sweep(spec, work / "study", workers=2, cache=os.environ.get("GRAINDRAG_CACHE"))
print(summary.as_json())
again = sweep(spec, work / "study", workers=2, cache=os.environ.get("GRAINDRAG_CACHE"))
print("second call:", again.runs_skipped, "of", again.runs_total, "skipped")
assert summary.runs_done_now == 8 and again.runs_skipped == 8

# %% [markdown]
# `combine` puts every run on the grid `(shape, speed, depth, seed)`; `average` takes the
# mean over seeds with an error bar `X_err`, the larger of the seed scatter and the runs'
# own time-averaging errors.

# %%
ds = combine(work / "study")
avg = average(ds)
print(ds["drag_mean"].sel(shape="circle", depth=0.02).to_pandas())
print(avg[["drag", "drag_err"]].sel(shape="circle", depth=0.02).to_dataframe())

# %% [markdown]
# The paper fits the drag as `R = a + b V^2` (Eq. 4). `fit_drag_speed` does a weighted
# least-squares fit per shape and depth, with parameter errors and the reduced chi-square.

# %%
fit = fit_drag_speed(avg).sel(shape="circle", depth=0.02)
a, b = float(fit["a"]), float(fit["b"])
print(
    f"a = {a:.4f} ± {float(fit['a_err']):.4f} N, b = {b:.4f} ± {float(fit['b_err']):.4f} "
    f"N s²/m², chi2_red = {float(fit['chi2_red']):.2f}"
)

fig = Figure(figsize=(5, 3.5), layout="constrained")
ax = fig.subplots()
v = avg["speed"].values
sel = avg.sel(shape="circle", depth=0.02)
ax.errorbar(v, sel["drag"], sel["drag_err"], fmt="o", label="mean over 2 seeds")
vv = np.linspace(0, v.max(), 100)
ax.plot(vv, a + b * vv**2, label=r"$a + b V^2$")
ax.set_xlabel("V (m/s)")
ax.set_ylabel("drag (N)")
ax.legend()
fig  # noqa: B018 - the notebook shows it

# %% [markdown]
# `draw_all` draws every figure of the paper that the study's data support (`graindrag
# figures` does the same from the command line) and says why it skips the others.

# %%
results = draw_all(work / "study", keep=True)
for r in results:
    print(r.name, "drawn" if r.figure is not None else f"skipped: {r.skipped}")
drawn = {r.name: r.figure for r in results if r.figure is not None}
assert "fig03" in drawn, "one shape at one depth is enough for the drag-speed figure"
drawn["fig03"]  # noqa: B018 - the notebook shows it
