"""``graindrag.run``: one drag experiment from flat parameters, in one call."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from ..config import RunConfig
from ..intruder import Outline
from ..measure import Recorder
from ..overrides import config_from_overrides
from .base import BedSource, Progress
from .drag import DragExperiment
from .results import RunResult


def run(
    cfg: RunConfig | None = None,
    *,
    out: str | os.PathLike[str] | None = None,
    cache: str | os.PathLike[str] | None = None,
    progress: Progress | None = None,
    resume: bool = False,
    observers: Sequence[Recorder] = (),
    bed: BedSource | None = None,
    outline: Outline | None = None,
    **overrides: Any,
) -> RunResult:
    """Run one drag experiment: ``graindrag.run(speed="103 cm/s", depth="3.75 cm", ...)``.

    ``overrides`` are flat names (``speed``, ``depth``, ``shape``, ``diameter``, ``grains``,
    ``width``, ``travel``, ``seed``, ``threads``, ``dt``) or ``section.name`` keys, over
    ``cfg``. ``observers``, ``bed`` and ``outline``: see :class:`DragExperiment`.
    """
    cfg = config_from_overrides(cfg, **overrides) if overrides or cfg is None else cfg
    exp = DragExperiment(cfg, cache=cache, progress=progress, observers=observers, bed=bed,
                         outline=outline)  # fmt: skip
    return exp.run(out, resume=resume)
