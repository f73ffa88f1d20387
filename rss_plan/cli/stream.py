"""``rss-plan stream``: JSON-lines targets in, one drive setpoint per control cycle out.

Input, one JSON object per line (lines are numbered from 1 in the order read,
bad lines included):

- ``{"t": s, "pose": [x, y, z, roll, pitch, yaw]}`` (mm, rad), optionally
  ``"velocity": [vx, vy, vz, wx, wy, wz]`` (mm/s, rad/s, base frame);
- ``{"t": s, "theta": [6 drive angles]}`` (rad), optionally ``"omega": [6]``;
- ``{"command": "stop" | "resume" | "end"}`` (``"t"`` optional): a
  jerk-limited stop (targets refused until ``resume``), or the end of input.

Output, one JSON object per line: ``{"t", "theta", "omega", "alpha"}`` per
control cycle (``"command"`` too with ``--commands``), and events:
``{"event": "rejected", "line": N, "reason": ...}`` for every refused line,
``"deferred"`` / ``"activated"`` / ``"superseded"`` for a valid target that had
to wait, and ``"stopping"``, ``"stopped"``, ``"settled"``, ``"resumed"``,
``"adjusted"`` (a target velocity that cannot be braked safely past the
target: the target is approached to rest), ``"fault"`` from the streamer. A summary goes to stderr.

Without ``--realtime`` the stream runs on the input's clock as fast as it
can: a target with time t is applied at the first cycle at or after t. With
``--realtime`` cycles are paced by the wall clock and a line is applied when
it has been read and its time has come. After the last input the stream runs
until the motion has finished (the target timeout no longer applies).
"""

from __future__ import annotations

import enum
import json
import math
import queue
import socket
import sys
import threading
import time
from collections import Counter, deque
from typing import NamedTuple

import numpy as np

from ..planning.streaming import EventKind, Streamer, StreamStatus, TargetStatus
from ..problem import load_problem

__all__ = ["register", "ORDER", "run_stream", "parse_line"]

ORDER = 50

_KEYS = ("t", "pose", "velocity", "theta", "omega", "command")
_COMMANDS = ("stop", "resume", "end")


def register(sub) -> None:
    p = sub.add_parser(
        "stream",
        help="jerk-limited drive setpoints from a stream of targets (ruckig)",
        description=(
            'Targets in as JSON lines ({"t": s, "pose": [x, y, z, roll, pitch, yaw]} in mm and rad, optionally "velocity": '
            '[vx, vy, vz, wx, wy, wz]; or {"t": s, "theta": [6 rad]}, optionally "omega"; or {"command": "stop" | "resume" | "end"}); '
            'one setpoint per control cycle out ({"t", "theta", "omega", "alpha"}) and an event line for every refused input line. '
            "Exit 0 when the stream ran (rejected lines are events), 2 on usage errors."
        ),
    )
    p.add_argument("problem", metavar="PROBLEM", help="problem file: [platform], [limits], [output] rate_hz, [stream]")
    p.add_argument("--in", dest="input", metavar="FILE", help="input JSON lines (default stdin)")
    p.add_argument("--out", dest="output", metavar="FILE", help="output JSON lines (default stdout)")
    p.add_argument("--realtime", action="store_true", help="pace the control cycles by the wall clock")
    p.add_argument("--udp", metavar="[HOST:]PORT", help="read targets from UDP datagrams (implies --realtime; HOST default 127.0.0.1)")
    p.add_argument("--commands", action="store_true", help='add "command": setpoints in drive units from [stream.drive_map]')
    p.add_argument("--max-gap", type=float, default=60.0, metavar="S", help="refuse a line more than S s after the one before (default 60)")
    p.set_defaults(func=_main)


