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
# # Reading and combining results with xarray
#
# A result file is NetCDF4: `graindrag.io.read_result` returns an `xarray.Dataset` whose
# variables carry `units` and whose attributes hold the summary and the full configuration
# (`config.<section>.<name>`). Here four small runs (two speeds, two seeds) are made, read
# back and combined by hand, the way one would combine runs that no study made.

# %%
# %matplotlib inline
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr

import graindrag
from graindrag.io import list_results, read_result

work = Path(tempfile.mkdtemp(prefix="graindrag-tutorial-"))
for speed in ("0.5 m/s", "1.5 m/s"):
    for seed in (0, 1):
        graindrag.run(
            speed=speed,
            depth="2 cm",
            grains=700,
            width="10 cm",
            travel="3 cm",
            seed=seed,
            threads=1,
            out=work / f"V{speed.split()[0]}-s{seed}.nc",
        )
files = list_results(work)
print([f.name for f in files])

# %% [markdown]
# One file: variables, their units, and a few attributes.

# %%
ds = read_result(files[0])
print({name: ds[name].attrs.get("units") for name in ("drag", "profile_lift", "field_vx")})
print({k: ds.attrs[k] for k in ("speed", "seed", "drag_mean", "config.contact.mu_intruder")})
ds[["drag", "lift", "in_average"]].to_dataframe().head()

# %% [markdown]
# Time averages by hand: the samples with `in_average == 1` (after the transient). The
# stored `drag_mean` and `drag_sem` come from `measure.block_count` (10) contiguous blocks of
# equal length, the few samples left over at the end dropped; the plain mean over all used
# samples differs from it by a fraction of the error bar.

# %%
from graindrag.analysis.blocking import block_mean_sem  # noqa: E402

used = ds["in_average"] == 1
values = ds["drag"].values[used.values]
mean, sem = block_mean_sem(values, int(ds.attrs["config.measure.block_count"]))
print(
    f"blocks: {mean:.5f} ± {sem:.5f} N (stored {ds.attrs['drag_mean']:.5f} ± "
    f"{ds.attrs['drag_sem']:.5f}); plain mean of {values.size} samples {values.mean():.5f} N"
)
assert np.isclose(mean, ds.attrs["drag_mean"], rtol=1e-12)
assert abs(values.mean() - mean) < 2 * sem

# %% [markdown]
# Combining: keep the variables wanted, average over time, label each run with its speed
# and seed (from the attributes), then let xarray align them on a `(speed, seed)` grid.
# Snapshots are left out: their `grain` dimension differs between beds.


# %%
def reduced(path: Path) -> xr.Dataset:
    run = read_result(path)
    keep = run[["drag", "lift", "lift_top", "lift_bottom", "profile_drag", "profile_lift"]]
    mean = keep.where(run["in_average"] == 1).mean("time", keep_attrs=True)
    return mean.expand_dims(speed=[run.attrs["speed"]], seed=[int(run.attrs["seed"])])


grid = xr.combine_by_coords([reduced(f) for f in files], combine_attrs="drop")
print(grid["drag"].to_pandas())

# %% [markdown]
# Mean and scatter over seeds, the top/bottom split of the lift, and the lift profile at
# both speeds (drawn with xarray's own plotting):

# %%
over_seeds = grid.mean("seed")
print((grid["drag"].std("seed", ddof=1) / np.sqrt(grid.sizes["seed"])).to_pandas())
print(over_seeds[["lift", "lift_top", "lift_bottom"]].to_dataframe())
assert np.allclose(over_seeds["lift"], over_seeds["lift_top"] + over_seeds["lift_bottom"])

# %%
import matplotlib.pyplot as plt  # noqa: E402

over_seeds["profile_lift"].plot.line(x="phi", hue="speed")
plt.gca().set_title("mean lift per phi bin")
plt.show()

# %% [markdown]
# For runs that a study made, `graindrag.study.analysis.combine(study_dir)` builds the same
# kind of grid (shape, speed, depth, seed) with every summary scalar, the profiles and the
# fields; see the sweep tutorial.
