"""Building a :class:`~graindrag.config.RunConfig` from flat names: the one place for it.

The command line (``graindrag run``, ``graindrag sweep``), study files and
:func:`graindrag.run` all name parameters the same way: a short alias for the common ones
(``speed``, ``depth``, ``shape`` ... see :data:`ALIASES`) or a dotted ``section.name`` key for
any field of :class:`~graindrag.config.RunConfig`. Values may carry units. This module sits
below both :mod:`graindrag.cli` and :mod:`graindrag.study` (it imports neither), so they
share one alias table, one set of error messages and one file-naming rule.

It was ``graindrag.configure`` (a name too close to :mod:`graindrag.config`); that module
re-exports these names, with a DeprecationWarning, for one release.
"""

from __future__ import annotations

import difflib
import json
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from .config import RunConfig, validation_message

__all__ = [
    "ALIASES",
    "RUN_FLAGS",
    "InputError",
    "build_config",
    "config_from_overrides",
    "default_output",
    "load_toml",
    "nested_from_flat",
    "parse_sets",
    "parse_value",
    "run_file_name",
]

#: The flags of ``graindrag run`` that set a config value (in the order of ``--help``).
RUN_FLAGS = (
    "shape", "diameter", "speed", "depth", "grains", "width", "travel", "seed", "threads", "dt",
    "far_field", "backend", "material",
)  # fmt: skip
#: Short names and the ``section.name`` keys they stand for.
ALIASES: dict[str, str] = {
    "shape": "intruder.shape",
    "diameter": "intruder.diameter",
    "speed": "drag.speed",
    "depth": "drag.depth",
    "travel": "drag.travel",
    "start_x": "drag.start_x",
    "grains": "bed.grains",
    "seed": "bed.seed",
    "width": "container.width",
    "threads": "numerics.threads",
    "dt": "numerics.dt",
    "far_field": "numerics.far_field",
    "backend": "numerics.backend",
    "material": "contact.material",
    # motion modes (graindrag.motion)
    "motion": "drag.motion",
    "force": "drag.force",
    "spring_k": "drag.spring_k",
    "launch_velocity": "drag.launch_velocity",
    "gravity_on_intruder": "drag.gravity_on_intruder",
    "lock": "drag.lock",
    "spin": "drag.spin",
}
#: Where ``graindrag run`` writes when no ``--out`` is given.
DEFAULT_OUTPUT_DIR = Path("graindrag-out")


class InputError(ValueError):
    """Bad input from the command line, a config file or a flat-name override."""


def _suggest(name: str, options: list[str]) -> str:
    close = difflib.get_close_matches(name, options, n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _section_fields(section: str) -> list[str]:
    model = RunConfig.model_fields[section].annotation
    return list(model.model_fields)  # type: ignore[union-attr]


#: Sections that are lists of tables (``[[body]]``), not name = value tables.
LIST_SECTIONS = ("body",)


def nested_from_flat(flat: Mapping[str, Any], origin: str) -> dict[str, Any]:
    """Turn run-flag names and dotted keys into RunConfig sections, checking every name."""
    sections = list(RunConfig.model_fields)
    out: dict[str, dict[str, Any]] = {}
    for key, value in flat.items():
        dotted = ALIASES.get(key, key)
        if dotted in LIST_SECTIONS:  # [[body]]: a list of tables, taken whole
            out[dotted] = value
            continue
        if "." not in dotted:
            raise InputError(
                f"unknown key {key!r} in {origin}{_suggest(key, list(ALIASES) + sections)}"
            )
        section, name = dotted.split(".", 1)
        if section not in sections:
            raise InputError(
                f"unknown section {section!r} in {origin}{_suggest(section, sections)}"
            )
        fields = _section_fields(section)
        if name not in fields:
            raise InputError(f"unknown key {section}.{name} in {origin}{_suggest(name, fields)}")
        out.setdefault(section, {})[name] = value
    return out


def load_toml(path: Path) -> dict[str, Any]:
    """Flat ``name -> value`` mapping from a TOML file (tables become dotted names)."""
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"config file {path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"config file {path} is not valid TOML: {exc}") from None
    flat: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            for sub, v in value.items():
                flat[f"{key}.{sub}"] = v
        else:
            flat[key] = value
    return flat


def parse_value(key: str, text: str) -> Any:
    """A ``--set`` value: a list when it starts with ``[`` (TOML/JSON syntax), else the text.

    ``"[[0,0],[0.01,0],[0,0.01]]"`` and ``'["3 mm", "3.4 mm"]'`` become lists; scalars stay
    strings, which the config reads with their units.
    """
    text = text.strip()
    if not text.startswith("["):
        return text
    try:
        return tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError:
        pass
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        raise InputError(
            f"--set {key}: cannot read {text!r} as a list; write it in TOML/JSON syntax, "
            'e.g. [[0,0],[0.01,0],[0,0.01]] or ["3 mm","3.4 mm"]'
        ) from None


def parse_sets(items: list[str] | None) -> dict[str, Any]:
    """``["section.name=value", ...]`` -> ``{"section.name": value}`` (lists parsed)."""
    out: dict[str, Any] = {}
    for item in items or []:
        if "=" not in item:
            raise InputError(f"--set needs section.name=value, got {item!r}")
        key, value = item.split("=", 1)
        out[key.strip()] = parse_value(key.strip(), value)
    return out


def build_config(
    flat: Mapping[str, Any],
    origin: str = "the command line",
    base: RunConfig | None = None,
) -> RunConfig:
    """Validated RunConfig from flat names over ``base`` (defaults if None), or InputError
    with every problem on one line each."""
    nested = nested_from_flat(flat, origin)
    material = nested.get("contact", {}).get("material")
    if base is not None and material is not None and material != base.contact.material:
        raise InputError(
            f"contact.material={material!r} in {origin} cannot change the material of a built "
            f"configuration ({base.contact.material!r}): a material fills only the values an "
            "input leaves out, so build the configuration anew with it"
        )
    data: dict[str, Any] = base.model_dump() if base is not None else {}
    for section, values in nested.items():
        if section in LIST_SECTIONS:
            data[section] = values
        else:
            data.setdefault(section, {}).update(values)
    try:
        return RunConfig.model_validate(data)
    except ValidationError as exc:
        raise InputError(validation_message(exc)) from None


def config_from_overrides(base: RunConfig | None = None, **overrides: Any) -> RunConfig:
    """A RunConfig from flat names (``speed``, ``depth``, ``shape``, ``grains``, ``width``,
    ``travel``, ``seed``, ``threads``, ...) or dotted ``section.name`` keys over ``base``;
    ``None`` values are ignored. Raises :class:`InputError` (a ValueError)."""
    given = {k: v for k, v in overrides.items() if v is not None}
    return build_config(given, "the run parameters", base)


def run_file_name(shape: str, speed: float, depth: float, seed: int) -> str:
    """``<shape>-V<cm/s>-D<cm>-s<seed>.nc``: the one naming rule of runs and study runs."""
    return f"{shape}-V{speed * 100:g}-D{depth * 100:g}-s{seed}.nc"


def default_output(cfg: RunConfig) -> Path:
    """``graindrag-out/<shape>-V<cm/s>-D<cm>-s<seed>.nc``."""
    name = run_file_name(cfg.intruder.shape, cfg.drag.speed, cfg.drag.depth, cfg.bed.seed)
    return DEFAULT_OUTPUT_DIR / name