# ---------------------------------------------------------------------------
# input lines
# ---------------------------------------------------------------------------
class LineReason(enum.Enum):
    """Why the CLI refused an input line before the streamer saw it; :attr:`label` is its name in the summary."""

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
        return None, LineRefusal(LineReason.NOT_NUMBERS, f"{key} must be a list of {length} numbers, got {type(value).__name__}")
    if len(value) != length:
        return None, LineRefusal(LineReason.WRONG_LENGTH, f"wrong length: {key} has {len(value)} values, expected {length}")
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return None, LineRefusal(LineReason.NOT_NUMBERS, f"{key} must hold numbers only, got {v!r}")
    arr = np.array(value, dtype=float)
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
        obj = json.loads(text)
    except ValueError as exc:
        return _refuse(LineReason.BAD_JSON, f"bad JSON: {exc}")
    if not isinstance(obj, dict):
        return _refuse(LineReason.BAD_JSON, f"bad JSON: expected an object, got {type(obj).__name__}")
    unknown = sorted(set(obj) - set(_KEYS))
    if unknown:
        return _refuse(LineReason.UNKNOWN_KEY, f"unknown key {unknown[0]!r}; allowed: {list(_KEYS)}")
    kinds = [k for k in ("pose", "theta", "command") if k in obj]
    if len(kinds) != 1:
        return _refuse(LineReason.NOT_ONE_KIND, "expected exactly one of 'pose', 'theta', 'command'" + (f", got {kinds}" if kinds else ""))
    kind = LineKind(kinds[0])
    t = None
    if "t" in obj:
        t = obj["t"]
        if isinstance(t, bool) or not isinstance(t, (int, float)):
            return _refuse(LineReason.BAD_TIME, f"t must be a number of seconds, got {t!r}")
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
        return ParsedLine(None, refusal) if refusal else ParsedLine(LineTarget(kind, t, pose=pose, velocity=velocity), None)
    if kind == LineKind.THETA:
        if "velocity" in obj:
            return _refuse(LineReason.MISPLACED_RATE, "'velocity' goes with 'pose'; drive angles take 'omega'")
        theta, omega, refusal = _arrays(obj, "theta", "omega")
        return ParsedLine(None, refusal) if refusal else ParsedLine(LineTarget(kind, t, theta=theta, omega=omega), None)
    if "velocity" in obj or "omega" in obj:
        return _refuse(LineReason.MISPLACED_RATE, "a command takes no velocity")
    if obj["command"] not in _COMMANDS:
        return _refuse(LineReason.UNKNOWN_COMMAND, f"unknown command {obj['command']!r}; known: {list(_COMMANDS)}")
    return ParsedLine(LineTarget(kind, t, command=obj["command"]), None)


# ---------------------------------------------------------------------------
# the stream
# ---------------------------------------------------------------------------
def _fmt(arr) -> str:
    return "[" + ", ".join(repr(v) for v in arr.tolist()) + "]"


class _Run:
    """One stream: feeds lines to a Streamer and writes what comes out."""

    def __init__(self, streamer: Streamer, write, drive_map=None, max_gap: float = 60.0):
        self.s = streamer
        self.write = write
        self.drive_map = drive_map
        self.max_gap = max_gap
        self.last_t = None
        self.last_line = None
        self.lines = 0
        self.accepted = 0
        self.rejected = Counter()
        self.deferred = 0
        self.activated = 0
        self.superseded = 0
        self.stops = Counter()
        self.cycles = 0
        self.peak = np.zeros(2)
        self.ended = False
        self.last_accepted_line = None
        self._emit(self.s.setpoint)

    # output
    def _emit(self, sp) -> None:
        line = f'{{"t": {round(sp.t, 9)!r}, "theta": {_fmt(sp.theta)}, "omega": {_fmt(sp.omega)}, "alpha": {_fmt(sp.alpha)}'
        if self.drive_map is not None:
            line += f', "command": {_fmt(self.drive_map.to_command(sp.theta))}'
        self.write(line + "}\n")
        self.cycles += 1
        self.peak = np.maximum(self.peak, [np.abs(sp.omega).max(), np.abs(sp.alpha).max()])

    def _event(self, kind: str, line=None, reason: str = "", t=None) -> None:
        obj = {"event": kind}
        if line is not None:
            obj["line"] = line
        if reason:
            obj["reason"] = reason
        obj["t"] = round(self.s.time if t is None else t, 9)
        self.write(json.dumps(obj) + "\n")

    def _reject(self, number: int, label: str, reason: str) -> None:
        self.rejected[label] += 1
        self._event(EventKind.REJECTED.value, number, reason)

    def _drain_events(self) -> None:
        for e in self.s.pop_events():
            if e.kind == EventKind.REJECTED:
                self.rejected[e.cause.label] += 1
            elif e.kind == EventKind.ACTIVATED:
                self.activated += 1
                self.accepted += 1
                self.last_accepted_line = e.tag
            elif e.kind == EventKind.SUPERSEDED:
                self.superseded += 1
            elif e.kind == EventKind.STOPPING:
                self.stops[e.reason] += 1
            self._event(e.kind.value, e.tag, e.reason, e.t)

    def step(self) -> None:
        self._emit(self.s.step())
        self._drain_events()

    # input
    def due(self, target) -> bool:
        """Has the stream clock reached the line's time?"""
        return target.t is None or self.s.time >= target.t - 1e-9

    def read(self, number: int, text: str):
        """Parse and time-check a line; returns the target or None (rejected)."""
        self.lines += 1
        target, refusal = parse_line(text)
        if target is None:
            self._reject(number, refusal.cause.label, refusal.text)
            return None
        t = target.t
        if t is not None and self.last_t is not None:
            if t < self.last_t:
                reason = f"time going backwards: t = {t!r} s < {self.last_t!r} s of line {self.last_line}"
                self._reject(number, LineReason.TIME_BACKWARDS.label, reason)
                return None
            if t - self.last_t > self.max_gap:
                reason = f"time jumps ahead by {t - self.last_t:.6g} s > --max-gap {self.max_gap:g} s"
                self._reject(number, LineReason.TIME_JUMP.label, reason)
                return None
        if t is not None:
            self.last_t, self.last_line = t, number
        return target

    def apply(self, number: int, target) -> None:
        kind = target.kind
        if kind == LineKind.COMMAND:
            command = target.command
            if command == "stop":
                self.s.stop(tag=number)
            elif command == "resume":
                self.s.resume()
            else:
                self.ended = True
            self.accepted += 1
            self._drain_events()
            return
        if kind == LineKind.POSE:
            pose, vel = target.pose, target.velocity
            verdict = self.s.submit_pose(
                pose[:3], pose[3:], velocity=None if vel is None else vel[:3], angular_velocity=None if vel is None else vel[3:], tag=number
            )
        else:
            verdict = self.s.submit_theta(target.theta, omega=target.omega, tag=number)
        self._drain_events()
        if verdict.status == TargetStatus.ACCEPTED:
            self.accepted += 1
            self.last_accepted_line = number
        elif verdict.status == TargetStatus.DEFERRED:
            self.deferred += 1
            self._event("deferred", number, verdict.reason)
        else:
            self._reject(number, verdict.cause.label, verdict.reason)

    def finished(self) -> bool:
        return self.s.status in (StreamStatus.IDLE, StreamStatus.STOPPED) and not self.s.pending

    def finish(self) -> None:
        """After the last input: no more timeout; run until the motion has finished."""
        self.s.target_timeout = math.inf
        while not self.finished():
            self.step()

    def summary(self) -> str:
        rejected = sum(self.rejected.values())
        parts = ", ".join(f"{name} {n}" for name, n in sorted(self.rejected.items()))
        gap = float(np.abs(self.s.setpoint.theta - self.s.target_theta).max())
        text = (
            f"rss-plan stream: {self.lines} lines read: {self.accepted} accepted, {rejected} rejected"
            + (f" ({parts})" if parts else "")
            + (f"; {self.deferred} deferred ({self.activated} later accepted, {self.superseded} superseded)" if self.deferred else "")
            + f"\n  {self.cycles} setpoints at {1.0 / self.s.period:g} Hz, t = 0 .. {self.s.time:.6g} s"
            + f"; peak |omega| {self.peak[0]:.4g} rad/s, |alpha| {self.peak[1]:.4g} rad/s^2"
            + (f"; stops: {dict(self.stops)}" if self.stops else "")
            + f"\n  final: {self.s.status.name.lower()}, {gap:.3g} rad from the last accepted target"
            + (f" (line {self.last_accepted_line})" if self.last_accepted_line is not None else "")
        )
        return text


