"""The claim table of the reproduction, computed from the committed records.

    python docs/reproduction/claims.py            # write docs/reproduction/claims.toml
    python docs/reproduction/claims.py --check    # exit 1 if claims.toml is not the records'

Each claim of Potiguar & Ding (PRE 88, 012204, 2013) is one :class:`Claim`: its design
(``speed`` or ``depth``), the paper's figures, the claim in one sentence, the value the
paper's text gives (where it gives one), our numbers and a verdict. The numbers are computed
here from the compact records ``paper-speed-full/`` and ``paper-depth-full/`` (runs.csv,
averaged.nc) with the functions of :mod:`graindrag.study.analysis`: weighted fits with sigma
= ``X_err`` (the larger of the seed scatter and the runs' time errors), extrema as parabola
vertices (:func:`~graindrag.study.analysis.curve_extremum`), sign changes at 2 error bars
(:func:`~graindrag.study.analysis.sign_change`). Each number records how it is computed.
The verdicts and their reasons are judgements written here beside the numbers they rest on;
the tests (``tests/study/test_study_record.py``) recompute every number from the records and
compare it with claims.toml at the precision written there. The docs hook renders the file
into ``docs/reproduction.md``. ``speed_numbers.py`` and ``depth_numbers.py`` print the wider
set of numbers (every curve, every fit) that these rest on.
"""

from __future__ import annotations

import json
import math
import re
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from graindrag.study import analysis as an

HERE = Path(__file__).resolve().parent
OUT = HERE / "claims.toml"
RECORDS = {"speed": HERE / "paper-speed-full", "depth": HERE / "paper-depth-full"}
VERDICTS = ("reproduced", "partly", "not reproduced", "new")
SHAPES = ("circle", "half_circle", "inverted_half_circle")
ABBREV = {"circle": "c", "half_circle": "h", "inverted_half_circle": "i"}
#: Placeholders of a claim's ``ours`` text: ``{name}`` (the value) or ``{name±}`` (value ± err).
PLACEHOLDER = re.compile(r"\{([\w.]+)(±)?\}")


@dataclass
class Number:
    """One measured number: value (and error) as computed, written with ``digits`` decimals;
    ``how`` says how it is made."""

    name: str
    value: float
    digits: int
    unit: str
    how: str
    err: float | None = None

    def text(self, with_err: bool = False) -> str:
        out = fixed(self.value, self.digits)
        if with_err:
            if self.err is None:
                raise ValueError(f"{self.name} has no error")
            out += f" ± {fixed(self.err, self.digits)}"
        return out


def fixed(x: float, digits: int) -> str:
    """``x`` with ``digits`` decimals, without the sign of a zero ("-0.000")."""
    out = f"{x:.{digits}f}"
    return out.lstrip("-") if float(out) == 0 else out


@dataclass
class Claim:
    """One claim of the paper and what the record says of it."""

    id: str
    design: str
    figures: str
    claim: str
    paper: str
    ours: str  # template with {name} / {name±} placeholders
    verdict: str
    reason: str
    numbers: list[Number] = field(default_factory=list)

    def rendered(self, numbers: dict[str, Any] | None = None) -> str:
        """``ours`` with its placeholders filled from ``numbers`` (default: this claim's)."""
        table = numbers or {n.name: n for n in self.numbers}

        def fill(m: re.Match[str]) -> str:
            n = table[m.group(1)]
            if isinstance(n, dict):
                n = Number(n["name"], n["value"], n["digits"], n["unit"], n["how"], n.get("err"))
            return n.text(bool(m.group(2)))

        return PLACEHOLDER.sub(fill, self.ours)


