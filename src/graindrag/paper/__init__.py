"""The paper: Potiguar & Ding, PRE 88, 012204 (2013), reproduced with :mod:`graindrag.study`.

* :mod:`graindrag.paper.presets`: its two designs, ``paper-speed`` and ``paper-depth``, at
  full and quick scale.
* :mod:`graindrag.paper.figures`: its Figs. 2-25 from a study directory or compact record
  (drawn by :mod:`~.figures_speed`, :mod:`~.figures_depth` and :mod:`~.figures_runs`).

The study machinery (:mod:`graindrag.study`) knows nothing of the paper: it imports this
package on its first preset lookup (:data:`graindrag.study.spec.PLUGIN_MODULES`), which
registers the presets and the runs the paper's single-run figures read (those a compact
record keeps). Matplotlib loads with the figures only.
"""

from __future__ import annotations

from collections.abc import Sequence

import xarray as xr

from ..study.record import register_run_picker
from . import presets  # registers the presets

__all__ = ["presets"]


def _runs_the_figures_read(ds: xr.Dataset, avg: xr.Dataset) -> Sequence[str]:
    """The runs Figs. 2, 15, 16 and 19 draw (:func:`graindrag.paper.figures.runs_read`)."""
    from .figures import runs_read

    return runs_read(ds, avg)


register_run_picker(_runs_the_figures_read)
