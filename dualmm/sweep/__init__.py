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

from .command import DESCRIPTION, HELP, add_arguments, grid_from_args, run
from .grid import RunSpec, SweepGrid
from .task import METRICS, convergence_time, run_one

__all__ = [
    "DESCRIPTION",
    "HELP",
    "METRICS",
    "RunSpec",
    "SweepGrid",
    "add_arguments",
    "convergence_time",
    "grid_from_args",
    "run",
    "run_one",
]
