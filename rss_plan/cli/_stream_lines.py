"""Input lines of ``rss-plan stream``: bounded reading, per-line decoding, parsing into typed targets.

Every way a line can be refused is a :class:`LineReason`; nothing a line holds
(bytes that are not UTF-8, numbers too large for a float, nesting too deep
for the JSON parser) escapes as an exception.
"""

from __future__ import annotations

import enum
import json
import math
from collections.abc import Iterator
from typing import BinaryIO, NamedTuple

import numpy as np

from .._validation import shown, unique_keys

__all__ = [
    "LineReason",
    "LineRefusal",
    "LineKind",
    "LineTarget",
    "ParsedLine",
    "parse_line",
    "decode_line",
    "read_lines",
    "MAX_LINE_BYTES",
]

MAX_LINE_BYTES = 1 << 20  # a longer input line is refused without being kept

_KEYS = ("t", "pose", "velocity", "theta", "omega", "command")
_COMMANDS = ("stop", "resume", "end")


class LineReason(enum.Enum):
    """Why the CLI refused an input line before the streamer saw it; :attr:`label` is its name in the
    summary."""

    EMPTY = enum.auto()
    BAD_JSON = enum.auto()
    UNKNOWN_KEY = enum.auto()
    NOT_ONE_KIND = enum.auto()  # none or several of pose, theta, command
    BAD_TIME = enum.auto()
    NON_FINITE = enum.auto()
    MISSING_TIME = enum.auto()
    MISPLACED_RATE = enum.auto()  # velocity with theta, omega with a pose, a rate with a command
    NOT_NUMBERS = enum.auto()
    WRONG_LENGTH = enum.auto()
    UNKNOWN_COMMAND = enum.auto()
    TIME_BACKWARDS = enum.auto()
    TIME_JUMP = enum.auto()
    AFTER_END = enum.auto()
    NOT_UTF8 = enum.auto()
    TOO_LONG = enum.auto()  # over MAX_LINE_BYTES
    TOO_LARGE = enum.auto()  # a number beyond the float range
    INTERNAL = enum.auto()  # an unexpected error while handling the line (a defect: please report it)
    NOT_APPLIED = enum.auto()  # read, but the stream stopped before its time came

    @property
    def label(self) -> str:
        """The short name the summary counts it under."""
        return _LINE_LABELS.get(self, "other")


_LINE_LABELS = {
    LineReason.BAD_JSON: "bad JSON",
    LineReason.NON_FINITE: "non-finite",
    LineReason.WRONG_LENGTH: "wrong length",
    LineReason.TIME_BACKWARDS: "time going backwards",
    LineReason.AFTER_END: "after the end command",
    LineReason.NOT_UTF8: "not UTF-8",
    LineReason.TOO_LONG: "too long",
    LineReason.TOO_LARGE: "number too large",
    LineReason.INTERNAL: "internal error",
    LineReason.NOT_APPLIED: "not applied (the stream stopped)",
}


class LineRefusal(NamedTuple):
    """A refused line: why (an enum) and the message."""

    cause: LineReason
    text: str


class LineKind(str, enum.Enum):
    """What an input line asks for."""

    POSE = "pose"
    THETA = "theta"
    COMMAND = "command"


class LineTarget(NamedTuple):
    """A parsed input line (arrays in mm, rad, s; None where the line has no such key)."""

    kind: LineKind
    t: float | None
    pose: np.ndarray | None = None
    velocity: np.ndarray | None = None
    theta: np.ndarray | None = None
    omega: np.ndarray | None = None
    command: str | None = None


class ParsedLine(NamedTuple):
    """The result of :func:`parse_line`: a target, or the refusal."""

    target: LineTarget | None
    refusal: LineRefusal | None


def _refuse(cause: LineReason, text: str) -> ParsedLine:
    return ParsedLine(None, LineRefusal(cause, text))


def _numbers(obj, key: str, length: int):
    value = obj[key]
    if not isinstance(value, list):
        return None, LineRefusal(
            LineReason.NOT_NUMBERS, f"{key} must be a list of {length} numbers, got {type(value).__name__}"
        )
    if len(value) != length:
        return None, LineRefusal(
            LineReason.WRONG_LENGTH, f"wrong length: {key} has {len(value)} values, expected {length}"
        )
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return None, LineRefusal(LineReason.NOT_NUMBERS, f"{key} must hold numbers only, got {shown(v)}")
    try:
        arr = np.array([float(v) for v in value])
    except OverflowError:
        return None, LineRefusal(LineReason.TOO_LARGE, f"{key}: a number is too large for a float")
    if not np.isfinite(arr).all():
        return None, LineRefusal(LineReason.NON_FINITE, f"non-finite value in {key}: NaN or infinity")
    return arr, None


def _arrays(obj, main: str, rate: str):
    values, refusal = _numbers(obj, main, 6)
    if refusal:
        return None, None, refusal
    rates = None
    if rate in obj:
        rates, refusal = _numbers(obj, rate, 6)
    return values, rates, refusal