# --------------------------------------------------------------------------- record access
class Record:
    """A committed record and the number-making helpers the claims use."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.ds, self.avg = an.load_study(path)
        self.numbers: list[Number] = []

    def take(self) -> list[Number]:
        out, self.numbers = self.numbers, []
        return out

    def add(
        self, name: str, value: float, digits: int, unit: str, how: str, err: float | None = None
    ) -> None:
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"{self.path.name}: {name} is not finite ({how})")
        e = None if err is None else float(err)
        self.numbers.append(Number(name, value, digits, unit, how, e))

    def cell(self, shape: str, speed: float | None = None, depth: float | None = None) -> Any:
        sel: dict[str, Any] = {"shape": shape}
        if speed is not None:
            sel["speed"] = speed
        if depth is not None:
            sel["depth"] = depth
        exact = {"shape": shape}
        near = {k: v for k, v in sel.items() if k != "shape"}
        return self.avg.sel(exact).sel(near, method="nearest") if near else self.avg.sel(exact)

    def value(
        self, name: str, var: str, shape: str, speed: float, depth: float, digits: int = 3
    ) -> None:
        """The five-seed mean of ``var`` in one cell, with its error bar ``X_err``."""
        c = self.cell(shape, speed, depth)
        err = next((f"{var}_{k}" for k in ("err", "sem") if f"{var}_{k}" in c), None)
        unit = "" if var.startswith(("contacts", "wake")) else "N"
        self.add(
            name,
            c[var],
            digits,
            unit,
            f"average(): {var}, {shape} at {speed * 100:g} cm/s and {depth * 100:g} cm",
            None if err is None else c[err],
        )

    def curve(self, var: str, shape: str, along: str, **fixed: float) -> tuple[np.ndarray, ...]:
        """Coordinate (cm or cm/s), values and error bars of ``var`` along ``along``."""
        c = self.cell(shape, **fixed)
        err = f"{var}_err" if f"{var}_err" in c else f"{var}_sem"
        return c[along].values * 100, c[var].values, c[err].values


def speeds_in(avg: xr.Dataset, lo: float, hi: float = 9.0) -> xr.Dataset:
    v = avg["speed"]
    return avg.sel(speed=v[(v >= lo - 1e-9) & (v <= hi + 1e-9)])


def line(x: np.ndarray, y: np.ndarray, e: np.ndarray, lo: float, hi: float = 1e9) -> an.Fit:
    """Weighted line ``c + e x`` over ``lo <= x <= hi`` (finite points)."""
    ok = (x >= lo - 1e-6) & (x <= hi + 1e-6) & np.isfinite(y)
    return an.linear_fit(an.LINEAR[1](x[ok]), y[ok], e[ok], ("c", "e"))


def depth_cm(d: float) -> str:
    return f"{d * 100:g}"


# --------------------------------------------------------------------------- speed design
def speed_claims(r: Record) -> Iterator[Claim]:
    """The claims of the paper's speed design (Figs. 3-5, 8-10, 13-20), from its record."""
    avg = r.avg
    depths = [float(d) for d in avg["depth"].values]

    # drag ~ V^2
    hi = speeds_in(avg, 1.03)
    power_hi, quad_hi = an.fit_drag_power(hi), an.fit_drag_speed(hi)
    power_mid = an.fit_drag_power(speeds_in(avg, 0.41))
    slow = an.fit_along(speeds_in(avg, 0.0, 0.42), "drag", "speed", an.LINEAR)
    for d in depths:
        f = power_hi.sel(shape="circle", depth=d)
        r.add(
            f"n_c{depth_cm(d)}",
            f["n"],
            2,
            "",
            f"fit_drag_power, 103-309 cm/s: n, circle, {d * 100:g} cm",
            f["n_err"],
        )
    r.add("n_hi_min", power_hi["n"].min(), 2, "", "fit_drag_power, 103-309 cm/s: n, min of all")
    r.add("n_hi_max", power_hi["n"].max(), 2, "", "fit_drag_power, 103-309 cm/s: n, max of all")
    r.add(
        "chi_hi_max",
        quad_hi["chi2_red"].max(),
        1,
        "",
        "fit_drag_speed, 103-309 cm/s: chi2/dof of a + b V^2, max of all",
    )
    r.add("n_mid_min", power_mid["n"].min(), 2, "", "fit_drag_power, 41-309 cm/s: n, min of all")
    r.add("n_mid_max", power_mid["n"].max(), 2, "", "fit_drag_power, 41-309 cm/s: n, max of all")
    a = slow.sel(shape="circle", depth=0.15)
    r.add(
        "a_slow_c15",
        a["c"],
        3,
        "N",
        "fit_along(drag, speed, LINEAR) at 10.3-41.2 cm/s: intercept, circle, 15 cm",
        a["c_err"],
    )
    yield Claim(
        "speed-drag-v2",
        "speed",
        "3, 4, 5",
        "The drag grows about quadratically with V at every depth and shape (D = 15 cm deviates "
        "at low speed).",
        "quadratic (exponent 2)",
        "103-309 cm/s: a + b V^n gives n = {n_c3.75±} / {n_c7.5±} / {n_c15±} (circle, 3.75 / "
        "7.5 / 15 cm), {n_hi_min}-{n_hi_max} over all shapes; a + b V^2 fits with chi²/dof ≤ "
        "{chi_hi_max}. 41-309 cm/s: n = {n_mid_min}-{n_mid_max}. Below 41 cm/s a line a + k V "
        "with a quasi-static a = {a_slow_c15±} N (circle, 15 cm)",
        "partly",
        "quadratic above ~100 cm/s, where the trail is open (exponent a little below 2 at "
        "3.75-7.5 cm, above it at 15 cm); slower growth at 40-100 cm/s at every depth, not only "
        "at 15 cm",
        r.take(),
    )

    # drag linear in D (three depths)
    drag = avg["drag"]
    chord = drag.sel(depth=0.0375) + (drag.sel(depth=0.15) - drag.sel(depth=0.0375)) / 3
    bend = (drag.sel(depth=0.075) - chord) / drag.sel(depth=0.075)
    for shape, v in (("circle", 0.206), ("half_circle", 0.206), ("circle", 3.09)):
        r.add(
            f"bend_{ABBREV[shape]}{v * 100:g}",
            100 * bend.sel(shape=shape, speed=v),
            0,
            "%",
            f"drag at 7.5 cm over the chord through 3.75 and 15 cm, minus 1: {shape} at "
            f"{v * 100:g} cm/s",
        )
    slope = an.fit_drag_depth(avg)["e"]
    r.add("e_min", slope.min(), 1, "N/m", "fit_drag_depth: slope e, min over shapes and speeds")
    r.add("e_max", slope.max(), 1, "N/m", "fit_drag_depth: slope e, max over shapes and speeds")
    yield Claim(
        "speed-drag-depth",
        "speed",
        "6, 7",
        "The drag is linear in D (three depths here; the depth design is the test).",
        "",
        "slope e = {e_min}-{e_max} N/m; the drag at 7.5 cm departs from the chord through "
        "3.75 and 15 cm by {bend_c20.6} % (circle) and {bend_h20.6} % (half circle) at "
        "20.6 cm/s, by {bend_c309} % (circle) at 309 cm/s",
        "partly",
        "convex at low speed for the circle and the half circle, slightly concave at high "
        "speed; with ten depths the depth design finds the line",
        r.take(),
    )

    # shape order
    circle, half, inv = (drag.sel(shape=s) for s in SHAPES)
    both = circle.notnull() & half.notnull() & inv.notnull()
    r.add(
        "order_n",
        int(((circle > inv) & (inv > half) & both).sum()),
        0,
        "",
        "points with drag circle > inverted > half",
    )
    r.add("order_of", int(both.sum()), 0, "", "points with all three shapes run")
    ratio = (inv / half).where(both)
    r.add(
        "ih_slow",
        ratio.sel(speed=0.103, depth=0.0375),
        2,
        "",
        "drag inverted / half circle at 10.3 cm/s and 3.75 cm",
    )
    r.add(
        "ih_fast",
        ratio.sel(speed=3.09, depth=0.15),
        2,
        "",
        "drag inverted / half circle at 309 cm/s and 15 cm",
    )
    ch = (circle / half).where(both)
    r.add("ch_min", ch.min(), 2, "", "drag circle / half circle, min")
    r.add("ch_max", ch.max(), 2, "", "drag circle / half circle, max")
    yield Claim(
        "speed-shape-order",
        "speed",
        "3, 4, 5",
        "The circle has the largest drag; the half circles are about equal, the inverted one "
        "slightly larger.",
        "",
        "circle > inverted > half at {order_n} of {order_of} points; circle / half "
        "{ch_min}-{ch_max}; inverted / half {ih_slow} at 10.3 cm/s and 3.75 cm, falling with "
        "speed and depth to {ih_fast} at 309 cm/s and 15 cm",
        "reproduced",
        "the order holds everywhere; the excess is 'slight' only at high speed and depth",
        r.take(),
    )

    # circle lift positive
    lift = avg["lift"].sel(shape="circle")
    r.add("cpos_n", int((lift > 0).sum()), 0, "", "circle lift > 0: points")
    r.add("cpos_of", int(lift.count()), 0, "", "circle lift: points run")
    r.add("cpos_min", lift.min(), 3, "N", "circle lift, smallest")
    r.add("cpos_max", lift.max(), 3, "N", "circle lift, largest")
    r.add(
        "cpos_se",
        (lift / avg["lift_err"].sel(shape="circle")).min(),
        1,
        "",
        "circle lift / lift_err, smallest",
    )
    yield Claim(
        "speed-circle-lift-positive",
        "speed",
        "8",
        "The lift on the circle is always positive.",
        "always positive",
        "positive at {cpos_n} of {cpos_of} points, {cpos_min}-{cpos_max} N, each at least "
        "{cpos_se} error bars above zero",
        "reproduced",
        "every point, far beyond its error",
        r.take(),
    )

    # circle lift regimes
    for d in depths:
        v, y, _ = r.curve("lift", "circle", "speed", depth=d)
        ok = v <= 145
        at, val, _ = an.curve_extremum(v[ok], y[ok], "max")
        r.add(
            f"turn_{depth_cm(d)}",
            at,
            0,
            "cm/s",
            f"curve_extremum(max) of the circle lift at "
            f"{d * 100:g} cm over 10.3-144.2 cm/s: vertex",
        )
    v, y, _ = r.curve("lift", "circle", "speed", depth=0.15)
    ok = v >= 82
    at, val, _ = an.curve_extremum(v[ok], y[ok], "min")
    r.add(
        "low_15",
        at,
        0,
        "cm/s",
        "curve_extremum(min) of the circle lift at 15 cm over 82.4-309 cm/s: vertex",
    )
    r.add("low_15_val", val, 3, "N", "the same: its value")
    r.value("top_15", "lift", "circle", 0.824, 0.15)
    yield Claim(
        "speed-circle-lift-regimes",
        "speed",
        "8",
        "The circle's lift grows, then falls (deep) or is flat (shallow), then grows again "
        "from V ≥ 227 cm/s; the first regime ends later for the deep intruder.",
        "first regime ends at 82.4 cm/s (15 cm), 61.8 cm/s (3.75, 7.5 cm); third from 227 cm/s",
        "first-regime maximum (parabola vertex) at {turn_3.75} / {turn_7.5} / {turn_15} cm/s "
        "(3.75 / 7.5 / 15 cm; {top_15±} N at 82.4 cm/s, 15 cm); at 15 cm the fall ends at "
        "{low_15} cm/s ({low_15_val} N), then growth",
        "reproduced",
        "the three regimes and the turning speeds, each within a speed step",
        r.take(),
    )

    # half-circle lift window
    feats = an.curve_features(avg, "lift", "speed").sel(shape="half_circle")
    for d in depths:
        f = feats.sel(depth=d)
        r.add(
            f"hz_{depth_cm(d)}",
            100 * f["zero_at"],
            0,
            "cm/s",
            f"curve_features(lift, speed): zero_at, half circle, {d * 100:g} cm",
        )
        r.add(
            f"hmax_{depth_cm(d)}",
            100 * f["max_at"],
            0,
            "cm/s",
            f"curve_features(lift, speed): max_at, half circle, {d * 100:g} cm",
        )
        r.add(
            f"hmaxv_{depth_cm(d)}",
            f["max_value"],
            3,
            "N",
            f"curve_features(lift, speed): max_value, half circle, {d * 100:g} cm",
        )
    r.value("hfast", "lift", "half_circle", 3.09, 0.15)
    yield Claim(
        "speed-half-lift-window",
        "speed",
        "9",
        "The half circle's lift is negative but for a small V-D window, entered at a "
        "depth-dependent speed.",
        "",
        "first rise through zero (2 error bars) at {hz_3.75} / {hz_7.5} / {hz_15} cm/s, "
        "maximum {hmaxv_3.75} / {hmaxv_7.5} / {hmaxv_15} N at {hmax_3.75} / {hmax_7.5} / "
        "{hmax_15} cm/s (3.75 / 7.5 / 15 cm); {hfast±} N at 309 cm/s and 15 cm",
        "reproduced",
        "a window of small positive lift that moves to higher speed with depth",
        r.take(),
    )

    # inverted half circle grows with V
    inv_lift = avg["lift"].sel(shape="inverted_half_circle")
    falls = 0
    for d in depths:
        y = inv_lift.sel(depth=d).values
        y = y[np.isfinite(y)]
        falls += int((np.diff(y) < 0).sum())
        r.value(f"iv_lo_{depth_cm(d)}", "lift", "inverted_half_circle", 0.103, d)
        r.value(f"iv_hi_{depth_cm(d)}", "lift", "inverted_half_circle", 3.09, d)
    r.add("iv_falls", falls, 0, "", "speed steps where the inverted half circle's lift falls")
    yield Claim(
        "speed-inverted-lift-grows",
        "speed",
        "10",
        "The inverted half circle's lift grows with V at every depth.",
        "",
        "from {iv_lo_3.75} / {iv_lo_7.5} / {iv_lo_15} N at 10.3 cm/s to {iv_hi_3.75} / "
        "{iv_hi_7.5} / {iv_hi_15} N at 309 cm/s (3.75 / 7.5 / 15 cm); {iv_falls} speed steps "
        "where it falls",
        "reproduced",
        "it rises at every speed step of every depth",
        r.take(),
    )

    # lift profile and the leading side
    prof = avg["profile_lift"].sel(shape="circle", depth=0.15)
    r.add(
        "prof_below",
        prof.where(avg["phi"] < 0).max("phi").min(),
        3,
        "N",
        "profile_lift, circle, 15 cm: largest bin below the centre line, smallest over speeds",
    )
    r.add(
        "prof_above",
        prof.where(avg["phi"] > 0).min("phi").max(),
        3,
        "N",
        "profile_lift, circle, 15 cm: most negative bin above, least so over speeds",
    )
    lead = 1.0 - an.rear_contact_fraction(avg).sel(shape="circle", depth=0.15)
    for v in (0.103, 0.824, 3.09):
        r.add(
            f"lead_{v * 100:g}",
            100 * lead.sel(speed=v),
            1,
            "%",
            f"1 - rear_contact_fraction: circle, 15 cm, {v * 100:g} cm/s",
        )
    yield Claim(
        "speed-lift-profile",
        "speed",
        "13, 14",
        "The lift profile is larger below than above the circle and not symmetric about the "
        "leading point; at high speed all force is on the leading side.",
        "forces within -π/2 < φ < π/2 at high speed",
        "circle at 15 cm: largest bin of L(φ) below ≥ {prof_below} N, above ≤ {prof_above} N, at "
        "every speed; the leading half holds {lead_10.3} % of the contacts at 10.3 cm/s, "
        "{lead_82.4} % at 82.4 and {lead_309} % at 309 cm/s",
        "reproduced",
        "",
        r.take(),
    )

    # circle top / bottom lift
    for part, d, lo, hi_, tag in (
        ("lift_top", 0.0375, 0.82, 9.0, "top_hi"),
        ("lift_top", 0.0375, 0.0, 9.0, "top_all"),
        ("lift_bottom", 0.15, 0.0, 0.42, "bot_lo"),
        ("lift_bottom", 0.15, 0.0, 0.83, "bot_mid"),
    ):
        sub = speeds_in(avg, lo, hi_).sel(shape=["circle"], depth=[d])
        f = an.fit_lift_speed(sub, part.split("_")[1])
        v = sub["speed"].values
        miss = sub[part].values.ravel() - (float(f["a"].squeeze()) + float(f["b"].squeeze()) * v**2)
        rng = f"{v.min() * 100:g}-{v.max() * 100:g} cm/s"
        r.add(
            f"{tag}_chi",
            f["chi2_red"].squeeze(),
            1,
            "",
            f"fit_lift_speed({part.split('_')[1]}), circle, {d * 100:g} cm, {rng}: chi2/dof",
        )
        r.add(
            f"{tag}_miss", 1000 * np.abs(miss).max(), 1, "mN", "the same fit: largest |data - fit|"
        )
    top = avg["contacts_top"].sel(shape="circle", depth=0.15)
    bot = avg["contacts_bottom"].sel(shape="circle", depth=0.15)
    r.add(
        "ct_fall",
        top.sel(speed=0.206) / top.sel(speed=1.442),
        1,
        "",
        "contacts_top, circle, 15 cm: 20.6 over 144.2 cm/s",
    )
    r.add(
        "cb_fall",
        bot.sel(speed=0.206) / bot.sel(speed=1.442),
        1,
        "",
        "contacts_bottom, circle, 15 cm: 20.6 over 144.2 cm/s",
    )
    yield Claim(
        "speed-circle-top-bottom",
        "speed",
        "17, 18",
        "The circle's top lift is about quadratic in V (3.75 cm), its bottom lift quadratic "
        "only at low speed (15 cm); both contact numbers fall fast at low V.",
        "",
        "top lift, a + b V^2 from 82.4 cm/s: chi²/dof {top_hi_chi}, misses ≤ {top_hi_miss} mN "
        "(all speeds: {top_all_chi}, {top_all_miss} mN); bottom lift to 41.2 cm/s: "
        "{bot_lo_chi}, ≤ {bot_lo_miss} mN (to 82.4 cm/s: {bot_mid_chi}, {bot_mid_miss} mN); "
        "contacts fall {ct_fall}x (top) and {cb_fall}x (bottom) from 20.6 to 144.2 cm/s",
        "partly",
        "the top lift first falls, then grows: quadratic within a few mN only from 82.4 cm/s; "
        "the bottom lift's low-speed quadratic and the falling contacts hold",
        r.take(),
    )

    # flat-side lift of the half circles
    for shape, part, tag in (
        ("half_circle", "lift_bottom", "hb"),
        ("inverted_half_circle", "lift_top", "it"),
    ):
        for d in depths:
            r.value(f"{tag}_lo_{depth_cm(d)}", part, shape, 0.103, d)
        vals = avg[part].sel(shape=shape).sel(speed=avg["speed"][avg["speed"] >= 2.05])
        r.add(f"{tag}_hi_min", vals.min(), 3, "N", f"{part}, {shape}, 206-309 cm/s: min")
        r.add(f"{tag}_hi_max", vals.max(), 3, "N", f"{part}, {shape}, 206-309 cm/s: max")
    yield Claim(
        "speed-flat-side",
        "speed",
        "20",
        "The flat-side lift of both half circles falls with V to about the same value at high "
        "V, whatever the depth; its low-speed value grows with D.",
        "",
        "half circle (flat bottom): {hb_lo_3.75} / {hb_lo_7.5} / {hb_lo_15} N at 10.3 cm/s "
        "(3.75 / 7.5 / 15 cm), {hb_hi_min}-{hb_hi_max} N at 206-309 cm/s; inverted (flat top): "
        "{it_lo_3.75} / {it_lo_7.5} / {it_lo_15} N, then {it_hi_min} to {it_hi_max} N",
        "reproduced",
        "a 4-5x spread at low speed shrinks to a few hundredths of a newton",
        r.take(),
    )

    # contacts fall, then plateau
    for d in depths:
        c = avg["contacts"].sel(shape="circle", depth=d).values
        i = int(np.nanargmin(c))
        r.add(
            f"cf_{depth_cm(d)}",
            c[0] / c[i],
            1,
            "",
            f"contacts, circle, {d * 100:g} cm: 10.3 cm/s over the minimum",
        )
        r.add(
            f"cu_{depth_cm(d)}",
            100 * (c[-1] / c[i] - 1),
            0,
            "%",
            f"contacts, circle, {d * 100:g} cm: 309 cm/s over the minimum, minus 1",
        )
    yield Claim(
        "speed-contacts",
        "speed",
        "14, 18",
        "The contact number falls with V, then reaches a plateau.",
        "",
        "circle: falls {cf_3.75}x / {cf_7.5}x / {cf_15}x from 10.3 cm/s to its minimum "
        "(3.75 / 7.5 / 15 cm), then rises by {cu_3.75} / {cu_7.5} / {cu_15} % to 309 cm/s",
        "partly",
        "the fall and the plateau at depth hold; at shallow depth the contacts rise again",
        r.take(),
    )

    # trail
    wake = avg["wake_density"].sel(shape="circle")
    r.add("wk_lo", wake.sel(speed=0.103).min(), 2, "", "wake_density, circle, 10.3 cm/s: min")
    r.add(
        "wk_hi",
        wake.sel(speed=avg["speed"][avg["speed"] >= 1.64]).max(),
        2,
        "",
        "wake_density, circle, 164.8-309 cm/s: max",
    )
    yield Claim(
        "speed-trail",
        "speed",
        "15, 16, 19",
        "A trail of very low density opens behind the intruder at high V.",
        "",
        "circle wake density (over the packed density) ≥ {wk_lo} at 10.3 cm/s, ≤ {wk_hi} from "
        "164.8 cm/s at every depth",
        "reproduced",
        "",
        r.take(),
    )

    onset = an.trail_onset(avg)
    for shape in SHAPES:
        for d in depths:
            r.add(
                f"w{ABBREV[shape]}_{depth_cm(d)}",
                100 * onset["v_wake_density"].sel(shape=shape, depth=d),
                0,
                "cm/s",
                f"trail_onset: v_wake_density, {shape}, {d * 100:g} cm",
            )
    yield Claim(
        "speed-trail-depth",
        "speed",
        "3-5, 19",
        "The trail sets in at a higher speed for a deeper intruder.",
        "",
        "the wake density is halfway down at {wc_3.75} / {wc_7.5} / {wc_15} cm/s (circle, "
        "3.75 / 7.5 / 15 cm), {wh_3.75} / {wh_7.5} / {wh_15} (half), {wi_3.75} / {wi_7.5} / "
        "{wi_15} (inverted)",
        "reproduced",
        "it rises with depth at every shape",
        r.take(),
    )

    c = onset.sel(shape="circle")
    r.add(
        "v_est",
        100 * float(c["v_estimate"].max()),
        1,
        "cm/s",
        "trail_onset: v_estimate = sqrt((d + d_I) g / 2)",
    )
    for key, tag in (("v_contacts", "oc"), ("v_rear_contacts", "or")):
        for d in depths:
            r.add(
                f"{tag}_{depth_cm(d)}",
                100 * c[key].sel(depth=d),
                0,
                "cm/s",
                f"trail_onset: {key}, circle, {d * 100:g} cm",
            )
    yield Claim(
        "speed-onset-estimate",
        "speed",
        "14, 19",
        "The trail-onset estimate V = sqrt((d + d_I) g / 2) lies below the speed at which "
        "the first regime ends.",
        "37.5 cm/s, below the end of the first regime at 61.7-81.3 cm/s",
        "estimate {v_est} cm/s; the circle's halfway speeds: contacts {oc_3.75} / {oc_7.5} / "
        "{oc_15} cm/s, rear contacts {or_3.75} / {or_7.5} / {or_15} cm/s (3.75 / 7.5 / 15 cm)",
        "reproduced",
        "the estimate is at (3.75 cm) or below every measured onset; the onsets rise with depth",
        r.take(),
    )


