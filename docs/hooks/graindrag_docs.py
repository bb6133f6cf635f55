"""MkDocs hooks of the graindrag site: pages generated from the code so that they cannot drift.

* ``on_config``: nav entries of pages other issues add later (time step, RFT, dynamics) are
  kept only when their file exists, so the strict build neither fails without them nor
  misses them once they land.
* ``on_page_markdown``: markers in the Markdown sources are replaced by tables built from the
  code: ``<!-- graindrag:config -->`` (every option of :class:`graindrag.RunConfig`, its
  default, unit, range and description), ``<!-- graindrag:cli -->`` (every command and flag
  of ``graindrag``, from the Typer app) and ``<!-- graindrag:result -->`` (every variable and
  attribute of a result file, read back from a tiny real run: 400 grains, 2 cm of travel).
  A variable or attribute the run writes that :data:`VARIABLES` / :data:`ATTRIBUTES` do not
  describe, or a description of something the run no longer writes, fails the build.
  ``<!-- claims: speed -->`` / ``<!-- claims: depth -->`` (the reproduction's claim table of
  one design), ``<!-- claims: records -->`` and ``<!-- claims: seeds -->`` (what the
  committed records hold, their seed check) are rendered from ``docs/reproduction/claims.toml``,
  which ``docs/reproduction/claims.py`` writes from the records.
"""

from __future__ import annotations

import html
import os
import re
import tempfile
import typing
from functools import cache
from pathlib import Path
from typing import Any

OPTIONAL_PAGES = ("timestep.md", "rft.md", "dynamics.md")
#: The reproduction's claims, written by docs/reproduction/claims.py from the records.
CLAIMS_FILE = Path(__file__).resolve().parent.parent / "reproduction" / "claims.toml"
CLAIMS_MARKER = re.compile(r"<!-- claims: (\w+) -->")
FIGURE = re.compile(r"\d+")
#: A Sphinx cross-reference role in a docstring (``:class:`RunConfig```), shown as code.
ROLE = re.compile(r":(?:class|func|meth|mod|attr|data|exc|obj):`~?([^`]+)`")
#: The same role once mkdocstrings has rendered the docstring to HTML.
HTML_ROLE = re.compile(r":(?:class|func|meth|mod|attr|data|exc|obj):(<code>)")

