"""Figures, one family a file; every function returns a :class:`matplotlib.figure.Figure` built
without pyplot.

- ``paper.py``: the paper's Figs. 3–8 of one run, the wheel speeds, the plant's records, and the
  registries :data:`FIGURES`, :data:`GENERIC_FIGURES`, :data:`PLANT_FIGURES` that
  :func:`save_figures` writes.
- ``analysis.py``: the analysis of :mod:`dualmm.analysis` (Jacobian checks, singular sets, the
  contraction e(k+1) = W e(k), solver comparisons, the platform/arm split).
- ``plant_comparison.py``: one scenario on several plants (:mod:`dualmm.results.plant_comparison`).

Every public name of these files is importable from ``dualmm.plots``.
"""

from __future__ import annotations

from . import analysis as _analysis
from . import paper as _paper
from . import plant_comparison as _plant_comparison
from .analysis import *  # noqa: F403
from .paper import *  # noqa: F403
from .plant_comparison import *  # noqa: F403

__all__ = []
__all__ += _paper.__all__
__all__ += _analysis.__all__
__all__ += _plant_comparison.__all__