# --------------------------------------------------------------------------- depth design
def depth_claims(r: Record) -> Iterator[Claim]:
    """The claims of the paper's depth design (Figs. 6, 7, 11, 12, 21-25), from its record."""
    avg = r.avg
    speeds = (0.618, 1.648, 2.472)

    fits = an.fit_drag_depth(avg)
    for shape in SHAPES:
        e = fits["e"].sel(shape=shape)
        for v in speeds:
            f = fits.sel(shape=shape, speed=v)
            r.add(
                f"e_{ABBREV[shape]}{v * 100:.0f}",
                f["e"],
                2,
                "N/m",
                f"fit_drag_depth: e, {shape}, {v * 100:g} cm/s",
                f["e_err"],
            )
        r.add(
            f"spread_{ABBREV[shape]}",
            100 * (float(e.max()) / float(e.min()) - 1),
            0,
            "%",
            f"fit_drag_depth: (max e - min e) / min e over the speeds, {shape}",
        )
    for v in (0.618, 2.472):
        d, y, e = r.curve("drag", "circle", "depth", speed=v)
        beyond = line(d / 100, y, e, 0.074)["e"][0]
        first = (y[1] - y[0]) / ((d[1] - d[0]) / 100)
        r.add(
            f"step_{v * 100:.0f}",
            100 * (first / beyond - 1),
            0,
            "%",
            f"circle at {v * 100:g} cm/s: slope 3.75-7.5 cm over the line fit beyond, minus 1",
        )
    yield Claim(
        "depth-drag-linear",
        "depth",
        "6, 7",
        "The drag is linear in D, one linear fit per shape.",
        "",
        "slope e at 61.8 / 164.8 / 247.2 cm/s: circle {e_c62±} / {e_c165±} / {e_c247±} N/m, "
        "half {e_h62±} / {e_h165±} / {e_h247±}, inverted {e_i62±} / {e_i165±} / {e_i247±} "
        "(spread {spread_c} / {spread_h} / {spread_i} %); the first depth step is "
        "{step_62} % (61.8 cm/s) and {step_247} % (247.2 cm/s) off the slope beyond (circle)",
        "reproduced",
        "one slope per shape at all three speeds; only the first depth step bends off the line",
        r.take(),
    )

    drag = avg["drag"]
    circle, half, inv = (drag.sel(shape=s) for s in SHAPES)
    r.add(
        "order_n",
        int(((circle > inv) & (inv > half)).sum()),
        0,
        "",
        "points with drag circle > inverted > half",
    )
    r.add("order_of", int(circle.count()), 0, "", "points run")
    r.add("ch_med", (circle / half).median(), 2, "", "drag circle / half circle: median")
    r.add("ih_med", (inv / half).median(), 2, "", "drag inverted / half circle: median")
    r.add("ih_max", (inv / half).max(), 2, "", "drag inverted / half circle: max")
    yield Claim(
        "depth-shape-order",
        "depth",
        "6, 7",
        "The circle has the largest drag; the half circles are close, the inverted one "
        "slightly larger.",
        "",
        "circle > inverted > half at {order_n} of {order_of} points; median ratios circle / "
        "half {ch_med}, inverted / half {ih_med} (at most {ih_max}, at 3.75 cm)",
        "reproduced",
        "",
        r.take(),
    )

    d, y, e = r.curve("lift", "half_circle", "depth", speed=0.618)
    zero, _ = an.sign_change(d, y, e)
    r.add("hz62", zero, 1, "cm", "sign_change of the half circle's lift at 61.8 cm/s")
    seed_zeros = []
    for s in r.ds["seed"].values:
        one = an.average(r.ds.sel(seed=[s]))
        c = one.sel(shape="half_circle").sel(speed=0.618, method="nearest")
        seed_zeros.append(
            an.sign_change(c["depth"].values * 100, c["lift"].values, c["lift_err"].values)[0]
        )
    r.add("hz62_lo", min(seed_zeros), 1, "cm", "the same, seed by seed: min")
    r.add("hz62_hi", max(seed_zeros), 1, "cm", "the same, seed by seed: max")
    r.value("h62_75", "lift", "half_circle", 0.618, 0.075)
    r.value("h62_375", "lift", "half_circle", 0.618, 0.375)
    yield Claim(
        "depth-half-sign-62",
        "depth",
        "12",
        "At 61.8 cm/s the half circle's lift is positive, though small, below D = 15 cm and "
        "negative deeper.",
        "sign change at D = 15 cm",
        "{h62_75±} N at 7.5 cm, {h62_375±} N at 37.5 cm; sign change (2 error bars) at "
        "{hz62} cm, seed by seed {hz62_lo}-{hz62_hi} cm",
        "reproduced",
        "the change lies between 11.25 and 15 cm in every seed",
        r.take(),
    )

    d, y, e = r.curve("lift", "half_circle", "depth", speed=2.472)
    at, val, _ = an.curve_extremum(d, y, "min")
    r.add("hmin", at, 1, "cm", "curve_extremum(min) of the half circle's lift at 247.2 cm/s")
    r.add("hmin_val", val, 3, "N", "the same: its value")
    seed_min = []
    for s in r.ds["seed"].values:
        one = an.average(r.ds.sel(seed=[s])).sel(shape="half_circle")
        c = one.sel(speed=2.472, method="nearest")
        seed_min.append(an.curve_extremum(c["depth"].values * 100, c["lift"].values, "min")[0])
    r.add("hmin_lo", min(seed_min), 1, "cm", "the same, seed by seed: min")
    r.add("hmin_hi", max(seed_min), 1, "cm", "the same, seed by seed: max")
    yield Claim(
        "depth-half-minimum",
        "depth",
        "12",
        "The fast half circle's lift falls with D to a minimum, then rises.",
        "minimum at D = 18.8 cm (247 cm/s)",
        "minimum {hmin_val} N at {hmin} cm (parabola vertex; seed by seed {hmin_lo}-{hmin_hi} cm)",
        "reproduced",
        "within one depth step (3.75 cm) of the paper's depth",
        r.take(),
    )

    d, y, e = r.curve("lift", "half_circle", "depth", speed=1.648)
    zero, _ = an.sign_change(d, y, e)
    at, val, _ = an.curve_extremum(d, y, "max")
    pos = (y > 2 * e) & (d > 15)
    r.add("w_from", d[pos].min(), 2, "cm", "half circle at 164.8 cm/s: first depth > 2 errors up")
    r.add("w_to", d[pos].max(), 2, "cm", "the same: last depth > 2 errors up")
    r.add("w_zero", zero, 1, "cm", "sign_change of the half circle's lift at 164.8 cm/s")
    r.add("w_max", val, 3, "N", "curve_extremum(max) of the same curve: value")
    r.add("w_max_at", at, 1, "cm", "the same: vertex")
    yield Claim(
        "depth-half-165-window",
        "depth",
        "12",
        "The half circle's lift at 164.8 cm/s, the depth design's third speed: in the paper's "
        "data, not discussed in its text.",
        "",
        "positive lift from {w_from} to {w_to} cm (rising through zero at {w_zero} cm), up to "
        "{w_max} N at {w_max_at} cm; negative above",
        "new",
        "a deep window of positive lift, in each of the five seeds: the V-D window of the "
        "speed design moves to larger D with V",
        r.take(),
    )

    d, y, e = r.curve("lift", "inverted_half_circle", "depth", speed=0.618)
    at, val, _ = an.curve_extremum(d, y, "max")
    f = line(d, y, e, 11.25)
    r.add("i62_max", val, 3, "N", "curve_extremum(max), inverted half circle, 61.8 cm/s: value")
    r.add("i62_at", at, 1, "cm", "the same: vertex")
    r.add(
        "i62_slope",
        1000 * f["e"][0],
        1,
        "mN/cm",
        "weighted line of the same curve from 11.25 cm: slope",
        1000 * f["e"][1],
    )
    r.value("i62_375", "lift", "inverted_half_circle", 0.618, 0.375)
    yield Claim(
        "depth-inverted-62",
        "depth",
        "12",
        "At 61.8 cm/s the inverted half circle's lift is not much affected by depth, except at "
        "low D.",
        "",
        "a rise to {i62_max} N at {i62_at} cm, then a steady fall, {i62_slope±} mN per cm, to "
        "{i62_375±} N at 37.5 cm",
        "partly",
        "the low-D rise is there, but the lift then falls with depth rather than staying flat",
        r.take(),
    )

    d, y, e = r.curve("lift", "inverted_half_circle", "depth", speed=2.472)
    at, val, _ = an.curve_extremum(d, y, "max")
    f = line(d, y, e, 22.5)
    r.value("i247_lo", "lift", "inverted_half_circle", 2.472, 0.0375)
    r.add("i247_max", val, 3, "N", "curve_extremum(max), inverted half circle, 247.2 cm/s")
    r.add("i247_at", at, 1, "cm", "the same: vertex")
    r.add(
        "i247_slope",
        1000 * f["e"][0],
        0,
        "mN/cm",
        "weighted line of the same curve from 22.5 cm: slope",
        1000 * f["e"][1],
    )
    yield Claim(
        "depth-inverted-fast",
        "depth",
        "11, 12",
        "At high speed the inverted half circle's lift behaves like the circle's.",
        "",
        "247.2 cm/s: from {i247_lo±} N at 3.75 cm up to {i247_max} N at {i247_at} cm, then a "
        "linear fall, {i247_slope±} mN per cm",
        "reproduced",
        "rise, maximum and linear fall, the shape of the paper's circle curve",
        r.take(),
    )

    d, y, e = r.curve("lift", "circle", "depth", speed=0.618)
    at, _, _ = an.curve_extremum(d, y, "max")
    f = line(d, y, e, 15)
    r.add("c62_at", at, 1, "cm", "curve_extremum(max) of the circle's lift at 61.8 cm/s")
    r.add(
        "c62_slope",
        1000 * f["e"][0],
        1,
        "mN/cm",
        "weighted line of the same curve from 15 cm: slope",
        1000 * f["e"][1],
    )
    d, y, e = r.curve("lift", "circle", "depth", speed=1.648)
    at, _, _ = an.curve_extremum(d, y, "max")
    f = line(d, y, e, 0, 11.25)
    r.add("c165_at", at, 1, "cm", "curve_extremum(max) of the circle's lift at 164.8 cm/s")
    r.add(
        "c165_flat",
        1000 * f["e"][0],
        1,
        "mN/cm",
        "weighted line of the same curve to 11.25 cm: slope",
        1000 * f["e"][1],
    )
    d, y, e = r.curve("lift", "circle", "depth", speed=2.472)
    f = line(d, y, e, 0)
    r.add(
        "c247_slope",
        1000 * f["e"][0],
        1,
        "mN/cm",
        "weighted line of the circle's lift at 247.2 cm/s, all depths: slope",
        1000 * f["e"][1],
    )
    r.add("c247_chi", f.chi2_red, 1, "", "the same line: chi2/dof")
    yield Claim(
        "depth-circle-lift",
        "depth",
        "11",
        "The circle's lift falls linearly at high D; at small D it first rises (61.8 cm/s), "
        "is flat (165 cm/s) or falls (247 cm/s), and the last two reach a maximum before the "
        "fall.",
        "linear fall from D = 15.0 cm (61.8 cm/s) and 26.3 cm (165, 247 cm/s)",
        "61.8 cm/s: maximum at {c62_at} cm, then {c62_slope±} mN per cm; 164.8 cm/s: flat to "
        "11.25 cm ({c165_flat±} mN per cm), maximum at {c165_at} cm; 247.2 cm/s: one line over "
        "all depths, {c247_slope±} mN per cm (chi²/dof {c247_chi})",
        "partly",
        "holds at 61.8 and 164.8 cm/s (the maximum a depth step below 26.3 cm); at 247.2 cm/s "
        "neither the initial fall nor the maximum stands out of the errors",
        r.take(),
    )

    for v in (0.618, 2.472):
        for dd in (0.0375, 0.1875, 0.375):
            r.value(f"hb{v * 100:.0f}_{dd * 100:g}", "lift_bottom", "half_circle", v, dd)
    r.value("it247_375", "lift_top", "inverted_half_circle", 2.472, 0.0375)
    r.value("it247_225", "lift_top", "inverted_half_circle", 2.472, 0.225)
    yield Claim(
        "depth-flat-side",
        "depth",
        "25",
        "The flat-side lift of the half circles is depth-independent at high speed and low "
        "depth, about linear in D otherwise.",
        "",
        "half circle's bottom at 247.2 cm/s: {hb247_3.75} N at 3.75 cm, {hb247_18.75} N at "
        "18.75 cm, then {hb247_37.5} N at 37.5 cm; at 61.8 cm/s {hb62_3.75}, {hb62_18.75}, "
        "{hb62_37.5} N; inverted's top at 247.2 cm/s {it247_375} N at 3.75 cm, {it247_225} N "
        "at 22.5 cm",
        "reproduced",
        "",
        r.take(),
    )

    rear = an.rear_contact_fraction(avg).sel(shape="circle")
    shallow = rear.sel(speed=1.648).sel(depth=avg["depth"][avg["depth"] <= 0.151])
    r.add("rear_sh", shallow.max(), 3, "", "rear_contact_fraction, circle, 164.8 cm/s, to 15 cm")
    r.add(
        "rear_deep",
        rear.sel(speed=1.648, depth=0.375),
        3,
        "",
        "rear_contact_fraction, circle, 164.8 cm/s, 37.5 cm",
    )
    r.add(
        "rear_247",
        rear.sel(speed=2.472).max(),
        3,
        "",
        "rear_contact_fraction, circle, 247.2 cm/s: max over depths",
    )
    r.value("wk165_375", "wake_density", "circle", 1.648, 0.375, 2)
    yield Claim(
        "depth-detachment",
        "depth",
        "21, 22",
        "Flow detachment is suppressed deep at intermediate speed: contacts only on the "
        "leading side at low D, all round for deep intruders.",
        "shown at 168 cm/s (inset of Fig. 22)",
        "circle at 164.8 cm/s: rear-half share of the contacts ≤ {rear_sh} to 15 cm, "
        "{rear_deep} at 37.5 cm (wake density {wk165_375±}); at 247.2 cm/s ≤ {rear_247} at "
        "every depth",
        "reproduced",
        "",
        r.take(),
    )

    for var, v in (("lift_bottom", 0.618), ("lift_bottom", 1.648), ("lift_bottom", 2.472)):
        d, y, e = r.curve(var, "circle", "depth", speed=v)
        f = line(d / 100, y, e, 0)
        r.add(
            f"bot{v * 100:.0f}",
            f["e"][0],
            2,
            "N/m",
            f"weighted line of the circle's lift_bottom at {v * 100:g} cm/s: slope",
            f["e"][1],
        )
        r.add(f"bot{v * 100:.0f}_chi", f.chi2_red, 1, "", "the same line: chi2/dof")
    for v in (0.618, 1.648, 2.472):
        d, y, e = r.curve("lift_top", "circle", "depth", speed=v)
        r.add(
            f"top{v * 100:.0f}_chi",
            line(d, y, e, 0).chi2_red,
            1,
            "",
            f"weighted line of the circle's lift_top at {v * 100:g} cm/s: chi2/dof",
        )
    for v in (0.618, 1.648):
        d, y, e = r.curve("contacts_top", "circle", "depth", speed=v)
        r.add(
            f"ct{v * 100:.0f}_lo",
            line(d / 100, y, e, 0, 0.15)["e"][0],
            1,
            "1/m",
            f"weighted line of contacts_top, circle, {v * 100:g} cm/s, to 15 cm: slope",
        )
        r.add(
            f"ct{v * 100:.0f}_hi",
            line(d / 100, y, e, 0.1875)["e"][0],
            1,
            "1/m",
            "the same from 18.75 cm: slope",
        )
    yield Claim(
        "depth-circle-parts",
        "depth",
        "23, 24",
        "The circle's bottom lift is linear in D at every speed; its top lift is linear only at "
        "247 cm/s; the top contacts grow fast at low D, slowly deeper.",
        "top lift one line only at 247 cm/s",
        "bottom lift slope {bot62±} / {bot165±} / {bot247±} N/m at 61.8 / 164.8 / 247.2 cm/s "
        "(chi²/dof {bot62_chi} / {bot165_chi} / {bot247_chi}); top lift, one line: chi²/dof "
        "{top62_chi} / {top165_chi} / {top247_chi}; top contacts per m to 15 cm and beyond: "
        "{ct62_lo} and {ct62_hi} (61.8 cm/s), {ct165_lo} and {ct165_hi} (164.8 cm/s)",
        "partly",
        "holds at 61.8 and 247.2 cm/s; at 164.8 cm/s the bottom lift and the top contacts "
        "steepen where the trail fills in (from ~19 cm)",
        r.take(),
    )


