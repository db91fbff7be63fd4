"""A one-line notice on stderr for whatever makes a user wait more than a second (compiling the
loop's kernels on a first run, drawing the figures, writing the replay), so that a terminal
never sits silent. Printed only to a terminal, and only once the second has passed."""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

from .arguments import PROG

__all__ = ["NOTICE_AFTER", "notice"]

NOTICE_AFTER = 1.0
"""Seconds of waiting before the notice is printed."""


@contextmanager
def notice(message: str, *, after: float = NOTICE_AFTER, stream: TextIO | None = None) -> Iterator[None]:
    """Print ``dualmm: MESSAGE ...`` on ``stream`` (default stderr) if the block lasts more than
    ``after`` seconds and ``stream`` is a terminal."""
    stream = sys.stderr if stream is None else stream
    try:
        terminal = stream.isatty()
    except (AttributeError, ValueError):
        terminal = False
    if not terminal:
        yield
        return

    def say() -> None:
        print(f"{PROG}: {message} ...", file=stream, flush=True)

    timer = threading.Timer(after, say)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
