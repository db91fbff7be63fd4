"""Every file a user gives dualmm is opened here: a regular file (never a folder, a device such as
``/dev/zero``, a FIFO or a socket), under a size cap read before and enforced while reading, in the
expected encoding, and a TOML document nested no deeper than :data:`MAX_NESTING`. Each refusal is
the caller's :class:`~dualmm.errors.DualmmError` subclass naming the file, what it is, what was
expected and what to do.

Numbers in dualmm's CSV files are read by :func:`parse_number`: the decimal or scientific form of
the README (``1``, ``-0.5``, ``2.5e-3``, ``inf``/``nan`` recognised so that they can be refused),
never Python's wider ``float()`` syntax (``1_0`` is not 10).

This module imports nothing heavy (no numpy): the command line uses it before its arguments are
known to be valid.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path
from typing import Any

from ..errors import DualmmError

__all__ = [
    "MAX_NESTING",
    "MAX_TABLE_BYTES",
    "MAX_TEXT_BYTES",
    "check_regular_file",
    "parse_number",
    "read_user_bytes",
    "read_user_text",
    "read_user_toml",
]

MAX_TEXT_BYTES = 4 * 2**20
"""Cap on a description file (robot or scene TOML) [bytes]: 4 MiB, far above any real one."""

MAX_TABLE_BYTES = 256 * 2**20
"""Cap on a table (trajectory or motion CSV) [bytes]: 256 MiB (about 3 million rows)."""

MAX_NESTING = 64
"""Deepest nesting of arrays and tables a TOML description file may have."""

_NUMBER = re.compile(r"[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf|infinity|nan)", re.IGNORECASE)


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISFIFO(mode):
        return "a named pipe (FIFO)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def check_regular_file(
    path: str | Path, *, what: str, max_bytes: int, error: type[DualmmError] = DualmmError
) -> Path:
    """``path`` if it names a regular file (symlinks followed) of at most ``max_bytes``.

    Args:
        path: the user's file.
        what: what the file should be, for the messages (e.g. ``"scene motion CSV"``).
        max_bytes: the size cap [bytes].
        error: the exception class to raise.

    Raises:
        error: no such file, not a regular file, over the cap, or unreadable.
    """
    path = Path(path)
    try:
        mode, size = (lambda s: (s.st_mode, s.st_size))(os.stat(path))
    except FileNotFoundError:
        raise error(f"{path}: cannot read the {what}: no such file") from None
    except OSError as exc:
        raise error(f"{path}: cannot read the {what}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode):
        raise error(f"{path}: cannot read the {what}: it is {_kind(mode)}, not a regular file")
    if size > max_bytes:
        raise error(
            f"{path}: cannot read the {what}: it is {size / 2**20:.1f} MiB, over the cap of "
            f"{max_bytes / 2**20:g} MiB (is it the right file?)"
        )
    return path


def read_user_bytes(
    path: str | Path, *, what: str, max_bytes: int, error: type[DualmmError] = DualmmError
) -> bytes:
    """The content of the user's file ``path``, checked as :func:`check_regular_file` says; the cap
    also holds for a file that grows while it is read.

    Raises:
        error: see :func:`check_regular_file`.
    """
    path = check_regular_file(path, what=what, max_bytes=max_bytes, error=error)
    try:
        descriptor = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(descriptor, "rb") as stream:
            mode = os.fstat(stream.fileno()).st_mode
            if not stat.S_ISREG(mode):  # swapped for something else since the check
                raise error(f"{path}: cannot read the {what}: it is {_kind(mode)}, not a regular file")
            data = stream.read(max_bytes + 1)
    except OSError as exc:
        raise error(f"{path}: cannot read the {what}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        raise error(f"{path}: cannot read the {what}: it is over the cap of {max_bytes / 2**20:g} MiB")
    return data


def read_user_text(
    path: str | Path,
    *,
    what: str,
    max_bytes: int,
    error: type[DualmmError] = DualmmError,
    encoding: str = "utf-8-sig",
) -> str:
    """The text of the user's file ``path`` (UTF-8; a spreadsheet's byte-order mark dropped).

    Raises:
        error: see :func:`read_user_bytes`, or text that is not in ``encoding`` (the byte named).
    """
    data = read_user_bytes(path, what=what, max_bytes=max_bytes, error=error)
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as exc:
        raise error(
            f"{path}: cannot read the {what}: byte {exc.start} is not "
            f"{encoding.removesuffix('-sig').upper()} text (save it as UTF-8)"
        ) from None


def read_user_toml(
    path: str | Path, *, what: str, error: type[DualmmError] = DualmmError, max_bytes: int = MAX_TEXT_BYTES
) -> dict[str, Any]:
    """The TOML document of the user's file ``path``.

    Raises:
        error: see :func:`read_user_text`, invalid TOML, or nesting deeper than
            :data:`MAX_NESTING` (which would exhaust the parser's recursion).
    """
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib  # type: ignore[no-redef]

    text = read_user_text(path, what=what, max_bytes=max_bytes, error=error)
    depth = _nesting(text)
    if depth > MAX_NESTING:
        raise error(
            f"{path}: cannot read the {what}: arrays or tables nested {depth} deep, at most "
            f"{MAX_NESTING} levels"
        )
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path} is not valid TOML: {exc}; expected a {what}") from None
    except RecursionError:
        raise error(f"{path}: cannot read the {what}: nested too deeply to be read") from None
    except ValueError as exc:  # Python's own limit on the digits of an integer (4300)
        raise error(f"{path} is not valid TOML: {exc}; expected a {what} (integers of 64 bits)") from None
    key = _out_of_range(document)
    if key is not None:
        raise error(
            f"{path} is not valid TOML: the integer at {key} is outside 64 bits (TOML's range "
            f"{-(2**63)} … {2**63 - 1}); expected a {what}"
        )
    return document


def _out_of_range(value: Any, key: str = "") -> str | None:
    """The dotted key of the first integer outside TOML's 64-bit range in a parsed document (Python's
    parser reads any integer; the TOML standard allows signed 64 bits), or None."""
    if isinstance(value, dict):
        for name, item in value.items():
            found = _out_of_range(item, f"{key}.{name}" if key else str(name))
            if found is not None:
                return found
    elif isinstance(value, list):
        for index, item in enumerate(value):
            found = _out_of_range(item, f"{key}[{index}]")
            if found is not None:
                return found
    elif isinstance(value, int) and not isinstance(value, bool) and not -(2**63) <= value < 2**63:
        return key
    return None


def _nesting(text: str) -> int:
    """The deepest nesting of brackets and braces in TOML text, outside strings and comments."""
    depth = deepest = 0
    quote = ""
    i, n = 0, len(text)
    while i < n:
        char = text[i]
        if quote:
            if char == "\\" and quote == '"':
                i += 2
                continue
            if text.startswith(quote, i):
                i += len(quote)
                quote = ""
                continue
        elif char in "\"'":
            quote = char * 3 if text.startswith(char * 3, i) else char
            i += len(quote)
            continue
        elif char == "#":
            end = text.find("\n", i)
            i = n if end < 0 else end
            continue
        elif char in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif char in "]}":
            depth = max(0, depth - 1)
        i += 1
    return deepest


def parse_number(text: str) -> float:
    """The number ``text`` writes in decimal or scientific form (``1``, ``-0.5``, ``2.5e-3``; also
    ``inf`` and ``nan``, for the caller to refuse), surrounding spaces ignored.

    Raises:
        ValueError: anything else, e.g. ``1_0``, ``0x10``, ``１`` (a full-width digit), ``1,5``.
    """
    stripped = text.strip()
    if not stripped.isascii() or _NUMBER.fullmatch(stripped) is None:
        raise ValueError(f"not a decimal number: {text!r}")
    return float(stripped)