# --------------------------------------------------------------------------- the file
def record_facts(design: str, r: Record) -> dict[str, Any]:
    """What a record holds: runs, seeds, cells, and the bytes of its files."""
    seeds = [int(s) for s in r.ds["seed"].values if r.ds["drag_mean"].sel(seed=s).count() > 0]
    files = sorted(p for p in r.path.iterdir() if p.is_file())
    runs = pd.read_csv(r.path / "runs.csv")
    return {
        "design": design,
        "path": f"docs/reproduction/{r.path.name}",
        "runs": int(r.ds["drag_mean"].count()),
        "seeds": seeds,
        "cells": int((r.avg["n_seeds"] > 0).sum()),
        "averaged_nc_bytes": (r.path / "averaged.nc").stat().st_size,
        "runs_csv_bytes": (r.path / "runs.csv").stat().st_size,
        "cpu_core_hours": round(float(runs["cpu_s"].sum()) / 3600, 1),
        "files": len(files),
        "bytes": sum(p.stat().st_size for p in files),
    }


def seed_rows(design: str, r: Record) -> list[dict[str, Any]]:
    """The seed check of ``graindrag report`` (drag, lift, contacts): the seeds' scatter in
    units of the runs' time errors, and the cells whose chi2/dof exceeds
    ``SEED_TAIL_CHI2_RED`` (4), the worst first."""
    table = an.seed_consistency_table(r.ds)
    check = an.seed_consistency(r.ds)
    rows = []
    for _, row in table[table["series"].isin(["drag", "lift", "contacts"])].iterrows():
        s = str(row["series"])
        ratio = (check[f"{s}_chi2"] / check[f"{s}_dof"]).stack(cell=("shape", "speed", "depth"))
        tail = ratio[ratio > an.SEED_TAIL_CHI2_RED].sortby(lambda x: -x)
        rows.append(
            {
                "design": design,
                "series": s,
                "cells": int(row["cells"]),
                "dof": int(row["dof"]),
                "scatter_ratio": float(row["scatter_ratio"]),
                "cells_beyond": int(row["cells_beyond_2"]),
                "tail": [
                    f"{shape.replace('_', ' ')} {v * 100:g} cm/s {d * 100:g} cm ({float(x):.1f})"
                    for (shape, v, d), x in zip(tail["cell"].values, tail.values, strict=True)
                ],
            }
        )
    return rows


