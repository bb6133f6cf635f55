"""Alpha maps like Li et al.'s Fig. 2: DEM table, fitted series and zeta x generic."""

from __future__ import annotations

import math

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from .model import GENERIC, alpha_xy, coefficient_vector


def alpha_maps(cal: xr.Dataset) -> Figure:
    """3 x 2 panels: rows DEM / fit / zeta generic; columns alpha_x, alpha_y (graindrag frame)."""
    beta = cal["beta"].values
    gamma = cal["gamma"].values
    b, g = np.meshgrid(beta, gamma, indexing="ij")
    dem = np.stack([cal["alpha_x"].values, cal["alpha_y"].values], axis=-1)
    coef = cal["coef"].values
    fit = alpha_xy(coef, b, g) if np.all(np.isfinite(coef)) else np.full(dem.shape, np.nan)
    zeta = float(cal["zeta"])
    gen = alpha_xy(coefficient_vector({k: zeta * v for k, v in GENERIC.items()}), b, g)
    fig = Figure(figsize=(8.0, 9.0), layout="constrained")
    axes = fig.subplots(3, 2, sharex=True, sharey=True)
    lim = float(np.nanmax(np.abs(dem))) if np.any(np.isfinite(dem)) else 1.0
    rows = (
        ("DEM", dem),
        ("fit (9+9 terms)", fit),
        (f"generic x zeta = {zeta:.3g} N/m$^2$", gen),
    )
    for i, (title, data) in enumerate(rows):
        for j, comp in enumerate(("$\\alpha_x$", "$\\alpha_y$")):
            ax = axes[i, j]
            im = ax.pcolormesh(
                np.degrees(gamma), np.degrees(beta), data[..., j], cmap="RdBu_r",
                vmin=-lim, vmax=lim, shading="nearest",
            )  # fmt: skip
            ax.set_title(f"{comp}: {title}", fontsize=9)
            if i == 2:
                ax.set_xlabel("direction $\\gamma$ (deg, CCW from +x)")
            if j == 0:
                ax.set_ylabel("tilt $\\beta$ (deg)")
    fig.colorbar(im, ax=axes, shrink=0.6, label="N/m$^2$ (force per length per depth)")
    corr = float(cal["correlation"])
    fig.suptitle(
        f"RFT stresses from plate drags (correlation with generic: {corr:.2f})"
        if math.isfinite(corr)
        else "RFT stresses from plate drags"
    )
    return fig


def profile_figure(res: xr.Dataset, speed_max: float = 0.5) -> Figure:
    """Angular profiles R(phi), L(phi): DEM (points) against RFT (lines), one panel per
    validation shape at the quasi-static speed and its deepest depth."""
    labels = list(dict.fromkeys(res["label"].values.astype(str)))
    ncol = 4
    nrow = max(1, math.ceil(len(labels) / ncol))
    fig = Figure(figsize=(3.0 * ncol, 2.6 * nrow), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrow, ncol, sharex=True, squeeze=False)).ravel()
    phi = np.degrees(res["phi"].values)
    for ax, lab in zip(axes, labels, strict=False):
        idx = np.where((res["label"].values.astype(str) == lab) & (res["speed"].values < speed_max))
        if idx[0].size == 0:
            continue
        i = int(idx[0][np.argmax(res["depth"].values[idx])])
        for q, color in (("drag", "C0"), ("lift", "C3")):
            ax.plot(phi, res[f"dem_profile_{q}"].values[i], "o", ms=2.5, color=color,
                    label=f"DEM {q}")  # fmt: skip
            ax.plot(phi, res[f"rft_profile_{q}"].values[i], "-", color=color, label=f"RFT {q}")
        ax.set_title(f"{lab}, D = {100 * float(res['depth'][i]):.1f} cm", fontsize=9)
        ax.axhline(0.0, color="0.7", lw=0.5)
    for ax in axes[len(labels) :]:
        ax.set_visible(False)
    axes[0].legend(fontsize=7)
    for ax in axes[-ncol:]:
        ax.set_xlabel("phi (deg, 0 = leading point)")
    fig.supylabel("force per 10-deg bin (N)")
    return fig
