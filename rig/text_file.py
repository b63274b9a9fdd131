"""Reading an input file as UTF-8 text, bounded in size, without blocking and without echoing it.

Whatever the file is (a FIFO, ``/dev/zero``, a Latin-1 or UTF-16 file, binary data), the result is
its text or a located error; a message never quotes the file's bytes.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import BinaryIO

from rig.diagnostics import Diagnostic, DiagnosticError, Mark


class NotRegularFile(OSError):
    """A FIFO, device, socket or folder where a file is read: opening it could block for ever, or act."""


def open_regular(path: Path) -> BinaryIO:
    """``path`` opened for reading if it is a regular file (symlinks followed); never blocks.

    Its kind is looked at before it is opened, so a FIFO or device is never opened (a FIFO's open
    waits for a writer, a tape device rewinds); O_NONBLOCK and the second look cover a file swapped
    in between. Raises :class:`NotRegularFile` (or the OSError of a missing or unreadable file).
    """
    _regular(os.stat(path).st_mode)
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)
    try:
        _regular(os.fstat(fd).st_mode)
    except BaseException:
        os.close(fd)
        raise
    return os.fdopen(fd, "rb")


def not_regular(mode: int) -> str | None:
    """Why a file of mode ``mode`` (``os.stat``) is not read, or None for a regular file."""
    if stat.S_ISREG(mode):
        return None
    kind = ("a FIFO" if stat.S_ISFIFO(mode) else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
            else "a folder" if stat.S_ISDIR(mode) else "a socket" if stat.S_ISSOCK(mode) else "not a file")
    return f"not a regular file ({kind})"


def _regular(mode: int) -> None:
    if (why := not_regular(mode)) is not None:
        raise NotRegularFile(why)


def read_text(path: Path, name: str, limit: int) -> str:
    """The UTF-8 text of the regular file ``path`` (shown as ``name``), at most ``limit`` bytes."""
    return _decode(read_bounded(path, name, limit), name)


def read_bounded(path: Path, name: str, limit: int, *, limit_name: str = "limits.max_file_bytes") -> bytes:
    """The bytes of a regular file (see :func:`open_regular`), refusing one of more than ``limit`` bytes
    (``limit_name`` says which limit that is)."""
    try:
        with open_regular(path) as fh:
            data = fh.read(limit + 1)
    except NotRegularFile as exc:
        raise DiagnosticError([Diagnostic(Mark(name, 1, 1), str(exc))]) from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the name
        raise DiagnosticError([Diagnostic(Mark(name, 1, 1), f"cannot read file: {_why(exc)}")]) from None
    if len(data) > limit:
        raise DiagnosticError([Diagnostic(Mark(name, 1, 1), f"file is larger than {limit} bytes ({limit_name})")])
    return data


def _why(exc: Exception) -> str:
    return exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)


def byte_mark(name: str, data: bytes, pos: int, first_line: int = 1) -> Mark:
    """The line and column of byte ``pos`` of ``data`` (whose first line is ``first_line``)."""
    line_start = data.rfind(b"\n", 0, pos) + 1
    return Mark(name, data.count(b"\n", 0, pos) + first_line, pos - line_start + 1)


def _decode(data: bytes, name: str) -> str:
    """UTF-8 text, or an error at the first byte that is not (the file's content is never echoed)."""
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise DiagnosticError([Diagnostic(Mark(name, 1, 1), "file is UTF-16 text; save it as UTF-8")])
    nul = data.find(b"\x00")
    if nul >= 0:
        raise DiagnosticError([Diagnostic(byte_mark(name, data, nul), "binary data (a NUL byte): expected "
                                          "UTF-8 text (a UTF-16 file looks like this too; save it as UTF-8)")])
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        bad = data[exc.start]
        raise DiagnosticError([Diagnostic(byte_mark(name, data, exc.start), f"not UTF-8 text: byte 0x{bad:02x} "
                                          "(Latin-1 or another legacy encoding?); save the file as UTF-8")]) from None


__all__ = ["NotRegularFile", "byte_mark", "not_regular", "open_regular", "read_bounded", "read_text"]