BUILDERS: dict[str, Callable[[Record], Iterator[Claim]]] = {
    "speed": speed_claims,
    "depth": depth_claims,
}


def build(records: dict[str, Path] | None = None) -> dict[str, Any]:
    """Every claim, record fact and seed-check row, computed from the records."""
    doc: dict[str, Any] = {"record": [], "seed_check": [], "claim": []}
    for design, path in (records or RECORDS).items():
        r = Record(path)
        doc["record"].append(record_facts(design, r))
        doc["seed_check"] += seed_rows(design, r)
        doc["claim"] += list(BUILDERS[design](r))
    for claim in doc["claim"]:
        if claim.verdict not in VERDICTS:
            raise ValueError(f"{claim.id}: verdict {claim.verdict!r} is not one of {VERDICTS}")
        claim.rendered()  # every placeholder names a number
    return doc


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML for {value!r}")


def _table(header: str, items: dict[str, Any]) -> list[str]:
    return [header] + [f"{k} = {_toml_value(v)}" for k, v in items.items() if v is not None]


def to_toml(doc: dict[str, Any]) -> str:
    """The claims file: a small TOML writer (tomllib reads it back)."""
    out = [
        "# The reproduction's claim table, written by `python docs/reproduction/claims.py` from",
        "# the committed records (paper-speed-full/, paper-depth-full/). Do not edit by hand:",
        "# tests/study/test_study_record.py recomputes every number and compares.",
        "",
    ]
    for rec in doc["record"]:
        out += [*_table("[[record]]", rec), ""]
    for row in doc["seed_check"]:
        rounded = {k: round(v, 2) if isinstance(v, float) else v for k, v in row.items()}
        out += [*_table("[[seed_check]]", rounded), ""]
    for c in doc["claim"]:
        out += _table(
            "[[claim]]",
            {
                "id": c.id,
                "design": c.design,
                "figures": c.figures,
                "claim": c.claim,
                "paper": c.paper,
                "ours": c.rendered(),
                "verdict": c.verdict,
                "reason": c.reason,
            },
        )
        out.append("")
        for n in c.numbers:
            out += _table(
                "[[claim.number]]",
                {
                    "name": n.name,
                    "value": round(n.value, n.digits) + 0.0,
                    "err": None if n.err is None else round(n.err, n.digits) + 0.0,
                    "digits": n.digits,
                    "unit": n.unit,
                    "how": n.how,
                },
            )
            out.append("")
    return "\n".join(out)


