"""The speed design's numbers, from the committed record: every curve, fit and onset.

    python docs/reproduction/speed_numbers.py [RECORD_DIR]   # default: paper-speed-full

The wider set of numbers that the speed claims of ``claims.toml`` (written by ``claims.py``)
rest on, printed for reading and for rewriting a verdict when the record grows by a seed.

The speed design's companion of ``depth_numbers.py`` (same conventions: weighted fits of
:mod:`graindrag.study.analysis` with sigma = ``X_err``, extrema as parabola vertices, sign
changes at 2 error bars, "SE" = |value| / ``X_err``): the curves along speed of every series,
the drag laws over the speed ranges the text names, the drag against depth and its curvature,
the shape ratios, the lift features, the leading-side share of the contacts, the trail onsets,
the cost per seed, the seed check, and the last seed against the mean of the others.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from graindrag.study import analysis as an

SHAPES = ("circle", "half_circle", "inverted_half_circle")
SERIES = (
    "drag",
    "lift",
    "lift_top",
    "lift_bottom",
    "contacts",
    "contacts_top",
    "contacts_bottom",
    "wake_density",
)
#: The speed ranges of the drag laws (m/s): all, 41-309, 103-309 and 164.8-309 cm/s (where
#: the trail is open at every depth); and the slow line's 10.3-41.2 cm/s.
RANGES = {
    "all": (0.0, 9.0),
    "41-309": (0.41, 9.0),
    "103-309": (1.03, 9.0),
    "164.8-309": (1.64, 9.0),
}
SLOW = (0.0, 0.42)


def speeds_in(avg: xr.Dataset, lo: float, hi: float) -> xr.Dataset:
    v = avg["speed"]
    return avg.sel(speed=v[(v >= lo - 1e-9) & (v <= hi + 1e-9)])


def span(da: xr.DataArray, digits: int = 2) -> str:
    return f"{float(da.min()):.{digits}f}-{float(da.max()):.{digits}f}"


def per_cell(fit: xr.Dataset, name: str, digits: int = 2) -> str:
    """``name`` (+- error) per shape and depth of a fit along speed."""
    out = []
    for shape in fit["shape"].values:
        cells = [
            f"{float(fit[name].sel(shape=shape, depth=d)):.{digits}f} +- "
            f"{float(fit[f'{name}_err'].sel(shape=shape, depth=d)):.{digits}f}"
            for d in fit["depth"].values
        ]
        out.append(f"{shape} " + " / ".join(cells))
    return "; ".join(out)


def where(da: xr.DataArray, value: float) -> str:
    """The (shape, speed, depth) cell at which ``da`` takes ``value``."""
    cell = da.where(da == value, drop=True)
    return (
        f"{cell['shape'].values[0]} {float(cell['speed'][0]) * 100:g} cm/s "
        f"{float(cell['depth'][0]) * 100:g} cm"
    )


def last_seed_gap(last: xr.Dataset, rest: xr.Dataset, var: str) -> str:
    """How one seed's runs differ from the mean of the others, over the cells it has: the
    largest gap (N; relative, with the rms relative gap, where ``var`` keeps one sign, as the
    drag does, not the lift), and the gap in combined errors
    (``hypot`` of the two ``X_err``: the seed's own time error, the others' error bar), with
    the count beyond 2 against the 4.55% a normal scatter puts there and the mean squared
    gap in those units (about 1 for honest errors)."""
    gap = last[var] - rest[var]
    ok = gap.notnull()
    if not bool(ok.any()):
        return "no cell in common"
    size = np.abs(gap).where(ok)
    rel = (gap / np.abs(rest[var])).where(ok)
    z = np.abs(gap / np.hypot(last[f"{var}_err"], rest[f"{var}_err"])).where(ok)
    cells = int(ok.sum())
    text = f"{cells} cells; at most {float(size.max()):.3f} N ({where(size, float(size.max()))})"
    if not bool((rest[var].where(ok) <= 0).any()):
        worst = float(np.abs(rel).max())
        text += (
            f", relative at most {worst:.1%} ({where(np.abs(rel), worst)}), "
            f"rms {float(np.sqrt((rel**2).mean())):.1%}"
        )
    return text + (
        f"; at most {float(z.max()):.1f} combined errors ({where(z, float(z.max()))}), "
        f"{int((z > 2).sum())} cells beyond 2 ({0.0455 * cells:.1f} expected), "
        f"mean squared {float((z**2).mean()):.2f}"
    )


def main(record: Path) -> None:
    ds, avg = an.load_study(record)
    seeds = [int(s) for s in ds["seed"].values if ds["drag_mean"].sel(seed=s).count() > 0]
    speeds_cm = avg["speed"].values * 100
    print(f"{record}: {int(ds['drag_mean'].count())} runs, seeds {seeds}")
    print(f"cells by seeds present: {np.unique(avg['n_seeds'].values, return_counts=True)}")
    print("speeds (cm/s): " + ", ".join(f"{v:g}" for v in speeds_cm))

    print("\n[curves along speed] value (SE where an error exists), per shape and depth")
    for var in SERIES:
        err = f"{var}_err" if f"{var}_err" in avg else f"{var}_sem"
        for shape in SHAPES:
            for d in avg["depth"].values:
                cell = avg.sel(shape=shape, depth=d)
                y, e = cell[var].values, cell[err].values
                text = ", ".join(
                    f"{x:.3f}" if not np.isfinite(s) or s == 0 else f"{x:.3f} ({abs(x) / s:.1f})"
                    for x, s in zip(y, e, strict=True)
                )
                print(f"  {var} {shape} {d * 100:g} cm: {text}")

    print("\n[drag laws] a + b V^2 and a + b V^n over speed ranges; a + k V at 10.3-41.2 cm/s")
    for label, (lo, hi) in RANGES.items():
        sub = speeds_in(avg, lo, hi)
        quad, power = an.fit_drag_speed(sub), an.fit_drag_power(sub)
        print(f"  {label} cm/s ({sub.sizes['speed']} speeds):")
        print(f"    a + b V^2 chi2/dof {span(quad['chi2_red'], 1)}")
        print(f"    n: {per_cell(power, 'n')}; chi2/dof {span(power['chi2_red'], 1)}")
    slow = an.fit_along(speeds_in(avg, *SLOW), "drag", "speed", an.LINEAR)
    print(f"  a + k V at 10.3-41.2: a (N) {per_cell(slow, 'c', 3)}")
    print(f"    chi2/dof {span(slow['chi2_red'], 1)}")

    print("\n[drag linear in D] c + e D per shape and speed: e (N/m), chi2/dof")
    fit = an.fit_drag_depth(avg)
    for shape in SHAPES:
        f = fit.sel(shape=shape)
        print(
            f"  {shape}: "
            + ", ".join(
                f"{v:g}: {float(e):.1f} ({float(c):.1f})"
                for v, e, c in zip(speeds_cm, f["e"].values, f["chi2_red"].values, strict=True)
            )
        )

    print("\n[drag against depth: curvature] drag at 7.5 cm minus the chord through 3.75 and 15 cm")
    drag = avg["drag"]
    chord = drag.sel(depth=0.0375) + (drag.sel(depth=0.15) - drag.sel(depth=0.0375)) / 3
    bend = drag.sel(depth=0.075) - chord
    for shape in SHAPES:
        b = bend.sel(shape=shape)
        share = (b / drag.sel(shape=shape, depth=0.075)).values
        print(
            f"  {shape} (mN, share of the drag): "
            + ", ".join(
                f"{v:g}: {x * 1e3:+.0f} ({s:+.0%})"
                for v, x, s in zip(speeds_cm, b.values, share, strict=True)
                if np.isfinite(x)
            )
        )

    print("\n[shape order and ratios]")
    circle, half, inv = (drag.sel(shape=s) for s in SHAPES)
    order = (circle > inv) & (inv > half)
    print(f"  circle > inverted > half at {int(order.sum())} of {order.size} points")
    print(f"  circle/half {span(circle / half)}")
    for d in avg["depth"].values:
        r = (inv / half).sel(depth=d).values
        print(
            f"  inverted/half {d * 100:g} cm: " + ", ".join(f"{x:.2f}" for x in r) + " (by speed)"
        )

    print("\n[lift features along speed] extrema (vertex), first sign change at 2 errors")
    feats = an.curve_features(avg, "lift", "speed")
    for shape in SHAPES:
        for d in avg["depth"].values:
            f = feats.sel(shape=shape, depth=d)
            print(
                f"  {shape} {d * 100:g} cm: max {float(f['max_value']):+.3f} N at "
                f"{float(f['max_at']) * 100:.0f} cm/s, min {float(f['min_value']):+.3f} at "
                f"{float(f['min_at']) * 100:.0f}, sign change {float(f['zero_at']) * 100:.0f} "
                f"cm/s ({float(f['zero_direction']):+.0f})"
            )
    lift = avg["lift"].sel(shape="circle")
    low_se = (lift / avg["lift_err"].sel(shape="circle")).min()
    print(
        f"  circle lift {span(lift, 3)} N, positive at {int((lift > 0).sum())} of "
        f"{int(lift.count())}, the smallest {float(low_se):.1f} SE"
    )

    print("\n[circle top and bottom lift: a + b V^2 chi2/dof, largest miss, residual signs]")
    for part, d, ranges in (
        ("lift_top", 0.0375, ((0.0, 9.0), (0.82, 9.0))),
        ("lift_bottom", 0.15, ((0.0, 9.0), (0.0, 0.83), (0.0, 0.42), (0.82, 9.0))),
    ):
        for lo, hi in ranges:
            sub = speeds_in(avg, lo, hi).sel(shape=["circle"], depth=[d])
            f = an.fit_lift_speed(sub, part.split("_")[1])
            v = sub["speed"].values
            a, b = float(f["a"].squeeze()), float(f["b"].squeeze())
            miss = sub[part].values.ravel() - (a + b * v**2)
            turns = int(np.count_nonzero(np.diff(np.sign(miss)) != 0))
            print(
                f"  {part} {d * 100:g} cm, {lo * 100:g}-{min(hi, 3.09) * 100:g} cm/s "
                f"({v.size} speeds): {float(f['chi2_red'].squeeze()):.1f}; misses by at most "
                f"{1000 * np.abs(miss).max():.1f} mN, residuals change sign {turns} times"
            )

    print("\n[lift profile] circle at 15 cm: largest L(phi) bin below / above (N)")
    prof = avg["profile_lift"].sel(shape="circle", depth=0.15)
    below, above = prof.where(avg["phi"] < 0), prof.where(avg["phi"] > 0)
    print(f"  below {span(below.max('phi'), 3)}, above {span(above.min('phi'), 3)}")
    lead = 1.0 - an.rear_contact_fraction(avg).sel(shape="circle")
    for d in avg["depth"].values:
        print(
            f"  leading-half contact share {d * 100:g} cm: "
            + ", ".join(
                f"{v:g}: {x:.3f}" for v, x in zip(speeds_cm, lead.sel(depth=d).values, strict=True)
            )
        )

    print("\n[contacts] fall from 10.3 cm/s to the minimum, rise from it to 309 cm/s")
    for shape in SHAPES:
        for d in avg["depth"].values:
            c = avg["contacts"].sel(shape=shape, depth=d)
            i = int(np.nanargmin(c.values))
            print(
                f"  {shape} {d * 100:g} cm: {float(c[0]):.2f} -> {float(c[i]):.2f} at "
                f"{speeds_cm[i]:g} cm/s ({float(c[0] / c[i]):.1f}x), then "
                f"{100 * (float(c[-1] / c[i]) - 1):+.0f}% to {speeds_cm[-1]:g}"
            )

    print("\n[trail onset] halfway speeds (cm/s) per depth, from the slowest speed and from 20.6")
    for label, sub in (("all", avg), ("from 20.6", speeds_in(avg, 0.2, 9.0))):
        onset = an.trail_onset(sub)
        print(f"  {label}: estimate {float(onset['v_estimate'].max()) * 100:.1f} cm/s")
        for shape in SHAPES:
            o = onset.sel(shape=shape)
            print(
                f"    {shape}: "
                + "; ".join(
                    f"{name[2:]} " + " / ".join(f"{x * 100:.0f}" for x in o[name].values)
                    for name in ("v_contacts", "v_rear_contacts", "v_wake_density")
                )
            )

    print("\n[cost per seed] from runs.csv")
    runs = pd.read_csv(record / "runs.csv")
    for seed, r in runs.groupby("seed"):
        per_speed = r.groupby("speed")["cpu_s"].agg(["min", "max"])
        print(
            f"  seed {seed}: {len(r)} runs, {r['cpu_s'].sum() / 3600:.2f} core-h, "
            f"{(r['grains'] * r['steps']).sum() / r['cpu_s'].sum():.3g} particle-steps/CPU s, "
            f"drag loop {r['drag_cpu_s'].sum() / r['cpu_s'].sum():.1%}; CPU s per run by speed: "
            + ", ".join(
                f"{v * 100:g}: {lo:.0f}-{hi:.0f}"
                for v, lo, hi in zip(
                    per_speed.index, per_speed["min"], per_speed["max"], strict=True
                )
            )
        )

    if len(seeds) > 1:
        print(f"\n[seed {seeds[-1]} against the mean of seeds {seeds[:-1]}] cell by cell")
        last = an.average(ds.sel(seed=[seeds[-1]]))
        rest = an.average(ds.sel(seed=seeds[:-1]))
        for var in ("drag", "lift"):
            print(f"  {var}: {last_seed_gap(last, rest, var)}")

        print("\n[seed check] graindrag report's seed_consistency table")
        print(an.seed_consistency_table(ds).to_string(index=False))
        check = an.seed_consistency(ds)
        for var in ("drag", "lift"):
            ratio = (check[f"{var}_chi2"] / check[f"{var}_dof"]).stack(
                cell=("shape", "speed", "depth")
            )
            tail = ratio[ratio > an.SEED_TAIL_CHI2_RED].sortby(lambda r: -r)
            cells = ", ".join(
                f"{s} {v * 100:g} cm/s {d * 100:g} cm ({float(r):.1f})"
                for (s, v, d), r in zip(tail["cell"].values, tail.values, strict=True)
            )
            print(f"  {var} cells with chi2/dof above {an.SEED_TAIL_CHI2_RED:g}: {cells or 'none'}")
        # the depth design's speeds (61.8, 164.8, 247.2 cm/s), for its seed check by depth
        sub = ds.sel(
            speed=[v for v in ds["speed"].values if round(v * 100, 1) in (61.8, 164.8, 247.2)]
        )
        table = an.seed_consistency_table(sub)
        print("  at 61.8, 164.8 and 247.2 cm/s only:")
        print(table[table["series"].isin(["drag", "lift"])].to_string(index=False))


if __name__ == "__main__":
    here = Path(__file__).resolve().parent
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else here / "paper-speed-full")
