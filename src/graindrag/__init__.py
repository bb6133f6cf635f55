"""graindrag: rigid intruders dragged through 2D granular media (soft-sphere DEM).

``graindrag.run(speed="103 cm/s", depth="3.75 cm", shape="circle", ...)`` runs one drag
experiment; :class:`graindrag.DragExperiment` and :class:`graindrag.RunConfig` give full
control. Bring your own measurement (``observers=[...]``, see :class:`graindrag.Recorder`),
bed (``bed=graindrag.bed_from_arrays(...)`` or ``bed="bed.npz"``) or intruder
(``outline=graindrag.Outline.from_pieces([graindrag.segment(...), graindrag.arc(...)])``);
read results back with :func:`graindrag.read_result`. Heavy modules (Numba kernels) load on
first use.
"""

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING, Any

try:
    __version__ = version("graindrag")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

#: public name -> module that defines it (imported on first use)
_PUBLIC = {
    "run": "experiment",
    "DragExperiment": "experiment",
    "RunResult": "experiment",
    "RunConfig": "config",
    "Simulation": "simulation",
    "read_result": "io",
    "Outline": "intruder",
    "make_outline": "intruder",
    "segment": "intruder",
    "arc": "intruder",
    "ellipse_piece": "intruder",
    "Recorder": "measure",
    "IntruderRecorder": "measure",
    "FlowField": "measure",
    "SnapshotRecorder": "measure",
    "SettledBed": "bed",
    "bed_from_arrays": "bed",
    "load_bed": "bed",
    "save_bed": "bed",
    "InputError": "overrides",
    "register_shape": "shapes",
    "register_mode": "motion",
}

__all__ = [
    "DragExperiment",
    "FlowField",
    "InputError",
    "IntruderRecorder",
    "Outline",
    "Recorder",
    "RunConfig",
    "RunResult",
    "SettledBed",
    "Simulation",
    "SnapshotRecorder",
    "__version__",
    "arc",
    "bed_from_arrays",
    "ellipse_piece",
    "load_bed",
    "make_outline",
    "read_result",
    "register_mode",
    "register_shape",
    "run",
    "save_bed",
    "segment",
]

if TYPE_CHECKING:
    from .bed import SettledBed, bed_from_arrays, load_bed, save_bed
    from .config import RunConfig
    from .experiment import DragExperiment, RunResult, run
    from .intruder import Outline, arc, ellipse_piece, make_outline, segment
    from .io import read_result
    from .measure import FlowField, IntruderRecorder, Recorder, SnapshotRecorder
    from .motion import register_mode
    from .overrides import InputError
    from .shapes import register_shape
    from .simulation import Simulation


def __getattr__(name: str) -> Any:
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'graindrag' has no attribute {name!r}")
    return getattr(import_module(f".{module}", __name__), name)


def __dir__() -> list[str]:
    return __all__
