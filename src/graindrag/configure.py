"""Deprecated: renamed :mod:`graindrag.overrides` (``configure`` read too much like
:mod:`graindrag.config`). This module re-exports its names for one release."""

from __future__ import annotations

import warnings

from .overrides import (
    ALIASES,
    DEFAULT_OUTPUT_DIR,
    RUN_FLAGS,
    InputError,
    build_config,
    config_from_overrides,
    default_output,
    load_toml,
    nested_from_flat,
    parse_sets,
    parse_value,
    run_file_name,
)

__all__ = [
    "ALIASES",
    "DEFAULT_OUTPUT_DIR",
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

warnings.warn(
    "graindrag.configure is renamed graindrag.overrides; import from there "
    "(graindrag.configure goes in the next release)",
    DeprecationWarning,
    stacklevel=2,
)
