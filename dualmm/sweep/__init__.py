"""Parameter sweeps and Monte Carlo studies of the closed loop, on one machine or a Dask cluster.

- :mod:`~dualmm.sweep.grid`: the axes (:class:`SweepGrid`), their checks, the runs (:class:`RunSpec`).
- :mod:`~dualmm.sweep.task`: one run → one row (:func:`run_one`).
- :mod:`~dualmm.sweep.batches`: runs grouped into Dask tasks of ~0.5 s of work (:func:`run_batch`).
- :mod:`~dualmm.sweep.execute`: the tasks on a local or external Dask cluster (:func:`execute`).
- :mod:`~dualmm.sweep.local_worker`: the preload of the local cluster's workers (Ctrl-C, robot).
- :mod:`~dualmm.sweep.output`: the table, the heat map, ``summary.json``.
- :mod:`~dualmm.sweep.command`: ``dualmm sweep`` (:func:`add_arguments`, :func:`run`).

Dask is imported only when a sweep executes (the ``sweep`` extra: ``pip install 'dualmm[sweep]'``).
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {  # name → the module defining it, imported on first use (PEP 562): the ``sweep``
    # parser (dualmm.sweep.command) stays light, the runs import the library when they start
    "DESCRIPTION": "command",
    "HELP": "command",
    "add_arguments": "command",
    "grid_from_args": "command",
    "run": "command",
    "RunSpec": "grid",
    "SweepGrid": "grid",
    "METRICS": "metrics",
    "convergence_time": "task",
    "run_one": "task",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