#: Meaning of every variable of a result file (units and dimensions come from the file).
VARIABLES: dict[str, str] = {
    "time": "end of each sample interval, from the start of the drag",
    "displacement": "intruder travel x - x_start at the end of each sample",
    "drag": "drag R = -F_x: the grains' force on the intruder opposite to its velocity, "
    "mean over the sample interval (every step counts)",
    "lift": "lift L = F_y: vertical component of the grains' force on the intruder (up > 0)",
    "drag_top": "drag from contacts on the top half (contact point above the reference line)",
    "drag_bottom": "drag from contacts on the bottom half",
    "lift_top": "lift from contacts on the top half",
    "lift_bottom": "lift from contacts on the bottom half",
    "contacts": "number of grain-intruder contacts, mean over the sample interval",
    "contacts_top": "contacts on the top half",
    "contacts_bottom": "contacts on the bottom half",
    "torque": "torque of the grains' forces on the intruder about its reference point "
    "(counter-clockwise > 0), mean over the sample interval",
    "speed": "intruder speed: distance between successive samples over their time",
    "x_intruder": "intruder reference point x at the end of each sample",
    "y_intruder": "intruder reference point y at the end of each sample",
    "angle": "intruder angle (counter-clockwise from its starting orientation)",
    "vx_intruder": "intruder velocity x at the end of each sample",
    "vy_intruder": "intruder velocity y at the end of each sample",
    "omega": "intruder angular velocity (counter-clockwise > 0)",
    "face": "names of the outline's faces (circle: surface; half circles: curved, flat; "
    "polygon: edge0, edge1, ...)",
    "face_drag": "drag per face of the outline",
    "face_lift": "lift per face of the outline",
    "face_contacts": "contacts per face of the outline",
    "phi": "bin centres of the angle on the intruder about its reference point, 0 at the "
    "leading point (+x), counter-clockwise; bin edges in the attribute edges",
    "profile_drag": "drag from the contacts whose contact point falls in each phi bin",
    "profile_lift": "lift from the contacts in each phi bin",
    "profile_contacts": "contacts in each phi bin",
    "in_average": "1 if the sample enters the time averages (displacement >= "
    "measure.transient), else 0",
    "field_x": "cell centres, x - x_intruder",
    "field_y": "cell centres, y - y_intruder",
    "field_number_density": "grain centres per unit area in each cell, mean over the samples "
    "after the transient (attribute field_samples)",
    "field_area_fraction": "area of the grains whose centres lie in the cell over the cell "
    "area, mean over the samples after the transient",
    "field_vx": "mean x velocity of the grains in the cell, lab frame (subtract the drag speed "
    "for the co-moving frame); NaN where no grain came",
    "field_vy": "mean y velocity of the grains in the cell, lab frame",
    "snapshot_time": "time of each stored configuration, from the start of the drag",
    "snapshot_intruder_x": "intruder reference point x at each snapshot",
    "snapshot_intruder_y": "intruder reference point y at each snapshot",
    "grain_x": "grain centre x (grains in their original order)",
    "grain_y": "grain centre y",
    "grain_vx": "grain velocity x",
    "grain_vy": "grain velocity y",
    "grain_spin": "grain angular velocity about z (counter-clockwise > 0)",
    "grain_force": "magnitude of the net contact force on the grain (grains, walls, "
    "intruder; gravity excluded)",
    "grain_radius": "grain radius",
    "wall": "the walls: floor (y = 0), left (x = 0), right (x = container.width)",
    "wall_fx": "x component of the grains' force on each wall, mean of the sample's step and "
    "the step before (re-evaluated from the state: the forces the engine applied)",
    "wall_fy": "y component of the grains' force on each wall (the floor's is -weight in a "
    "still bed without wall friction)",
    "floor_x": "bin centres along the floor (measure.wall_bin)",
    "wall_y": "bin centres along the side walls, from the floor up to the surface plus five "
    "large grain diameters",
    "wall_load_floor": "normal force of the grains on the floor per unit length, per bin",
    "wall_load_left": "normal force on the left wall per unit length, per bin",
    "wall_load_right": "normal force on the right wall per unit length, per bin",
    "wall_load_floor_mean": "wall_load_floor averaged over the samples with in_average = 1",
    "wall_load_left_mean": "wall_load_left averaged over the samples with in_average = 1",
    "wall_load_right_mean": "wall_load_right averaged over the samples with in_average = 1",
    "intruder_outline_x": "closed outline of the intruder about its reference point, x",
    "intruder_outline_y": "closed outline of the intruder about its reference point, y",
}

_SERIES = "drag, lift, drag_top, drag_bottom, lift_top, lift_bottom, contacts, " + (
    "contacts_top, contacts_bottom, torque, speed"
)
#: Meaning and unit of every global attribute (``config.*`` is described once).

def _cg_variables() -> dict[str, str]:
    """The coarse-grained fields' meanings, from the code that writes them."""
    from graindrag.analysis.stress import ATTRS

    out = {name: long_name for name, (_, long_name) in ATTRS.items()}
    out.update(
        cg_x="CG grid node x about the intruder's reference point (measure.cg_window)",
        cg_y="CG grid node y about the intruder's reference point",
        cg_surface_height="free-surface height (lab y) along the CG grid's x: where the "
        "packing falls to half the bed's (measure.cg_surface)",
    )
    return out


VARIABLES.update(_cg_variables())

