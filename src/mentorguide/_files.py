"""Reading user-given files safely: say what a path is, never block, bounded size.

A scenario, profile, tour or trace path may name a folder, a named pipe (opening one
blocks until a writer comes), a device (``/dev/zero`` never ends) or a file far too big.
:func:`check_regular_file` says which, before anything is opened; :func:`read_text_file`
also bounds the bytes read and the length of a line (SPEC §2: a scenario over 1 MB or a
line over 64 KB is refused before parsing, naming the limit and the option that raises
it) and reports text that is not UTF-8 with the file's name.
"""

from __future__ import annotations

import stat
import sys
from pathlib import Path
from typing import BinaryIO

from mentorguide.errors import MentorguideError

__all__ = [
    "MAX_LINE_CHARS",
    "MAX_SCENARIO_BYTES",
    "check_regular_file",
    "decode_utf8",
    "read_stdin",
    "read_text_file",
]

MAX_SCENARIO_BYTES = 1024 * 1024
"""A scenario file over 1 MB is refused before parsing (SPEC §2)."""
MAX_LINE_CHARS = 64 * 1024
"""A scenario line over 64 K characters is refused before parsing (SPEC §2)."""


def _kind(mode: int) -> str | None:
    """What a non-regular file is, in words (``None`` for a regular file)."""
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a named pipe (FIFO), which is not read since it could block"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device, not a file (a device such as /dev/zero never ends)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def check_regular_file(
    path: str | Path, *, what: str, error: type[MentorguideError], hint: str = ""
) -> int:
    """Raise ``error`` unless ``path`` is a regular file; return its size in bytes.

    ``what`` names the expected file ("scenario text file"); ``hint`` is appended to the
    message (e.g. "or '-' to read stdin").
    """
    p = Path(path)
    extra = f" ({hint})" if hint else ""
    try:
        info = p.stat()
    except FileNotFoundError:
        raise error(f"{p}: no such file or directory; give the path of a {what}{extra}") from None
    except OSError as exc:
        raise error(f"{p}: cannot be read ({exc.strerror or exc}); give a {what}") from None
    kind = _kind(info.st_mode)
    if kind is not None:
        raise error(f"{p}: is {kind}; give a {what}{extra}")
    return info.st_size


def _too_big(name: str, size: str, limit: int, option: str | None, what: str) -> str:
    raise_it = (
        f"; raise the limit with {option} BYTES if it is meant to be this big" if option else ""
    )
    return f"{name}: {size} is over the limit of {limit} bytes for a {what}, refused before parsing{raise_it}"


def _read_bounded(fh: BinaryIO, limit: int | None) -> bytes:
    return fh.read() if limit is None else fh.read(limit + 1)


def decode_utf8(data: bytes, name: str, *, what: str, error: type[MentorguideError]) -> str:
    """``data`` as UTF-8 text, or ``error`` naming the file and the first bad byte."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(
            f"{name}: not UTF-8 text ({exc.reason} at byte {exc.start}); a {what} is plain "
            f"UTF-8 text"
        ) from None


def _check_lines(
    text: str, name: str, max_line: int | None, option: str | None, error: type[MentorguideError]
) -> None:
    if max_line is None or len(text) <= max_line:
        return
    for number, line in enumerate(text.split("\n"), start=1):
        if len(line) > max_line:
            raise_it = (
                f"; raise the limit with {option} CHARS if it is meant to be" if option else ""
            )
            raise error(
                f"{name}:{number}: a line of {len(line)} characters is over the limit of "
                f"{max_line}, refused before parsing{raise_it}"
            )


def read_text_file(
    path: str | Path,
    *,
    what: str,
    error: type[MentorguideError],
    max_bytes: int | None = None,
    max_line: int | None = None,
    bytes_option: str | None = None,
    line_option: str | None = None,
    hint: str = "",
) -> str:
    """A regular UTF-8 text file's contents, within ``max_bytes`` and ``max_line``.

    Every refusal is ``error`` with a message naming the file, what it is or what is
    wrong, the limit and the option (``bytes_option``, ``line_option``) that raises it.
    """
    p = Path(path)
    size = check_regular_file(p, what=what, error=error, hint=hint)
    if max_bytes is not None and size > max_bytes:
        raise error(_too_big(str(p), f"{size} bytes", max_bytes, bytes_option, what))
    try:
        with p.open("rb") as fh:
            data = _read_bounded(fh, max_bytes)
    except OSError as exc:
        raise error(f"{p}: cannot be read ({exc.strerror or exc}); give a {what}") from None
    if max_bytes is not None and len(data) > max_bytes:  # it grew, or /proc-like st_size 0
        raise error(_too_big(str(p), "the file", max_bytes, bytes_option, what))
    text = decode_utf8(data, str(p), what=what, error=error)
    _check_lines(text, str(p), max_line, line_option, error)
    return text


def read_stdin(
    *,
    what: str,
    error: type[MentorguideError],
    max_bytes: int | None = None,
    max_line: int | None = None,
    bytes_option: str | None = None,
    line_option: str | None = None,
) -> str:
    """Standard input as UTF-8 text, with the same bounds as :func:`read_text_file`."""
    name = "<stdin>"
    buffer = getattr(sys.stdin, "buffer", None)
    if buffer is not None:
        data = _read_bounded(buffer, max_bytes)
        if max_bytes is not None and len(data) > max_bytes:
            raise error(_too_big(name, "the input", max_bytes, bytes_option, what))
        text = decode_utf8(data, name, what=what, error=error)
    else:  # a text stream (tests replace stdin): bound characters instead
        text = sys.stdin.read() if max_bytes is None else sys.stdin.read(max_bytes + 1)
        if max_bytes is not None and len(text.encode("utf-8", "replace")) > max_bytes:
            raise error(_too_big(name, "the input", max_bytes, bytes_option, what))
    _check_lines(text, name, max_line, line_option, error)
    return text
