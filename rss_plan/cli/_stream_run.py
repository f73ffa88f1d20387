"""The run of ``rss-plan stream``: feeds parsed lines to a Streamer on the input's clock or the wall clock, writes what comes out.

It counts what became of every line for the summary; the line format is
``_stream_lines``'s, the options and files are ``stream``'s.
"""

from __future__ import annotations

import json
import math
import queue
import socket
import threading
import time
from collections import Counter, deque

import numpy as np

from ..planning.streaming import EventKind, Streamer, StreamStatus, TargetStatus
from ._stream_lines import LineKind, LineReason, LineTarget, parse_line

__all__ = ["run_stream", "run_realtime", "file_reader", "udp_reader", "udp_address"]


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


def run_realtime(streamer: Streamer, source, write, *, drive_map=None, max_gap: float = 60.0) -> _Run:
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


def file_reader(stream, q: queue.Queue) -> None:
    for number, text in enumerate(stream, start=1):
        q.put((number, text))
    q.put(None)


def udp_reader(sock: socket.socket, q: queue.Queue, stop: threading.Event) -> None:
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


def udp_address(text: str):
    host, _, port = text.rpartition(":")
    host = host or "127.0.0.1"
    try:
        port = int(port)
    except ValueError:
        raise ValueError(f"--udp expects [HOST:]PORT, got {text!r}") from None
    if not 0 < port < 65536:
        raise ValueError(f"--udp port must be in 1..65535, got {port}")
    return host, port