ATTRIBUTES: dict[str, tuple[str, str]] = {
    "title": ("", "graindrag drag run"),
    "Conventions": ("", "CF-1.10"),
    "source": ("", "the model and its reference"),
    "graindrag_version": ("", "version of graindrag that wrote the file"),
    "format_version": ("", "layout version of the file (graindrag.io.FORMAT_VERSION)"),
    "complete": ("", "1 once the file is fully written (crash-safe writes)"),
    "grain_d_mean": ("m", "number-weighted mean grain diameter (any grains form)"),
    "grain_m_mean": ("kg", "number-weighted mean grain mass (any grains form)"),
    "contact_sigma": (
        "N s/m^1.5",
        "damping of the grain-grain, grain-wall, grain-intruder rows as used (from sigma or "
        "the restitutions)",
    ),
    "field_samples": ("1", "samples averaged into the field_* variables"),
    "cg_samples": ("1", "CG snapshots averaged into the cg_* variables (measure.cg_every)"),
    "cg_width": ("m", "CG width w (measure.cg_width)"),
    "cg_cutoff": ("m", "CG cut-off: 2 w (Lucy) or 3 w (Gaussian)"),
    "cg_kernel": ("", "CG function: lucy or gauss"),
    "cg_frame": ("", "intruder (grid centred on the body at each snapshot) or lab"),
    "cg_sampling": ("", "how the CG function meets the grid"),
    "cg_body_vx": ("m s-1", "intruder velocity x, mean over the CG snapshots (contour force)"),
    "cg_body_vy": ("m s-1", "intruder velocity y, mean over the CG snapshots"),
    "cg_gravity": ("m s-2", "gravity, for the weight term of the contour force"),
    "cg_grain_diameter": ("m", "mean grain diameter d of the inertial number"),
    "cg_grain_density": ("kg m-2", "2D material density rho_s of the inertial number"),
    "<series>_mean": (
        "N or 1",
        f"time average over the samples with in_average = 1, for each of {_SERIES}",
    ),
    "<series>_sem": ("N or 1", "standard error of that average from measure.block_count blocks"),
    "wall_<wall>_<f>_mean": (
        "N",
        "time average of wall_fx (f = fx) or wall_fy (fy) of the floor, left or right wall "
        "over the samples with in_average = 1",
    ),
    "wall_<wall>_<f>_sem": ("N", "standard error of that average (measure.block_count blocks)"),
    "shape": ("", "intruder shape"),
    "speed": ("m s-1", "drag speed V"),
    "depth": ("m", "requested depth D of the reference point below the settled surface"),
    "depth_measured": ("m", "surface_height - intruder_y after placing and relaxing"),
    "surface_height": ("m", "free-surface height after the intruder was placed"),
    "intruder_y": ("m", "height of the intruder's reference point"),
    "froude": ("1", "Froude number V^2 / (g d_I)"),
    "seed": ("1", "bed seed"),
    "grains": ("1", "grains in the drag phase (after carving)"),
    "steps": ("1", "steps of the drag phase"),
    "dt": ("s", "time step of the drag phase"),
    "t_c": ("s", "Hertz contact time of two small grains at max(2 V, 1 m/s)"),
    "samples": ("1", "samples stored (length of time)"),
    "samples_averaged": ("1", "samples with in_average = 1"),
    "threads": ("1", "threads the engine used"),
    "bed_from_cache": ("1", "1 if the settled bed came from the bed cache"),
    "wall_s": ("s", "wall time of the whole run (a resumed run: summed over its attempts)"),
    "cpu_s": ("s", "CPU time of the whole run (a resumed run: summed over its attempts)"),
    "drag_cpu_s": ("s", "CPU time of the drag loop: steps and measurements"),
    "drag_wall_s": ("s", "wall time of the drag phase"),
    "particle_steps_per_s": ("s-1", "grains x steps / drag_wall_s"),
    "far_field": ("", "numerics.far_field of the run: live, or frozen (kernels/farfield.py)"),
    "moving_fraction_mean": ("1", "fraction of the grains integrated, mean over the drag "
                             "steps (1 for a live far field)"),
    "frozen_events": ("1", "grains frozen during the drag, net of those unfrozen at once"),
    "wake_events": ("1", "frozen grains woken during the drag"),
    "wake_rebuilds": ("1", "neighbour-list rebuilds forced by wakes"),
    "list_rebuilds": (
        "1",
        "grain neighbour-list rebuilds of the drag phase (absent when continued from an "
        "older checkpoint)",
    ),
    "output": ("", "the path the file was written to"),
    "motion": ("", "drag.motion: one of the registered motion modes (see the mode table)"),
    "direction": ("rad", "drag.direction gamma: the prescribed velocity is V (cos g, sin g)"),
    "x_intruder": ("m", "intruder reference point x at the end of the run"),
    "y_intruder": ("m", "intruder reference point y at the end of the run"),
    "angle": ("rad", "intruder angle at the end of the run"),
    "omega": ("rad s-1", "intruder angular velocity at the end of the run"),
    "intruder_mass": ("kg", "intruder mass (motion modes; drag.intruder_density x "
                      "drag.intruder_thickness x outline area, or drag.intruder_mass)"),
    "intruder_inertia": ("kg m2", "intruder moment of inertia about its reference point"),
    "config.<section>.<name>": (
        "SI",
        "every option of the run's configuration (see the model page); 'default' where the "
        "value was left to its documented default",
    ),
}

