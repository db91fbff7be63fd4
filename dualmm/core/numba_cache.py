"""Where numba caches the compiled kernels: a per-user folder, never inside the installed package.

numba's default (``cache=True`` without ``NUMBA_CACHE_DIR``) writes ``*.nbi``/``*.nbc`` files into
``dualmm/__pycache__`` beside the source. In a non-editable install that folder is inside
``site-packages``; ``pip uninstall`` does not know those files, leaves the folder behind, and a
later editable install is then shadowed by it (an empty namespace package ``dualmm``). So, unless
the user set ``NUMBA_CACHE_DIR``, the cache goes to

    $XDG_CACHE_HOME/dualmm/numba          (Linux, when XDG_CACHE_HOME is set)
    ~/.cache/dualmm/numba                 (Linux and other POSIX)
    ~/Library/Caches/dualmm/numba         (macOS)
    %LOCALAPPDATA%\\dualmm\\cache\\numba      (Windows)

or, if that folder cannot be created, to ``<temp>/dualmm-numba-<user>``. Inside it dualmm's kernels
keep one sub-folder a module and source, ``dualmm_kernels/<module>/<stamp>``
(:mod:`dualmm.core.compile`): installs of the same source share it, a different source has its own.
The generated loops go to ``dualmm_loops`` (:mod:`dualmm.loop.generated`).

:func:`configure` must run before numba compiles (or loads) any dualmm kernel: importing this
module runs it, and ``dualmm/__init__`` imports it first. numba reads the variable when
``numba.core.config`` is first imported; when numba was imported earlier (by the user's own code),
``numba.core.config.CACHE_DIR`` is set directly, which the kernels' cache locator reads when each
``@njit(cache=True)`` function is decorated.
"""

from __future__ import annotations

import getpass
import os
import sys
import tempfile
from pathlib import Path

__all__ = ["ENVIRONMENT_VARIABLE", "cache_dir", "configure", "user_cache_dir"]

ENVIRONMENT_VARIABLE = "NUMBA_CACHE_DIR"


def user_cache_dir() -> Path:
    """dualmm's per-user cache folder (not created): the compiled kernels, URDFs of saved runs."""
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
        return base / "dualmm" / "cache"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "dualmm"
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    base = Path(xdg) if os.path.isabs(xdg) else Path.home() / ".cache"  # XDG: relative paths are invalid
    return base / "dualmm"


def cache_dir() -> Path:
    """The per-user folder for dualmm's compiled kernels (not created)."""
    return user_cache_dir() / "numba"


def configure() -> str:
    """Point numba's cache at :func:`cache_dir` unless ``NUMBA_CACHE_DIR`` is set; returns the folder."""
    folder = os.environ.get(ENVIRONMENT_VARIABLE, "")
    if not folder:
        folder = str(_writable(cache_dir()))
        os.environ[ENVIRONMENT_VARIABLE] = folder  # also inherited by sweep workers
    config = sys.modules.get("numba.core.config")
    if config is not None and not getattr(config, "CACHE_DIR", ""):
        config.CACHE_DIR = folder  # type: ignore[attr-defined]  # numba imported before dualmm
    return folder


def _writable(folder: Path) -> Path:
    """``folder``, created, or a per-user temporary folder where it cannot be (read-only home)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return _temporary()
    return folder if os.access(folder, os.W_OK) else _temporary()


def _temporary() -> Path:
    try:
        user = getpass.getuser()
    except (KeyError, OSError):  # no name for this uid (containers)
        user = str(os.getuid()) if hasattr(os, "getuid") else "user"
    return Path(tempfile.gettempdir()) / f"dualmm-numba-{user}"


configure()
