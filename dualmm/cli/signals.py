"""Ctrl-C and SIGTERM while a command runs: each phase of a command is interrupted once.

While :func:`interrupts` is active, SIGINT raises :class:`KeyboardInterrupt` and SIGTERM
:class:`~dualmm.cli.arguments.Terminated` (a KeyboardInterrupt), the first time only: signals that
follow are remembered, not raised, so a Ctrl-C storm cannot interrupt the code that handles the
first one (no traceback, no death by signal halfway through writing). :func:`rearm` lets the next
phase be interrupted again (``simulate``: a Ctrl-C stops the loop, a second one stops the writing of
the steps done, which then leaves the output folder as it was).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from .arguments import Terminated

__all__ = ["interrupts", "last_signal", "rearm"]


class _State:
    armed = True
    last: int | None = None


def _handler(signum: int, frame: Any) -> None:
    _State.last = signum
    if not _State.armed:
        return
    _State.armed = False
    raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def rearm() -> None:
    """Let the next SIGINT or SIGTERM interrupt again."""
    _State.armed = True


def last_signal() -> int | None:
    """The last SIGINT or SIGTERM received while :func:`interrupts` was active (None: none)."""
    return _State.last


@contextmanager
def interrupts(*, last: bool = False) -> Iterator[None]:
    """Handle SIGINT and SIGTERM as the module docstring says until the block ends; a no-op
    outside the main thread.

    Args:
        last: the block is the whole program (the ``dualmm`` command): after it, SIGINT and
            SIGTERM are ignored while the process exits (a late Ctrl-C would otherwise kill it by
            the signal, its status lost); else the previous handlers are restored.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _State.armed, _State.last = True, None
    previous = {signum: signal.signal(signum, _handler) for signum in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, signal.SIG_IGN if last else handler)
        if _State.last is not None:  # the command handled it: not an unhandled KeyboardInterrupt
            _forget_unhandled_interrupt()


def _forget_unhandled_interrupt() -> None:
    """Clear CPython's record of an unhandled KeyboardInterrupt.

    CPython marks a KeyboardInterrupt that leaves code ``exec`` or ``eval`` ran from a string (a
    namedtuple's or a dataclass's methods made at import, typing's forward references) as
    unhandled even when a caller catches it (``run_eval_code_obj`` in Python/pythonrun.c); a
    program run as ``python -m`` then ends by killing itself with SIGINT (status −2, not the 130
    or 143 the command returned: ``tests/test_output_signals.py`` saw it once, a Ctrl-C in the
    write phase, which imports matplotlib). Each such evaluation starts by clearing the mark, and
    an empty string does nothing else.
    """
    exec("")
