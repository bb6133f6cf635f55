"""Resistive force theory (RFT) from the DEM: calibrate plate stresses, predict any shape.

``predict(outline, depth, velocity, table)`` integrates the RFT stresses over the exact
outline; ``calibrate(...)`` runs plate drags on a (beta, gamma) grid through the study
machinery and fits Li, Zhang & Goldman's Fourier coefficients. Conventions: :mod:`.model`.
"""

from __future__ import annotations

from .calibration import calibrate
from .integrate import elements, generic_table, predict
from .model import GENERIC, NAMES, alpha_xy
from .validate import validate

__all__ = [
    "GENERIC",
    "NAMES",
    "alpha_xy",
    "calibrate",
    "elements",
    "generic_table",
    "predict",
    "validate",
]
