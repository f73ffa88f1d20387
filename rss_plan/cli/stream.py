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

import queue
import socket
import sys
import threading

from ..planning.streaming import Streamer
from ..problem import load_problem
from ._stream_lines import parse_line
from ._stream_run import file_reader, run_realtime, run_stream, udp_address, udp_reader

__all__ = ["register", "ORDER", "run_stream", "parse_line"]

ORDER = 50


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
            host, port = udp_address(args.udp)
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.bind((host, port))
            print(f"rss-plan stream: listening on udp://{host}:{port}; send {{\"command\": \"end\"}} to finish", file=sys.stderr)
            q: queue.Queue = queue.Queue()
            stop = threading.Event()
            thread = threading.Thread(target=udp_reader, args=(sock, q, stop), daemon=True)
            thread.start()
            try:
                run = run_realtime(streamer, q, sink.write, drive_map=drive_map, max_gap=args.max_gap)
            finally:
                stop.set()
                sock.close()
        elif args.realtime:
            q = queue.Queue()
            threading.Thread(target=file_reader, args=(source, q), daemon=True).start()
            run = run_realtime(streamer, q, sink.write, drive_map=drive_map, max_gap=args.max_gap)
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
