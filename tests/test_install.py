"""A fresh install that always works: the README's two set-up commands, in either order, in a
throw-away venv, with runs from outside the repository; and the numba cache never in the package."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # fresh venvs and pip installs

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def _run(command: list[str], cwd: Path, env: dict[str, str], timeout: float = 600) -> str:
    process = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert process.returncode == 0, (
        f"{' '.join(command)} exited {process.returncode}:\n{process.stderr[-3000:]}"
    )
    return process.stdout


def _checkout_copy(destination: Path) -> Path:
    """The checkout's files (no .git, venvs or caches), as a fresh clone has them."""
    ignore = shutil.ignore_patterns(".git", ".venv", "__pycache__", "*.egg-info", "build", "out", ".*_cache")
    shutil.copytree(ROOT, destination, ignore=ignore)
    return destination


PIP_INSTALL = ("-m", "pip", "install", "-q", "--no-compile")
"""The README's ``pip install -q``, without byte-compiling every installed module of every dependency
(pip's own step, a third of its CPU here: Python compiles what is imported as it imports it)."""


def _compiled_kernels(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.suffix in (".nbi", ".nbc"))


@pytest.mark.slow
def test_readme_set_up_commands_work_in_either_order_from_a_fresh_venv(tmp_path):
    checkout = _checkout_copy(tmp_path / "dualmm")
    venv, outside = tmp_path / "venv", tmp_path / "elsewhere"
    outside.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR", "VIRTUAL_ENV")}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    python, dualmm = venv / "bin" / "python", venv / "bin" / "dualmm"
    _run([sys.executable, "-m", "venv", str(venv)], tmp_path, env)
    site = Path(
        _run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], outside, env
        ).strip()
    )

    # the main job: pip install . then dualmm simulate
    _run([str(python), *PIP_INSTALL, str(checkout)], tmp_path, env)
    _run([str(dualmm), "simulate", "--out", str(outside / "out1"), "--no-html"], outside, env)
    assert (outside / "out1" / "result.npz").is_file()
    assert _compiled_kernels(site / "dualmm") == []  # nothing left inside the installed package
    assert _compiled_kernels(tmp_path / "cache" / "dualmm" / "numba")

    # the test command's install on top of it: editable, with the dev extra
    _run([str(python), *PIP_INSTALL, "-e", f"{checkout}[dev]"], tmp_path, env)
    assert not (site / "dualmm").exists()  # no leftover folder to shadow the editable package
    location = _run(
        [str(python), "-c", "import dualmm; print(dualmm.__file__, dualmm.load_robot)"], outside, env
    )
    assert location.startswith(str(checkout / "dualmm" / "__init__.py"))
    _run([str(dualmm), "simulate", "--out", str(outside / "out2"), "--no-html", "--no-plots"], outside, env)
    code, expected = re.search(
        r"```python\n(.*?)```\n\n```text\n(.*?)```", README.read_text(), re.DOTALL
    ).groups()
    assert _run([str(python), "-c", code], outside, env) == expected

    # and back: the main job's install again over the editable one, then a replay of the first run
    _run([str(python), *PIP_INSTALL, str(checkout)], tmp_path, env)
    _run([str(dualmm), "view", str(outside / "out1"), "--html", str(outside / "replay.html")], outside, env)
    assert _compiled_kernels(site / "dualmm") == []


def test_numba_cache_goes_to_the_user_cache_folder_unless_set(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path / "xdg")
    env["PYTHONPATH"] = str(ROOT)
    script = "import numba, dualmm.core.compile; print(numba.config.CACHE_DIR)"  # numba imported first
    default = _run([sys.executable, "-c", script], tmp_path, env).strip()
    assert default == str(tmp_path / "xdg" / "dualmm" / "numba")
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")
    assert _run([sys.executable, "-c", script], tmp_path, env).strip() == str(tmp_path / "mine")
