"""The depth design's numbers, from the committed record: every curve, fit and feature.

    python docs/reproduction/depth_numbers.py [RECORD_DIR]   # default: paper-depth-full

The wider set of numbers that the depth claims of ``claims.toml`` (written by ``claims.py``)
rest on, printed claim by claim (the claim's first words in brackets), for reading and for
rewriting a verdict when the record grows by a seed. It reads only the compact record
(runs.csv, averaged.nc) through graindrag's own analysis functions: the fits are
:func:`~graindrag.study.analysis.linear_fit` weighted by the error bars ``X_err``, the
extrema :func:`~graindrag.study.analysis.curve_extremum` (the vertex of the parabola through
the extreme point and its neighbours), the sign changes
:func:`~graindrag.study.analysis.sign_change` at 2 error bars. "SE" counts are |value| /
``X_err``; "seed s" values are the averages of that seed's runs alone.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import xarray as xr

from graindrag.study import analysis as an

SPEEDS = (0.618, 1.648, 2.472)
SHAPES = ("circle", "half_circle", "inverted_half_circle")


def curve(avg: xr.Dataset, var: str, shape: str, speed: float) -> tuple[np.ndarray, ...]:
    """Depths (cm), values and error bars of ``var`` along depth."""
    cell = avg.sel(shape=shape, speed=speed)
    err = f"{var}_err" if f"{var}_err" in cell else f"{var}_sem"
    return cell["depth"].values * 100, cell[var].values, cell[err].values


def line(d_cm: np.ndarray, y: np.ndarray, e: np.ndarray, lo: float, hi: float = 99.0) -> str:
    """Weighted line y = c + s D over lo <= D <= hi (cm): slope per cm and per m, chi^2/dof."""
    ok = (d_cm >= lo - 1e-6) & (d_cm <= hi + 1e-6) & np.isfinite(y)
    fit = an.linear_fit(an.LINEAR[1](d_cm[ok]), y[ok], e[ok], ("c", "e"))
    s, s_err = fit["e"]
    return (
        f"slope {s:+.4f} +- {s_err:.4f} per cm ({100 * s:+.2f} +- {100 * s_err:.2f} per m), "
        f"chi2/dof {fit.chi2_red:.1f} over {lo:g}-{min(hi, d_cm.max()):g} cm"
    )


def values(y: np.ndarray, e: np.ndarray, digits: int = 3) -> str:
    return ", ".join(f"{v:+.{digits}f} ({abs(v) / s:.1f})" for v, s in zip(y, e, strict=True))


def seed_average(ds: xr.Dataset, seed: int) -> xr.Dataset:
    return an.average(ds.sel(seed=[seed]))


def main(record: Path) -> None:
    ds, avg = an.load_study(record)
    seeds = [int(s) for s in ds["seed"].values if ds["drag_mean"].sel(seed=s).count() > 0]
    print(f"{record}: {int(ds['drag_mean'].count())} runs, seeds {seeds}")
    print(f"cells by seeds present: {np.unique(avg['n_seeds'].values, return_counts=True)}")
    per_seed = {s: seed_average(ds, s) for s in seeds}
    last, rest = seeds[-1], an.average(ds.sel(seed=seeds[:-1]))

    print("\n[drag linear in D] c + e D over all depths (N/m), first step vs slope beyond 7.5 cm")
    fits = an.fit_drag_depth(avg)
    for shape in SHAPES:
        slopes = []
        for v in SPEEDS:
            f = fits.sel(shape=shape, speed=v)
            d, y, e = curve(avg, "drag", shape, v)
            beyond = an.linear_fit(an.LINEAR[1](d[1:] / 100), y[1:], e[1:], ("c", "e"))["e"][0]
            first = (y[1] - y[0]) / ((d[1] - d[0]) / 100)
            slopes.append(float(f["e"]))
            print(
                f"  {shape:21s} {v * 100:6.1f} cm/s: e {float(f['e']):.2f} +- "
                f"{float(f['e_err']):.2f}, chi2/dof {float(f['chi2_red']):.1f}; "
                f"first step {100 * (first / beyond - 1):+.0f}% of the slope beyond"
            )
        print(f"  {shape}: e spread (max-min)/min {100 * (max(slopes) / min(slopes) - 1):.0f}%")

    print("\n[the circle has the largest drag] ratios to the half circle: median (range)")
    drag = avg["drag"]
    order = (drag.sel(shape="circle") > drag.sel(shape="inverted_half_circle")) & (
        drag.sel(shape="inverted_half_circle") > drag.sel(shape="half_circle")
    )
    print(f"  circle > inverted > half at {int(order.sum())} of {order.size} points")
    for other in ("circle", "inverted_half_circle"):
        r = drag.sel(shape=other) / drag.sel(shape="half_circle")
        parts = [f"{float(r.sel(speed=v).median()):.2f}" for v in SPEEDS]
        where = r.where(r == r.max(), drop=True)
        print(
            f"  {other}/half: medians {' / '.join(parts)}, range {float(r.min()):.2f}-"
            f"{float(r.max()):.2f} (max at {float(where['speed'][0]) * 100:.1f} cm/s, "
            f"{float(where['depth'][0]) * 100:.2f} cm)"
        )

    print("\n[lift curves] N, (SE) per depth 3.75 ... 37.5 cm; features; seeds alone")
    for shape in SHAPES:
        for v in SPEEDS:
            d, y, e = curve(avg, "lift", shape, v)
            lo, hi = an.curve_extremum(d, y, "min"), an.curve_extremum(d, y, "max")
            zero, direction = an.sign_change(d, y, e)
            print(f"  {shape} {v * 100:.1f} cm/s: {values(y, e)}")
            print(
                f"    min {lo[1]:+.3f} at {lo[0]:.1f} cm, max {hi[1]:+.3f} at {hi[0]:.1f} cm, "
                f"sign change {zero:.1f} cm ({direction:+.0f}); errors {e.min():.3f}-"
                f"{e.max():.3f} N"
            )
            for s, sa in per_seed.items():
                ds_, ys, es = curve(sa, "lift", shape, v)
                z, _ = an.sign_change(ds_, ys, es)
                m_lo = an.curve_extremum(ds_, ys, "min")[0]
                m_hi = an.curve_extremum(ds_, ys, "max")[0]
                print(
                    f"    seed {s}: min at {m_lo:.1f}, max at {m_hi:.1f}, sign change "
                    f"{z:.1f} cm; {', '.join(f'{x:+.3f}' for x in ys)}"
                )
            _, yl, el = curve(per_seed[last], "lift", shape, v)
            _, yr, er = curve(rest, "lift", shape, v)
            gap = np.abs(yl - yr)
            if np.isnan(gap).all():
                print(f"    seed {last}: no runs on this curve yet")
            else:
                j = int(np.nanargmax(gap))
                print(
                    f"    seed {last} against the mean of the others: at most {gap[j]:.3f} N "
                    f"({gap[j] / np.hypot(el[j], er[j]):.1f} combined errors) at {d[j]:g} cm"
                )
            i = int(np.nanargmax(y))
            print(f"    after the maximum ({d[i]:g} cm): {line(d, y, e, d[i])}")
            print(f"    from 11.25 cm: {line(d, y, e, 11.25)}")
            print(f"    from 15 cm: {line(d, y, e, 15)}; from 26.25 cm: {line(d, y, e, 26.25)}")
            print(f"    all depths: {line(d, y, e, 0)}; to 11.25 cm: {line(d, y, e, 0, 11.25)}")

    print("\n[flat-side lift] half circle bottom, inverted half circle top (N)")
    for shape, part in (("half_circle", "lift_bottom"), ("inverted_half_circle", "lift_top")):
        for v in SPEEDS:
            _, y, _ = curve(avg, part, shape, v)
            print(f"  {shape} {part} {v * 100:.1f}: {', '.join(f'{x:+.3f}' for x in y)}")

    print("\n[flow detachment] rear-half contact fraction; circle wake density")
    rear = an.rear_contact_fraction(avg)
    for shape in SHAPES:
        for v in SPEEDS:
            r = rear.sel(shape=shape, speed=v).values
            print(f"  rear {shape} {v * 100:.1f}: {', '.join(f'{x:.3f}' for x in r)}")
    for v in SPEEDS:
        w = avg["wake_density"].sel(shape="circle", speed=v).values
        print(f"  wake circle {v * 100:.1f}: {', '.join(f'{x:.2f}' for x in w)}")

    print("\n[circle: bottom and top lift, top contacts] lines in D")
    for var in ("lift_bottom", "lift_top", "contacts_top"):
        for v in SPEEDS:
            d, y, e = curve(avg, var, "circle", v)
            print(f"  {var} {v * 100:.1f}: all: {line(d, y, e, 0)}")
            print(f"     to 15: {line(d, y, e, 0, 15)}; beyond: {line(d, y, e, 18.75)}")

    print("\n[seed check] graindrag report's seed_consistency table")
    print(an.seed_consistency_table(ds).to_string(index=False))
    for label, shallow in (("3.75-15 cm", True), ("18.75-37.5 cm", False)):
        depths = ds["depth"].values
        sub = ds.sel(depth=depths[(depths <= 0.151) == shallow])
        table = an.seed_consistency_table(sub)
        print(f"  {label}:")
        print(table[table["series"].isin(["drag", "lift"])].to_string(index=False))
    check = an.seed_consistency(ds)
    chi2 = check["lift_chi2"].stack(cell=("shape", "speed", "depth")).dropna("cell")
    dof = check["lift_dof"].stack(cell=("shape", "speed", "depth")).sel(cell=chi2["cell"])
    ratio = chi2 / dof
    for c in ratio.sortby(ratio, ascending=False)[:6]:
        shape, v, d = c["cell"].item()
        print(f"  lift chi2/dof {float(c):.1f}: {shape} {v * 100:.1f} cm/s {d * 100:.2f} cm")
    shallow = chi2["depth"] <= 0.151
    c_sh, d_sh = chi2.where(shallow, drop=True), dof.where(shallow, drop=True)
    top = int(np.argmax(c_sh.values))
    shape, v, d = c_sh["cell"][top].item()
    share = float(c_sh[top] / c_sh.sum())
    without = float((c_sh.sum() - c_sh[top]) / (d_sh.sum() - d_sh[top])) ** 0.5
    runs = ds.sel(shape=shape, speed=v, depth=d)
    print(
        f"  the worst shallow cell ({shape} {v * 100:.1f} cm/s {d * 100:.2f} cm) holds "
        f"{100 * share:.0f}% of the shallow lift chi2; the shallow scatter ratio without it "
        f"{without:.2f}; its seeds: "
        + ", ".join(
            f"{float(m):.3f} +- {float(s):.3f}"
            for m, s in zip(runs["lift_mean"].values, runs["lift_sem"].values, strict=True)
            if np.isfinite(m)
        )
    )


if __name__ == "__main__":
    here = Path(__file__).resolve().parent
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else here / "paper-depth-full")
