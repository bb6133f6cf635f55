"""Unit-aware inputs: strings such as ``"10.3 cm/s"`` become SI floats at the edges.

Plain numbers are taken as SI. A string without a unit is a plain number. A unit of the
wrong dimension (``"3 cm"`` for a speed, or ``"1 circle"``, an angle, for a length) is an error
naming the expected dimension.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import pint


@lru_cache(maxsize=1)
def registry() -> pint.UnitRegistry:
    """The shared pint registry (built once: it is slow to construct)."""
    return pint.UnitRegistry()


def to_si(value: Any, unit: str) -> Any:
    """Convert ``value`` (number, numeric string or quantity string) to a float in ``unit``.

    Non-string values are returned unchanged so that pydantic's own type checks apply.
    """
    if isinstance(value, bool):
        raise ValueError(f"expected a quantity in {unit}, got the boolean {value!r}")
    if not isinstance(value, str):
        return value
    text = value.strip()
    try:
        return float(text)
    except ValueError:
        pass
    ureg = registry()
    try:
        quantity: Any = ureg.Quantity(text)
    except Exception as exc:  # pint raises several types for unparsable text
        raise ValueError(f"cannot read {value!r} as a quantity in {unit}: {exc}") from None
    target = ureg.Unit(unit)
    if quantity.units == ureg.dimensionless:  # no unit at all: a plain expression ("2 * 3")
        return float(quantity.magnitude)
    # a unit pint calls dimensionless (an angle such as "1 circle", "%") is not a length
    if quantity.dimensionality != target.dimensionality:
        raise ValueError(
            f"{value!r} has dimension {quantity.dimensionality}, expected {unit} "
            f"({target.dimensionality})"
        )
    return float(quantity.to(target).magnitude)
