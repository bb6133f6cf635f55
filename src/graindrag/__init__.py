"""graindrag: rigid intruders dragged through 2D granular media (soft-sphere DEM)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("graindrag")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
