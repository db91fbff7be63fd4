"""``python -m dualmm`` interrupted while code that ``exec`` or ``eval`` ran from a string is running
(a namedtuple's or a dataclass's methods made at import, typing's forward references: the write
phase imports matplotlib) ends with the status the command returned, 130, not killed by SIGINT.

CPython records a KeyboardInterrupt that leaves such code as unhandled even when the command
catches it, and under ``python -m`` the interpreter then ends by killing itself with SIGINT
(:func:`dualmm.cli.signals.interrupts` clears that record). A ``sitecustomize`` module on the
child's path makes the interruption land there at once: the command's parser is built after a
string of code that signals the process itself.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from cli_process import ROOT

INTERRUPTED_IN_EXEC = textwrap.dedent(
    """
    import dualmm.cli

    build_parser = dualmm.cli.build_parser


    def interrupted_build_parser(*args, **kwargs):
        # SIGINT to this process; its handler raises KeyboardInterrupt inside the exec'd loop
        exec("import os, signal\\nos.kill(os.getpid(), signal.SIGINT)\\nfor _ in range(10**8): pass")
        return build_parser(*args, **kwargs)


    dualmm.cli.build_parser = interrupted_build_parser
    """
)


def _dualmm(tmp_path: Path, *args: str, interrupted: bool) -> subprocess.CompletedProcess[str]:
    paths = [str(ROOT), os.environ.get("PYTHONPATH", "")]
    if interrupted:
        (tmp_path / "sitecustomize.py").write_text(INTERRUPTED_IN_EXEC)
        paths.insert(0, str(tmp_path))
    return subprocess.run(
        [sys.executable, "-m", "dualmm", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(paths)},
    )


@pytest.mark.parametrize("command", [("--version",), ("simulate", "--help")])
def test_an_interrupt_inside_exec_of_a_string_ends_with_status_130(tmp_path, command):
    run = _dualmm(tmp_path, *command, interrupted=True)
    assert run.returncode == 130, (run.returncode, run.stderr)  # -2: killed by SIGINT at exit
    assert run.stderr == "dualmm: interrupted\n"
    assert run.stdout == ""


def test_the_same_command_uninterrupted_ends_with_0(tmp_path):
    run = _dualmm(tmp_path, "--version", interrupted=False)
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("dualmm ")