TINY_RUN = {
    "grains": 400,
    "width": "8 cm",
    "travel": "2 cm",
    "depth": "1.5 cm",
    "speed": "1 m/s",
    "threads": 1,
}


def on_config(config: Any, **kwargs: Any) -> Any:
    """Drop the nav entries of optional pages whose file is not (yet) in docs/."""
    docs = Path(config["docs_dir"])

    def keep(entry: Any) -> bool:
        target = next(iter(entry.values())) if isinstance(entry, dict) else entry
        return not (isinstance(target, str) and target in OPTIONAL_PAGES) or (
            (docs / target).is_file()
        )

    def prune(items: list[Any]) -> list[Any]:
        out = []
        for entry in items:
            if isinstance(entry, dict):
                (title, target), *_ = entry.items()
                if isinstance(target, list):
                    entry = {title: prune(target)}
            if keep(entry):
                out.append(entry)
        return out

    if config.get("nav"):
        config["nav"] = prune(config["nav"])
    return config


def on_page_markdown(markdown: str, page: Any, **kwargs: Any) -> str:
    """Replace the graindrag markers by the tables generated from the code."""
    for marker, build in (
        ("<!-- graindrag:config -->", config_tables),
        ("<!-- graindrag:cli -->", cli_tables),
        ("<!-- graindrag:result -->", result_tables),
    ):
        if marker in markdown:
            markdown = markdown.replace(marker, build())
    if CLAIMS_MARKER.search(markdown):
        depth = page.file.src_uri.count("/") if page is not None else 0
        markdown = CLAIMS_MARKER.sub(
            lambda m: claims_markdown(m.group(1), base="../" * depth), markdown
        )
    return markdown


def on_page_content(html_text: str, page: Any, **kwargs: Any) -> str:
    """Docstrings use Sphinx roles (``:class:`x```); the API pages show them as plain code."""
    return HTML_ROLE.sub(r"\1", html_text)


def _cell(text: Any) -> str:
    """Plain text for a Markdown table cell (no HTML, emphasis or column breaks)."""
    text = html.escape(str(text), quote=False).replace("\n", " ")
    return text.replace("|", "\\|").replace("*", "\\*").replace("`", "'")


def _code(text: Any) -> str:
    """Text as a code span in a Markdown table cell."""
    return "`" + str(text).replace("|", "\\|").replace("`", "'") + "`"


# ------------------------------------------------------------------ configuration
def _unit_of(field: Any) -> str:
    """The SI unit a config field converts its input to ('' for plain numbers and words)."""

    def from_metadata(items: Any) -> str:
        for meta in items:
            for c in getattr(getattr(meta, "func", None), "__closure__", None) or ():
                if isinstance(c.cell_contents, str):
                    return c.cell_contents
        return ""

    def walk(annotation: Any) -> str:
        unit = from_metadata(getattr(annotation, "__metadata__", ()))
        for arg in typing.get_args(annotation):
            unit = unit or walk(arg)
        return unit

    return from_metadata(field.metadata) or walk(field.annotation)


def _bounds(field: Any) -> str:
    parts = []
    for meta in field.metadata:
        for name, symbol in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
            value = getattr(meta, name, None)
            if value is not None:
                parts.append(f"{symbol} {value:g}")
    literal = [a for a in typing.get_args(field.annotation) if isinstance(a, str)]
    if typing.get_origin(field.annotation) is typing.Literal:
        literal = list(typing.get_args(field.annotation))
    for meta in field.metadata:
        if callable(getattr(meta, "allowed", None)):  # a registry's names (config.Registered)
            literal = list(meta.allowed())
    if literal:
        parts.append(" or ".join(repr(v) for v in literal))
    return ", ".join(parts)


def _default(value: Any) -> str:
    if value is None:
        return "None (see description)"
    if isinstance(value, float):
        return f"{value:g}"
    return repr(value)


