"""Reading an ``.npz`` archive without trusting it: regular files only, sizes capped before
anything is decompressed, no pickles, every array header checked against its member's size.

What an attacker (or a damaged disk) can put in a file named ``result.npz`` and how it is met:

- not a regular file (a FIFO would block ``open`` forever, a device read forever): ``os.stat``
  refuses it before opening, and the file is opened with ``O_NONBLOCK`` and checked again with
  ``fstat`` (in case it was swapped in between);
- empty, truncated, or not a zip (a ``.npy`` renamed): the zip reader's error, reported;
- a zip bomb: every member's declared uncompressed size is summed and compared with the cap
  before any member is read, and a member is never decompressed beyond its declared size (the
  zip reader stops there and checks the CRC);
- an ``.npy`` header claiming a huge shape (80 GB from a few bytes): the header's shape ×
  itemsize must equal the member's declared size exactly, so the allocation is at most what the
  cap allowed;
- object arrays (pickles): refused from the header's dtype, never loaded.
"""

from __future__ import annotations

import math
import os
import stat
import tokenize
import zipfile
import zlib
from pathlib import Path
from typing import IO

import numpy as np
import numpy.typing as npt
from numpy.lib import format as npy_format

__all__ = ["MAX_MEMBERS", "UnsafeArchive", "read_npz"]

MAX_MEMBERS = 256
"""Most members an archive may have."""

_HEADER_LIMIT = 10_000  # numpy's own limit on an .npy header [bytes]
_CHUNK = 1 << 24  # bytes read at a time [16 MiB]
_KINDS = frozenset("fiubU")  # floats, integers, bools, unicode strings: nothing that pickles


class UnsafeArchive(Exception):
    """The file cannot be read as a bounded ``.npz`` archive (the message says why)."""


def read_npz(path: Path, max_bytes: int) -> dict[str, npt.NDArray[np.generic]]:
    """The arrays of the ``.npz`` archive at ``path``, by member name without ``.npy``.

    Args:
        path: the archive.
        max_bytes: cap on the sum of the members' uncompressed sizes [bytes].

    Raises:
        FileNotFoundError: no file at ``path``.
        UnsafeArchive: not a regular file, not a readable zip of ``.npy`` members, or over the
            cap.
    """
    mode = os.stat(path).st_mode  # follows symlinks: what open() would open
    if not stat.S_ISREG(mode):
        raise UnsafeArchive(f"not a regular file ({_kind(mode)})")
    descriptor = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    with os.fdopen(descriptor, "rb") as stream:
        if not stat.S_ISREG(os.fstat(descriptor).st_mode):
            raise UnsafeArchive("not a regular file")
        try:
            with zipfile.ZipFile(stream) as archive:
                return _members(archive, max_bytes)
        except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, NotImplementedError) as exc:
            raise UnsafeArchive(f"not a readable .npz archive ({type(exc).__name__}: {exc})") from exc


def _members(archive: zipfile.ZipFile, max_bytes: int) -> dict[str, npt.NDArray[np.generic]]:
    infos = archive.infolist()
    if len(infos) > MAX_MEMBERS:
        raise UnsafeArchive(f"{len(infos)} members; an archive may have at most {MAX_MEMBERS}")
    declared = sum(info.file_size for info in infos)
    if declared > max_bytes:
        raise UnsafeArchive(
            f"its members declare {declared:,} bytes uncompressed, over the cap of {max_bytes:,} bytes"
        )
    arrays: dict[str, npt.NDArray[np.generic]] = {}
    for info in infos:
        if not info.filename.endswith(".npy") or info.is_dir():
            raise UnsafeArchive(f"member {info.filename!r} is not an .npy array")
        if info.flag_bits & 0x1:
            raise UnsafeArchive(f"member {info.filename!r} is encrypted")
        if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
            raise UnsafeArchive(f"member {info.filename!r} uses an unsupported compression")
        name = info.filename[: -len(".npy")]
        if name in arrays:
            raise UnsafeArchive(f"member {info.filename!r} appears twice")
        with archive.open(info) as member:
            arrays[name] = _array(member, info)
    return arrays


def _array(member: IO[bytes], info: zipfile.ZipInfo) -> npt.NDArray[np.generic]:
    """One ``.npy`` member, its header checked against the member's declared size."""
    name = info.filename
    try:
        version = npy_format.read_magic(member)
        if version == (1, 0):
            shape, fortran, dtype = npy_format.read_array_header_1_0(member, max_header_size=_HEADER_LIMIT)
        elif version in ((2, 0), (3, 0)):
            shape, fortran, dtype = npy_format.read_array_header_2_0(member, max_header_size=_HEADER_LIMIT)
        else:
            raise UnsafeArchive(f"member {name!r}: unknown .npy version {version}")
    except (ValueError, TypeError, SyntaxError, RecursionError, tokenize.TokenError) as exc:
        # numpy parses the header with ast.literal_eval: a damaged one raises any of these
        raise UnsafeArchive(f"member {name!r} has a damaged .npy header ({type(exc).__name__})") from exc
    if dtype.hasobject or dtype.kind not in _KINDS or dtype.fields is not None:
        raise UnsafeArchive(f"member {name!r} holds {dtype} values, not numbers or text")
    count = math.prod(shape)
    nbytes = count * dtype.itemsize
    if nbytes != info.file_size - member.tell():
        raise UnsafeArchive(
            f"member {name!r}: its header claims shape {shape} of {dtype} ({nbytes:,} bytes) but the "
            f"member holds {info.file_size - member.tell():,} bytes"
        )
    buffer = bytearray(nbytes)
    view, position = memoryview(buffer), 0
    while position < nbytes:  # in chunks: no second copy of a large member
        chunk = member.read(min(_CHUNK, nbytes - position))
        if not chunk:
            raise UnsafeArchive(f"member {name!r} is truncated")
        view[position : position + len(chunk)] = chunk
        position += len(chunk)
    member.read(1)  # at the end: the zip reader checks the member's CRC
    array = np.frombuffer(buffer, dtype=dtype, count=count)
    return array.reshape(shape, order="F" if fortran else "C")


def _kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "not a file"
