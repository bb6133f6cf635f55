"""graindrag: rigid intruders dragged through 2D granular media (soft-sphere DEM).

``graindrag.run(speed="103 cm/s", depth="3.75 cm", shape="circle", ...)`` runs one drag
experiment; :class:`graindrag.DragExperiment` and :class:`graindrag.RunConfig` give full
control. Heavy modules (Numba kernels) load on first use.
"""

from importlib.metadata import PackageNotFoundError, version
from typing import Any

try:
    __version__ = version("graindrag")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = ["DragExperiment", "RunConfig", "RunResult", "Simulation", "__version__", "run"]


def __getattr__(name: str) -> Any:
    if name in ("run", "DragExperiment", "RunResult"):
        from . import experiment

        return getattr(experiment, name)
    if name == "RunConfig":
        from .config import RunConfig

        return RunConfig
    if name == "Simulation":
        from .simulation import Simulation

        return Simulation
    raise AttributeError(f"module 'graindrag' has no attribute {name!r}")