def run_stream(streamer: Streamer, lines, write, *, drive_map=None, max_gap: float = 60.0) -> _Run:
    """Run a stream on the input's clock, as fast as it can (no wall clock).

    Parameters
    ----------
    streamer : Streamer
    lines : iterable of str
        Input JSON lines.
    write : callable
        Called with each output line (newline included).
    drive_map : DriveMap, optional
        Adds ``"command"`` to each setpoint.
    max_gap : float
        Largest allowed time step between input lines [s].

    Returns
    -------
    _Run
        Counts for the summary (``.summary()``).

    Examples
    --------
    >>> from rss_plan import MotionLimits, Platform
    >>> out = []
    >>> lines = ['{"t": 0, "pose": [0, 0, 250, 0, 0, 0]}', "oops"]
    >>> run = run_stream(Streamer(Platform.paper(), MotionLimits(2, 20, 400)), lines, out.append)
    >>> run.accepted, sum(1 for o in out if '"rejected"' in o), run.finished()
    (1, 1, True)
    """
    run = _Run(streamer, write, drive_map, max_gap)
    for number, text in enumerate(lines, start=1):
        if run.ended:
            run.lines += 1
            run._reject(number, LineReason.AFTER_END.label, "after the end command")
            continue
        target = run.read(number, text.rstrip("\r\n"))
        if target is None:
            continue
        while not run.due(target):
            run.step()
        run.apply(number, target)
    run.finish()
    return run


