"""What the suite compiles, test by test: a pytest plugin, on when ``DUALMM_COMPILE_REPORT`` names a
file (``DUALMM_COMPILE_REPORT=compiles.jsonl python -m pytest``; tests/conftest.py loads it).

numba announces every compilation on its event bus (``numba.core.event``, kind ``numba:compile``);
the plugin times the outermost ones (process CPU, ``time.process_time``, so nested compilations of
callees count once, in their caller) and appends one JSON line per test that compiled something:
the test's node id and, per compiled function, its module and name (a generated loop's first
docstring line: its stages), the argument types and the CPU seconds. Each xdist worker appends to
the same file (one ``write`` a line). ``benchmarks/suite_compiles.py`` summarises the file.
"""

from __future__ import annotations

import json
import os
import sys
import time
from typing import Any

import pytest

ENVIRONMENT_VARIABLE = "DUALMM_COMPILE_REPORT"


class _Recorder:
    """The outermost numba compilations since the last :meth:`take`."""

    def __init__(self) -> None:
        self.depth = 0
        self.started = 0.0
        self.entries: list[dict[str, Any]] = []

    def on_start(self, event: Any) -> None:
        if self.depth == 0:
            self.started = time.process_time()
        self.depth += 1

    def on_end(self, event: Any) -> None:
        self.depth -= 1
        if self.depth:
            return
        data = event.data or {}
        function = getattr(data.get("dispatcher"), "py_func", None)
        module = getattr(function, "__module__", "?")
        name = getattr(function, "__qualname__", "?")
        if module.startswith("dualmm_loop_"):
            doc = (sys.modules[module].__doc__ or "").strip().splitlines()
            name = next((line for line in doc if line.startswith("Stages:")), name)
        self.entries.append(
            {
                "module": module,
                "function": name,
                "arguments": str(data.get("args"))[:200],
                "cpu_s": round(time.process_time() - self.started, 4),
            }
        )

    def take(self) -> list[dict[str, Any]]:
        entries, self.entries = self.entries, []
        return entries


def pytest_configure(config: pytest.Config) -> None:
    path = os.environ.get(ENVIRONMENT_VARIABLE, "")
    if not path:
        return
    from numba.core import event

    recorder = _Recorder()

    class Listener(event.Listener):  # type: ignore[misc]
        def on_start(self, event: Any) -> None:
            recorder.on_start(event)

        def on_end(self, event: Any) -> None:
            recorder.on_end(event)

    event.register("numba:compile", Listener())
    config.pluginmanager.register(_Writer(recorder, path), "dualmm_compile_report")


class _Writer:
    """Appends the compilations of each test (setup, call and teardown) to the report file."""

    def __init__(self, recorder: _Recorder, path: str) -> None:
        self.recorder, self.path = recorder, path

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_protocol(self, item: pytest.Item, nextitem: pytest.Item | None) -> Any:
        self.recorder.take()  # what compiled between tests (collection, a previous teardown)
        started = time.process_time()
        yield
        entries = self.recorder.take()
        if entries:
            line = {
                "test": item.nodeid,
                "worker": os.environ.get("PYTEST_XDIST_WORKER", "main"),
                "test_cpu_s": round(time.process_time() - started, 4),
                "compiled": entries,
            }
            with open(self.path, "a", encoding="utf-8") as report:
                report.write(json.dumps(line) + "\n")
