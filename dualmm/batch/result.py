"""The table of a batch of runs: one row per run, plus the full series of the runs asked for."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["STOP_CODES", "STOP_REASONS", "BatchResult"]

STOP_REASONS = {
    0: "",
    1: "singular_formation",
    2: "singular_jacobian",
    3: "not_finite_command",
    4: "not_finite_state",
    5: "host_step_needed",
    6: "infeasible",
    7: "stopped_on_host",
}
"""The composed loop's codes (:data:`dualmm.loop.stages.CODES`; 5 its HOST, a run the engine then
runs again through ``simulate``, :mod:`dualmm.batch.host_runs`) as the table's ``reason``, and those
of a run ``simulate`` stopped (6, 7)."""

STOP_CODES = {
    "SingularFormationError": 1,
    "SingularTaskError": 2,
    "NonFinite": 3,
    "InvalidArrayError": 4,
    "InfeasibleProblemError": 6,
    "DualmmError": 7,
}
"""The code of a run ``simulate`` stopped, by the error its ``reason`` names (any other: 7)."""


@dataclass
class BatchResult:
    """N runs of one composition (:func:`dualmm.batch.simulate_batch`).

    Attributes:
        columns: name → (N,) array, one row per run, in run order: ``run``, ``status``
            ("completed" or "stopped"), ``reason`` (:data:`STOP_REASONS`), ``steps`` (steps done),
            the run's parameters (``period``, ``delay_steps``, ``seed``, ``stuck_index``, ``gain_<row>``,
            ``noise_<row>``, the actuator columns), ``final_error_<row>`` and ``max_error_<row>``
            (|e| in the row's unit), ``max_law_residual`` (max |e_i(k+1) − w_i e_i(k)|),
            ``max_joint_speed_ratio`` and ``max_wheel_speed_ratio`` (|speed| / limit),
            ``max_joint_position_violation`` [rad or m], ``limits_respected``,
            ``error_second_quarter`` and ``error_last_quarter`` (max_i |e_i| over those steps) and
            ``error_growth``, their ratio per period ((late/early)^(1/Δk): < 1 a converging run),
            ``initial_error`` (max_i |e_i(0)|) and ``converged`` (completed, and the last quarter's
            error ≤ :data:`~dualmm.batch.columns.CONVERGED` × the initial one), ``daqp_steps`` (the
            steps the qp solver's daqp solved, status "constrained"; 0 without qp) and ``host_step``
            (the step the compiled loop handed to the host, the run then run again through
            ``simulate``, :mod:`dualmm.batch.host_runs`; −1 for the others).
        series: run index → {"t", "q", "v", "h", "hd", "e"} (K, ·) for the runs kept (with a model
            mismatch also "h_true", "e_true": the true task value and error; h, e the controller's).
        steps: simulated steps in all (every run's steps done).
        wall_time: the engine's time [s] (the compiled calls and the host's noise draws; the first
            call's compilation or cache load left out).
        threads: the threads the runs were spread over.
    """

    columns: dict[str, npt.NDArray[Any]]
    series: dict[int, dict[str, npt.NDArray[np.float64]]] = field(default_factory=dict)
    steps: int = 0
    wall_time: float = 0.0
    threads: int = 1

    def __len__(self) -> int:
        return int(self.columns["run"].shape[0])

    @property
    def steps_per_second(self) -> float:
        """Simulated steps per second of the engine's wall time."""
        return self.steps / self.wall_time if self.wall_time > 0 else float("nan")

    def to_pandas(self) -> Any:
        """The table as a ``pandas.DataFrame`` (one row per run)."""
        import pandas as pd

        return pd.DataFrame(self.columns)

    def to_arrow(self) -> Any:
        """The table as a ``pyarrow.Table``."""
        import pyarrow as pa

        return pa.table(self.columns)

    def write_parquet(self, path: Any) -> None:
        """The table to a Parquet file (pyarrow)."""
        import pyarrow.parquet as pq

        pq.write_table(self.to_arrow(), path)

    def summary(self) -> dict[str, Any]:
        """runs, steps, wall_time, steps_per_second, threads, completed, stopped (JSON-ready)."""
        completed = int(np.sum(self.columns["status"] == "completed"))
        return {
            "runs": len(self),
            "steps": int(self.steps),
            "wall_time": float(self.wall_time),
            "steps_per_second": float(self.steps_per_second),
            "threads": int(self.threads),
            "completed": completed,
            "stopped": len(self) - completed,
        }
