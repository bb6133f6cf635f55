"""Experiments: one protocol (drag, impact) run end to end, bed -> intruder -> step loop ->
measurements -> result file.

- :mod:`~graindrag.experiment.base`: :class:`Experiment`, what every protocol shares (bed,
  Simulation, recorders, the step loop with checkpoints and signals, the result file);
- :mod:`~graindrag.experiment.drag`: :class:`DragExperiment`, the drag protocol (see there
  for the path, the drag and lift and the averages); :mod:`graindrag.impact` the impact one;
- :mod:`~graindrag.experiment.planning`: the time step and the drag's schedules;
- :mod:`~graindrag.experiment.loop`: checkpoints, signals, clocks;
- :mod:`~graindrag.experiment.results`: the summary, the file's attributes, derived measures;
- :mod:`~graindrag.experiment.facade`: :func:`run`, a drag run in one call.
"""

from __future__ import annotations

from ..motion import motion_axes
from ..overrides import config_from_overrides
from .base import BedSource, Experiment, Progress, outline_from_config
from .drag import DragExperiment
from .facade import run
from .loop import RunInterrupted, StopRun, checkpoint_progress
from .planning import check_path_depth, drag_dt, dt_speed, snapshot_samples, step_dt
from .results import (
    DRAG_SUMMARY_KEYS,
    SUMMARY_SERIES,
    RunResult,
    free_measures,
    mean_sem,
    project_forces,
    result_attrs,
    summary_from_attrs,
)

__all__ = [
    "DRAG_SUMMARY_KEYS",
    "SUMMARY_SERIES",
    "BedSource",
    "DragExperiment",
    "Experiment",
    "Progress",
    "RunInterrupted",
    "RunResult",
    "StopRun",
    "check_path_depth",
    "checkpoint_progress",
    "config_from_overrides",
    "drag_dt",
    "dt_speed",
    "free_measures",
    "mean_sem",
    "motion_axes",
    "outline_from_config",
    "project_forces",
    "result_attrs",
    "run",
    "snapshot_samples",
    "step_dt",
    "summary_from_attrs",
]
