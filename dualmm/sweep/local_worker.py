"""Set-up of the embedded cluster's worker processes (a Dask preload, run once per worker).

Ctrl-C in a terminal reaches every process of the foreground group: the workers ignore it and
leave it to the client, which cancels the runs and closes the cluster — one clean exit instead
of a traceback per worker. The workers do not print the compile notice (their stderr is the sweep's;
the progress bar covers the first compilation). The robot is loaded before the first task arrives.
"""

from __future__ import annotations

import signal
import threading
from typing import Any

from ..loop.generated import quiet_compiling
from .task import worker_robot

__all__ = ["dask_setup"]


def dask_setup(worker: Any) -> None:
    """Called by Dask in each worker process as it starts (``preload=["dualmm.sweep.local_worker"]``)."""
    if threading.current_thread() is threading.main_thread():  # signal handlers: main thread only
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    quiet_compiling()
    worker_robot()