def parse_line(text: str) -> ParsedLine:
    """Read one input line.

    Parameters
    ----------
    text : str
        The line, without its newline.

    Returns
    -------
    ParsedLine
        ``target`` (a :class:`LineTarget`: ``kind``, ``t`` and the arrays or
        command of that kind) or ``refusal`` (a :class:`LineRefusal`: the
        reason as an enum and as a message).

    Examples
    --------
    >>> parse_line('{"t": 0.5, "pose": [0, 0, 250, 0, 0, 0]}').target.kind.value
    'pose'
    >>> parse_line('{"t": 0.5, "theta": [0, 0]}').refusal.text
    'wrong length: theta has 2 values, expected 6'
    """
    if not text.strip():
        return _refuse(LineReason.EMPTY, "empty line")
    try:
        obj = json.loads(text, object_pairs_hook=unique_keys)
    except RecursionError:
        return _refuse(LineReason.BAD_JSON, "bad JSON: nested too deeply")
    except ValueError as exc:
        return _refuse(LineReason.BAD_JSON, f"bad JSON: {exc}")
    if not isinstance(obj, dict):
        return _refuse(LineReason.BAD_JSON, f"bad JSON: expected an object, got {type(obj).__name__}")
    unknown = sorted(set(obj) - set(_KEYS))
    if unknown:
        return _refuse(LineReason.UNKNOWN_KEY, f"unknown key {shown(unknown[0])}; allowed: {list(_KEYS)}")
    kinds = [k for k in ("pose", "theta", "command") if k in obj]
    if len(kinds) != 1:
        return _refuse(
            LineReason.NOT_ONE_KIND,
            "expected exactly one of 'pose', 'theta', 'command'" + (f", got {kinds}" if kinds else ""),
        )
    kind = LineKind(kinds[0])
    t = None
    if "t" in obj:
        t = obj["t"]
        if isinstance(t, bool) or not isinstance(t, (int, float)):
            return _refuse(LineReason.BAD_TIME, f"t must be a number of seconds, got {shown(t)}")
        try:
            t = float(t)
        except OverflowError:
            return _refuse(LineReason.TOO_LARGE, "t: the number is too large for a float")
        if not math.isfinite(t):
            return _refuse(LineReason.NON_FINITE, f"non-finite value in t: {t}")
        if t < 0:
            return _refuse(LineReason.BAD_TIME, f"t must be >= 0, got {t}")
        t = float(t)
    elif kind != LineKind.COMMAND:
        return _refuse(LineReason.MISSING_TIME, "missing 't' (seconds)")
    if kind == LineKind.POSE:
        if "omega" in obj:
            return _refuse(LineReason.MISPLACED_RATE, "'omega' goes with 'theta'; a pose takes 'velocity'")
        pose, velocity, refusal = _arrays(obj, "pose", "velocity")
        return (
            ParsedLine(None, refusal)
            if refusal
            else ParsedLine(LineTarget(kind, t, pose=pose, velocity=velocity), None)
        )
    if kind == LineKind.THETA:
        if "velocity" in obj:
            return _refuse(
                LineReason.MISPLACED_RATE, "'velocity' goes with 'pose'; drive angles take 'omega'"
            )
        theta, omega, refusal = _arrays(obj, "theta", "omega")
        return (
            ParsedLine(None, refusal)
            if refusal
            else ParsedLine(LineTarget(kind, t, theta=theta, omega=omega), None)
        )
    if "velocity" in obj or "omega" in obj:
        return _refuse(LineReason.MISPLACED_RATE, "a command takes no velocity")
    if obj["command"] not in _COMMANDS:
        return _refuse(
            LineReason.UNKNOWN_COMMAND, f"unknown command {shown(obj['command'])}; known: {list(_COMMANDS)}"
        )
    return ParsedLine(LineTarget(kind, t, command=obj["command"]), None)


def read_lines(stream: BinaryIO, limit: int = MAX_LINE_BYTES) -> Iterator[bytes | LineRefusal]:
    """The lines of a binary stream, each at most ``limit`` bytes; a longer one comes as its refusal.

    Examples
    --------
    >>> import io
    >>> stream = io.BytesIO(b"ab\\n" + b"x" * 9 + b"\\nc")
    >>> [x if isinstance(x, bytes) else x.cause.name for x in read_lines(stream, 4)]
    [b'ab\\n', 'TOO_LONG', b'c']
    """
    while True:
        line = stream.readline(limit + 1)
        if not line:
            return
        if len(line) > limit and not line.endswith(b"\n"):
            while True:  # skip the rest of it, a bounded piece at a time
                rest = stream.readline(limit + 1)
                if not rest or rest.endswith(b"\n"):
                    break
            yield LineRefusal(LineReason.TOO_LONG, f"line longer than {limit} bytes")
        else:
            yield line


def decode_line(raw: str | bytes | LineRefusal) -> tuple[str | None, LineRefusal | None]:
    """The text of one input line without its newline, or why it has none (not UTF-8, too long).

    Examples
    --------
    >>> decode_line(b'{"command": "end"}\\r\\n')
    ('{"command": "end"}', None)
    >>> decode_line(b"\\xff{}")[1].text
    'not UTF-8: byte 0xff at position 0'
    """
    if isinstance(raw, LineRefusal):
        return None, raw
    if isinstance(raw, bytes):
        try:
            raw = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            return None, LineRefusal(
                LineReason.NOT_UTF8, f"not UTF-8: byte 0x{raw[exc.start]:02x} at position {exc.start}"
            )
    return raw.rstrip("\r\n"), None