def config_tables() -> str:
    """One table per RunConfig section: option, default (SI), unit, allowed, description."""
    from graindrag.config import RunConfig

    out = []
    for section, sfield in RunConfig.model_fields.items():
        model = sfield.annotation
        title = section
        if typing.get_origin(model) is list:  # [[body]]: a list of tables
            model = typing.get_args(model)[0]
            title = f"[[{section}]]"
        doc = ROLE.sub(r"`\1`", (model.__doc__ or "").strip().splitlines()[0])
        out += [f"### `{title}`", "", doc, ""]
        out += ["| option | default | unit | allowed | description |", "|---|---|---|---|---|"]
        for name, field in model.model_fields.items():
            default = field.get_default(call_default_factory=True)  # [] for drag.path
            out.append(
                f"| `{section}.{name}` | {_code(_default(default))} | "
                f"{_cell(_unit_of(field))} | {_cell(_bounds(field))} | "
                f"{_cell(field.description or '')} |"
            )
        out.append("")
    return "\n".join(out)


# ------------------------------------------------------------------ command line
def cli_tables() -> str:
    """Every ``graindrag`` command with its flags, defaults and help, from the Typer app."""
    import click
    import typer

    from graindrag.cli import app

    group = typer.main.get_command(app)
    out: list[str] = []

    def commands(grp: Any, prefix: str) -> list[tuple[str, Any]]:
        ctx = click.Context(grp)
        found = []
        for name in grp.list_commands(ctx):
            cmd = grp.get_command(ctx, name)
            if hasattr(cmd, "list_commands"):  # a sub-app (graindrag rft ...)
                found += commands(cmd, f"{prefix}{name} ")
            else:
                found.append((f"{prefix}{name}", cmd))
        return found

    for name, cmd in commands(group, ""):
        out += [f"### `graindrag {name}`", "", _cell(cmd.help or "").split("  ")[0], ""]
        out += ["| argument / flag | default | help |", "|---|---|---|"]
        for p in cmd.params:
            if getattr(p, "hidden", False):  # deprecated spellings kept for one release
                continue
            # typer may bundle its own click, so ask the parameter, not isinstance
            if getattr(p, "param_type_name", "") == "argument":
                flag = p.name.upper()
            else:
                flag = ", ".join(p.opts + p.secondary_opts)
            default = "" if p.default in (None, False) or p.required else p.default
            if isinstance(default, (list, tuple)) and not default:
                default = ""
            out.append(f"| `{flag}` | {_cell(default)} | {_cell(getattr(p, 'help', '') or '')} |")
        out.append("")
    return "\n".join(out)


# ------------------------------------------------------------------ result file
@cache
def _tiny_result() -> Any:
    """A tiny real run written to a file and read back (beds come from the bed cache)."""
    import graindrag
    from graindrag.io import read_result

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "tiny.nc"
        graindrag.run(out=path, cache=os.environ.get("GRAINDRAG_CACHE"), **TINY_RUN)
        return read_result(path)


def _attr_key(key: str) -> str:
    from graindrag.experiment import SUMMARY_SERIES

    if key.startswith("config."):
        return "config.<section>.<name>"
    if key.startswith("wall_") and key.endswith(("_mean", "_sem")):
        return "wall_<wall>_<f>_" + key.rsplit("_", 1)[1]
    for series in SUMMARY_SERIES:
        for kind in ("mean", "sem"):
            if key == f"{series}_{kind}":
                return f"<series>_{kind}"
    return key


