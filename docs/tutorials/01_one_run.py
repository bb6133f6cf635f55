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
# # One run and its profiles
#
# A circle (2.54 cm, the paper's intruder) dragged at 1 m/s, 2 cm below the free surface of
# a small bed: 1,500 grains in a 20 cm wide box, 8 cm of travel. The paper's bed is 31,276
# grains in a 1 m box and 270 grain diameters of travel; everything below works the same
# there, only slower. The settled bed is cached (`$GRAINDRAG_CACHE`, default
# `~/.cache/graindrag/beds`), so running this again skips the settling.

# %%
# %matplotlib inline
import tempfile
from pathlib import Path

import numpy as np

import graindrag
from graindrag.plotting import plot_fields, plot_profiles, plot_snapshot, plot_time_series

work = Path(tempfile.mkdtemp(prefix="graindrag-tutorial-"))
result = graindrag.run(
    shape="circle",
    speed="1 m/s",
    depth="2 cm",
    grains=1500,
    width="20 cm",
    travel="8 cm",
    seed=0,
    threads=1,
    out=work / "run.nc",
)
print(result.path)

# %% [markdown]
# `result.summary` is the table `graindrag run` prints (and `--json` writes), in SI units:
# time averages over the samples after the transient, each with its block-averaged standard
# error.

# %%
s = result.summary
for key in ("drag_mean", "lift_mean", "lift_top_mean", "lift_bottom_mean", "contacts_mean"):
    print(f"{key:18s} {s[key]:+.4f} ± {s[key.replace('_mean', '_sem')]:.4f}")
print(
    f"depth measured {100 * s['depth_measured']:.2f} cm, Froude {s['froude']:.2f}, "
    f"{s['steps']} steps of {s['dt'] * 1e6:.2f} µs, {s['grains']} grains"
)

# %% [markdown]
# The drag and lift series: each sample is the mean force over 1 mm of travel (every step
# counts). The shaded start is the transient excluded from the averages.

# %%
plot_time_series(result.dataset)

# %% [markdown]
# The force profiles on the surface: `profile_drag(time, phi)` is the drag carried by the
# contacts whose contact point lies in each angular bin, phi = 0 at the leading point,
# counter-clockwise (so phi > 0 is the top half). Averaged over the samples used for the
# time averages:

# %%
ds = result.dataset
used = ds["in_average"] == 1
profile = ds["profile_drag"].where(used).mean("time")
front = profile.sel(phi=slice(-np.pi / 2, np.pi / 2)).sum().item()
print(f"drag carried by the front half: {front:.3f} N of {profile.sum().item():.3f} N")
plot_profiles(ds)

# %% [markdown]
# The last stored snapshot (grains coloured by their contact force) beside the same
# profiles, and the time-averaged density and velocity fields around the intruder:

# %%
plot_snapshot(ds)

# %%
plot_fields(ds)

# %% [markdown]
# The profiles add up to the totals: summed over phi, the profile of a sample is that
# sample's drag (every contact falls in exactly one bin).

# %%
total = ds["profile_drag"].sum("phi")
print("largest |sum over phi - drag|:", float(np.abs(total - ds["drag"]).max()), "N")
assert np.allclose(total, ds["drag"], rtol=1e-9, atol=1e-12)
