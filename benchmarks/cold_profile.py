"""Where a cold first run's CPU goes: every numba compilation of one ``dualmm simulate``, per entry point.

    NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/cold_profile.py                 # the default run
    NUMBA_CACHE_DIR=<same> python benchmarks/cold_profile.py --solver qp           # then the first qp run

Runs ``dualmm simulate --no-plots --no-html`` (plus the given arguments) in this process with a
listener on numba's event bus (``numba.core.event``, kind ``numba:compile``) and prints the process
CPU time (``time.process_time``) and, for each outermost compilation (a function compiled from
Python, its callees' compilations inside it), its CPU seconds, the module and function (a generated
loop as ``dualmm_loop_<h>.run``) and the dualmm call that triggered it. On an empty cache the sum is
the cold start's compile time; on a filled one the list is empty (every entry loaded).
"""

from __future__ import annotations

import sys
import tempfile
import time
import traceback
from typing import Any

from numba.core import event


class _Outermost(event.Listener):  # type: ignore[misc]
    """The outermost compilations: (seconds, function, what called it)."""

    def __init__(self) -> None:
        self.depth, self.started, self.caller = 0, 0.0, ""
        self.entries: list[tuple[float, str, str]] = []

    def on_start(self, event: Any) -> None:
        if self.depth == 0:
            self.started = time.process_time()
            frames = [f for f in traceback.extract_stack() if "/dualmm/" in f.filename]
            self.caller = " ← ".join(
                f"{f.filename.rsplit('/dualmm/', 1)[-1]}:{f.lineno}" for f in frames[::-1][:3]
            )
        self.depth += 1

    def on_end(self, event: Any) -> None:
        self.depth -= 1
        if self.depth == 0:
            function = getattr((event.data or {}).get("dispatcher"), "py_func", None)
            name = f"{getattr(function, '__module__', '?')}.{getattr(function, '__qualname__', '?')}"
            self.entries.append((time.process_time() - self.started, name, self.caller))


def main(argv: list[str] | None = None) -> int:
    arguments = list(sys.argv[1:] if argv is None else argv)
    listener = _Outermost()
    event.register("numba:compile", listener)
    from dualmm.cli import main as cli

    with tempfile.TemporaryDirectory(prefix="dualmm-cold-profile-") as out:
        status = cli(["simulate", "--no-plots", "--no-html", "--out", out, *arguments])
    total = time.process_time()
    compiled = sum(seconds for seconds, _, _ in listener.entries)
    print(f"process CPU {total:.2f} s, of which {compiled:.2f} s in {len(listener.entries)} compilations")
    for seconds, name, caller in sorted(listener.entries, reverse=True):
        print(f"  {seconds:6.2f} s  {name}  ({caller})")
    return int(status or 0)


if __name__ == "__main__":
    sys.exit(main())