def differences(written: dict[str, Any], fresh: dict[str, Any]) -> list[str]:
    """Where a claims file (as tomllib reads it) differs from the claims computed afresh:
    a number off by more than half a unit of its last written digit, a text that is not the
    one of the claim, or ``ours`` not filled from the file's own numbers."""
    problems: list[str] = []

    def close(a: float, b: float, digits: int) -> bool:
        return abs(a - b) <= 0.5 * 10.0**-digits + 1e-9

    if written.get("record") != fresh["record"]:
        problems.append(f"record facts: {written.get('record')} != {fresh['record']}")
    old_rows = written.get("seed_check", [])
    if len(old_rows) != len(fresh["seed_check"]):
        problems.append("seed_check: a different number of rows")
    for a, b in zip(old_rows, fresh["seed_check"], strict=False):
        for key, want in b.items():
            got = a.get(key)
            ok = close(got, want, 2) if isinstance(want, float) and got is not None else got == want
            if not ok:
                problems.append(f"seed_check {b['design']} {b['series']}.{key}: {got} != {want}")
    claims = {c["id"]: c for c in written.get("claim", [])}
    ids = [c.id for c in fresh["claim"]]
    if list(claims) != ids:
        problems.append(f"claim ids: {list(claims)} != {ids}")
    for c in fresh["claim"]:
        w = claims.get(c.id)
        if w is None:
            continue
        for key in ("design", "figures", "claim", "paper", "verdict", "reason"):
            if w.get(key) != getattr(c, key):
                problems.append(f"{c.id}.{key}: {w.get(key)!r} != {getattr(c, key)!r}")
        numbers = {n["name"]: n for n in w.get("number", [])}
        if list(numbers) != [n.name for n in c.numbers]:
            problems.append(f"{c.id}: numbers {list(numbers)} != {[n.name for n in c.numbers]}")
            continue
        for n in c.numbers:
            got = numbers[n.name]
            if got["digits"] != n.digits or got["unit"] != n.unit or got["how"] != n.how:
                problems.append(f"{c.id}.{n.name}: digits, unit or how differ")
            if not close(float(got["value"]), n.value, n.digits):
                problems.append(f"{c.id}.{n.name}: {got['value']} != {n.value} (record)")
            if (got.get("err") is None) != (n.err is None) or (
                n.err is not None and not close(float(got["err"]), n.err, n.digits)
            ):
                problems.append(f"{c.id}.{n.name} error: {got.get('err')} != {n.err} (record)")
        if w.get("ours") != c.rendered(numbers):
            problems.append(f"{c.id}.ours is not filled from its numbers")
    return problems


def main(argv: list[str]) -> int:
    import tomllib

    doc = build()
    if "--check" in argv:
        problems = differences(tomllib.loads(OUT.read_text()), doc)
        print("\n".join(problems) or f"{OUT.name} matches the records")
        return 1 if problems else 0
    text = to_toml(doc)
    tomllib.loads(text)  # it must read back
    OUT.write_text(text)
    print(f"wrote {OUT} ({len(doc['claim'])} claims)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