def _run_realtime(streamer: Streamer, source, write, *, drive_map=None, max_gap: float = 60.0) -> _Run:
    """Cycles paced by the wall clock; ``source`` is a queue of (number, text) and None at the end."""
    run = _Run(streamer, write, drive_map, max_gap)
    waiting: deque = deque()
    done = False
    period = streamer.period
    start = time.perf_counter()
    k = 0
    late = 0
    while True:
        while True:
            try:
                item = source.get_nowait()
            except queue.Empty:
                break
            if item is None:
                done = True
                break
            number, text = item
            target = run.read(number, text.rstrip("\r\n"))
            if target is not None:
                waiting.append((number, target))
        while waiting and run.due(waiting[0][1]):
            number, target = waiting.popleft()
            run.apply(number, target)
            if run.ended:
                done = True
                waiting.clear()
        if done and not waiting and run.finished():
            break
        if done and not waiting:
            run.s.target_timeout = math.inf
        run.step()
        k += 1
        wake = start + k * period
        slack = wake - time.perf_counter()
        if slack < 0:
            late += 1
        elif slack > 2e-4:
            time.sleep(slack - 2e-4)
        while time.perf_counter() < wake:
            pass
    run.late = late
    return run


def _reader(stream, q: queue.Queue) -> None:
    for number, text in enumerate(stream, start=1):
        q.put((number, text))
    q.put(None)


def _udp_reader(sock: socket.socket, q: queue.Queue, stop: threading.Event) -> None:
    number = 0
    sock.settimeout(0.1)
    while not stop.is_set():
        try:
            data, _ = sock.recvfrom(65536)
        except TimeoutError:
            continue
        except OSError:
            break
        for text in data.decode("utf-8", errors="replace").splitlines():
            number += 1
            q.put((number, text))
            if '"end"' in text and _is_end(parse_line(text).target):
                q.put(None)
                return
    q.put(None)


def _is_end(target: LineTarget | None) -> bool:
    return target is not None and target.kind == LineKind.COMMAND and target.command == "end" and target.t is None


def _udp_address(text: str):
    host, _, port = text.rpartition(":")
    host = host or "127.0.0.1"
    try:
        port = int(port)
    except ValueError:
        raise ValueError(f"--udp expects [HOST:]PORT, got {text!r}") from None
    if not 0 < port < 65536:
        raise ValueError(f"--udp port must be in 1..65535, got {port}")
    return host, port


def _main(args) -> int:
    problem = load_problem(args.problem)
    drive_map = None
    if args.commands:
        drive_map = problem.stream.drive_map
        if drive_map is None:
            print(f"rss-plan stream: error: --commands needs a [stream.drive_map] table in {args.problem}", file=sys.stderr)
            return 2
        try:
            drive_map.check_covers(problem.platform.drive_limits)
        except ValueError as exc:
            print(f"rss-plan stream: error: [stream.drive_map] does not cover the drive range: {exc}", file=sys.stderr)
            return 2
    if not args.max_gap > 0:
        print(f"rss-plan stream: error: --max-gap must be positive, got {args.max_gap}", file=sys.stderr)
        return 2
    try:
        streamer = Streamer.from_problem(problem)
    except ValueError as exc:
        print(f"rss-plan stream: error: {exc}", file=sys.stderr)
        return 2
    if args.udp and args.input:
        print("rss-plan stream: error: give --in or --udp, not both", file=sys.stderr)
        return 2
    try:
        source = open(args.input, encoding="utf-8") if args.input else sys.stdin  # noqa: SIM115
    except OSError as exc:
        print(f"rss-plan stream: error: cannot read {args.input}: {exc.strerror}", file=sys.stderr)
        return 2
    try:
        sink = open(args.output, "w", encoding="utf-8") if args.output else sys.stdout  # noqa: SIM115
    except OSError as exc:
        print(f"rss-plan stream: error: cannot write {args.output}: {exc.strerror}", file=sys.stderr)
        return 2
    try:
        if args.udp:
            host, port = _udp_address(args.udp)
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.bind((host, port))
            print(f"rss-plan stream: listening on udp://{host}:{port}; send {{\"command\": \"end\"}} to finish", file=sys.stderr)
            q: queue.Queue = queue.Queue()
            stop = threading.Event()
            thread = threading.Thread(target=_udp_reader, args=(sock, q, stop), daemon=True)
            thread.start()
            try:
                run = _run_realtime(streamer, q, sink.write, drive_map=drive_map, max_gap=args.max_gap)
            finally:
                stop.set()
                sock.close()
        elif args.realtime:
            q = queue.Queue()
            threading.Thread(target=_reader, args=(source, q), daemon=True).start()
            run = _run_realtime(streamer, q, sink.write, drive_map=drive_map, max_gap=args.max_gap)
        else:
            run = run_stream(streamer, source, sink.write, drive_map=drive_map, max_gap=args.max_gap)
        sink.flush()
    except KeyboardInterrupt:
        print("rss-plan stream: interrupted", file=sys.stderr)
        return 130
    except ValueError as exc:
        print(f"rss-plan stream: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if args.output:
            sink.close()
        if args.input:
            source.close()
    summary = run.summary()
    if getattr(run, "late", 0):
        summary += f"\n  {run.late} cycles ran late of the wall clock"
    print(summary, file=sys.stderr)
    return 0