def result_tables() -> str:
    """Variables (dims, units, meaning) and attributes of a result file, checked both ways."""
    ds = _tiny_result()
    names = list(ds.variables)
    missing = [n for n in names if n not in VARIABLES]
    stale = [n for n in VARIABLES if n not in names]
    keys = {_attr_key(k) for k in ds.attrs}
    missing += [k for k in sorted(keys) if k not in ATTRIBUTES]
    stale += [k for k in ATTRIBUTES if k not in keys]
    if missing or stale:
        raise RuntimeError(
            "docs/hooks/graindrag_docs.py is out of date with the result file: "
            f"undescribed {missing}, no longer written {stale}"
        )
    out = ["| variable | dimensions | units | meaning |", "|---|---|---|---|"]
    for name in names:
        v = ds[name]
        dims = ", ".join(v.dims)
        units = v.attrs.get("units", "")
        extra = f" ({v.attrs['frame']} frame)" if "frame" in v.attrs else ""
        out.append(
            f"| `{name}` | {_cell(dims)} | {_cell(units)} | {_cell(VARIABLES[name] + extra)} |"
        )
    out += ["", "| attribute | units | meaning |", "|---|---|---|"]
    for key, (unit, meaning) in ATTRIBUTES.items():
        out.append(f"| {_code(key)} | {_cell(unit)} | {_cell(meaning)} |")
    sizes = ", ".join(f"{k} = {v}" for k, v in ds.sizes.items())
    out += ["", f"*Generated from a real run of {TINY_RUN['grains']} grains ({sizes}).*"]
    return "\n".join(out)


# ------------------------------------------------------------------ reproduction claims
def _figure_links(figures: str, record: str, base: str) -> str:
    """The paper's figure numbers, each linked to our drawing of it where the record has one."""
    docs = CLAIMS_FILE.parent.parent

    def link(m: re.Match[str]) -> str:
        png = f"{record}/fig{int(m.group(0)):02d}.png"
        return f"[{m.group(0)}]({base}{png})" if (docs / png).is_file() else m.group(0)

    return FIGURE.sub(link, figures)


def claims_markdown(what: str, path: Path | None = None, base: str = "") -> str:
    """Markdown for ``<!-- claims: WHAT -->``: the claim table of a design (``speed``,
    ``depth``), the records' sizes (``records``) or their seed check (``seeds``), from the
    claims file. Links to figures are relative to the docs folder, prefixed by ``base``."""
    import tomllib

    path = path or CLAIMS_FILE
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    records = {r["design"]: r for r in doc["record"]}
    if what == "records":
        out = [
            "| design | runs | seeds | cells | CPU core-hours | files | record | averaged.nc | "
            "runs.csv |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for r in doc["record"]:
            out.append(
                f"| {r['design']} | {r['runs']} | {len(r['seeds'])} | {r['cells']} | "
                f"{r['cpu_core_hours']:.1f} | "
                f"{r['files']} | {r['bytes'] / 1e6:.1f} MB | "
                f"{r['averaged_nc_bytes'] / 1e6:.1f} MB | {r['runs_csv_bytes'] / 1e3:.0f} kB |"
            )
        return "\n".join(out)
    if what == "seeds":
        out = [
            "| design | series | cells | degrees of freedom | seed scatter / time errors | "
            "cells beyond chi²/dof 4 |",
            "|---|---|---|---|---|---|",
        ]
        for r in doc["seed_check"]:
            tail = "; ".join(r.get("tail", []))
            out.append(
                f"| {r['design']} | {r['series']} | {r['cells']} | {r['dof']} | "
                f"{r['scatter_ratio']:.2f} | {r['cells_beyond']}"
                + (f": {_cell(tail)}" if tail else "")
                + " |"
            )
        return "\n".join(out)
    if what not in records:
        raise ValueError(f"<!-- claims: {what} -->: no such design or table in {path.name}")
    record = records[what]["path"].removeprefix("docs/")
    claims = [c for c in doc["claim"] if c["design"] == what]
    out = [
        "| paper's fig. | claim | the paper's value | ours (five-seed record) | verdict |",
        "|---|---|---|---|---|",
    ]
    counts: dict[str, int] = {}
    for c in claims:
        counts[c["verdict"]] = counts.get(c["verdict"], 0) + 1
        verdict = f"**{c['verdict']}**" + (f": {_cell(c['reason'])}" if c["reason"] else "")
        out.append(
            f"| {_figure_links(c['figures'], record, base)} | {_cell(c['claim'])} | "
            f"{_cell(c['paper']) or '-'} | {_cell(c['ours'])} | {verdict} |"
        )
    order = ("reproduced", "partly", "not reproduced", "new")
    ranked = [v for v in order if v in counts] + sorted(set(counts) - set(order))
    tally = ", ".join(f"{counts[v]} {v}" for v in ranked)
    out += ["", f"*{len(claims)} claims: {tally}. Generated from `docs/reproduction/claims.toml`.*"]
    return "\n".join(out)
