"""The one bounded reader of text files (problem, study and CSV files).

A file is read with a byte bound (so an endless device or a huge file is
refused unread, and a named pipe is refused before it is opened) and decoded
as UTF-8 with the line of a bad byte; each caller words its own messages.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import ProblemFileError

__all__ = ["read_text_bounded"]


def read_text_bounded(path: Path, limit: int, *, unreadable: str, too_large: str, not_utf8: str) -> str:
    """The UTF-8 text of ``path``, reading at most ``limit`` + 1 bytes.

    Parameters
    ----------
    path : Path
    limit : int
        Largest size accepted [bytes].
    unreadable, too_large, not_utf8 : str
        The messages (after ``"{path}: "``) for an OSError (a format string
        with ``{strerror}``), more than ``limit`` bytes (used as it is), and a
        bad byte (a format string with ``{byte}``, ``{line}``, ``{offset}``).

    Returns
    -------
    str

    Raises
    ------
    ProblemFileError
        With one of the three messages.

    Examples
    --------
    >>> import tempfile
    >>> f = Path(tempfile.mkdtemp()) / "a.txt"
    >>> _ = f.write_bytes(b"ok\\n\\xff")
    >>> _ = (Path(f.parent) / "b.txt").write_text("fine")
    >>> read_text_bounded(f.parent / "b.txt", 9, unreadable="?", too_large="big", not_utf8="bad")
    'fine'
    >>> try:
    ...     read_text_bounded(
    ...         f, 9, unreadable="?", too_large="big", not_utf8="byte 0x{byte:02x} on line {line}"
    ...     )
    ... except ProblemFileError as exc:
    ...     str(exc).endswith("a.txt: byte 0xff on line 2")
    True
    """
    try:
        # a named pipe or a socket: opening it would wait, maybe for ever, for a writer
        mode = os.stat(path).st_mode
        if stat.S_ISFIFO(mode) or stat.S_ISSOCK(mode):
            raise ProblemFileError(f"{path}: " + unreadable.format(strerror="a pipe, not a regular file"))
        with open(path, "rb") as f:
            raw = f.read(limit + 1)
    except OSError as exc:
        raise ProblemFileError(f"{path}: " + unreadable.format(strerror=exc.strerror)) from None
    if len(raw) > limit:
        raise ProblemFileError(f"{path}: {too_large}")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise ProblemFileError(
            f"{path}: " + not_utf8.format(byte=raw[exc.start], line=line, offset=exc.start)
        ) from None
