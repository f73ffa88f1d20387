"""Hostile input to ``rss-plan stream``, through the real CLI in subprocesses with a memory and a time limit.

Every case asserts the exit code, a fragment of the message and that no
traceback reaches stderr; the fuzz tests mix random bytes, huge numbers,
deep nesting and valid targets over stdin and over UDP, and check that every
line is accounted for and every setpoint is within the limits, assembled, and
at rest at the end. The references are independent of the streamer: the
core ``fk`` and ``closure_residual``, finite differences for jerk.
"""

from __future__ import annotations

import json
import re
import socket
import subprocess
import time

import numpy as np
import pytest

from rss_plan import Platform, closure_residual, fk, ik
from rss_plan.kinematics.core import FKStatus
from rss_plan.problem import load_problem

from _cli import limit_memory, rss_plan_command, run_cli
from _repo import ROOT

PROBLEM = ROOT / "problems" / "stream_paper.toml"
BIG = "1" + "0" * 400  # an integer too large for a float


def cli(*args, stdin: bytes = b"", timeout: float = 120) -> subprocess.CompletedProcess:
    done = run_cli("stream", *args, input=stdin, timeout=timeout)
    assert "Traceback" not in done.stderr.decode(errors="replace"), done.stderr.decode(errors="replace")
    return done


def parse_output(data: bytes):
    cycles, events = [], []
    for line in data.decode().splitlines():
        obj = json.loads(line)
        (events if "event" in obj else cycles).append(obj)
    return cycles, events


def summary_counts(stderr: bytes) -> dict:
    text = stderr.decode()
    assert "unaccounted" not in text, text
    m = re.search(
        r"(\d+) lines read: (\d+) accepted, (\d+) rejected(?: \([^)]*(?:\([^)]*\)[^)]*)*\))?(?:, (\d+)"
        r" superseded)?",
        text,
    )
    assert m, text
    read, accepted, rejected, superseded = (int(g or 0) for g in m.groups())
    return {"read": read, "accepted": accepted, "rejected": rejected, "superseded": superseded}


def assert_accounted(events: list, n_lines: int, counts: dict) -> None:
    """Each line has at most one final outcome in the output, and the summary's counts add up to the lines
    read."""
    rejected = [e["line"] for e in events if e["event"] == "rejected"]
    superseded = [e["line"] for e in events if e["event"] == "superseded"]
    assert len(set(rejected)) == len(rejected) and not set(rejected) & set(superseded)
    assert counts["read"] == n_lines
    assert counts["rejected"] == len(rejected) and counts["superseded"] == len(superseded)
    assert counts["accepted"] + counts["rejected"] + counts["superseded"] == n_lines


def assert_setpoints_ok(cycles: list) -> None:
    """Consecutive cycles within the drive range, v, a and j limits, assembled, and at rest at the end."""
    prob = load_problem(PROBLEM)
    platform, limits, rate = prob.platform, prob.limits, prob.output.rate_hz
    t = np.array([c["t"] for c in cycles])
    theta = np.array([c["theta"] for c in cycles])
    omega = np.array([c["omega"] for c in cycles])
    alpha = np.array([c["alpha"] for c in cycles])
    assert t[0] == 0 and np.allclose(np.diff(t), 1.0 / rate)
    assert np.isfinite(theta).all() and np.isfinite(omega).all() and np.isfinite(alpha).all()
    assert (theta >= platform.drive_limits[:, 0]).all() and (theta <= platform.drive_limits[:, 1]).all()
    assert (np.abs(omega) <= limits.velocity * (1 + 1e-9)).all()
    assert (np.abs(alpha) <= limits.acceleration * (1 + 1e-9)).all()
    assert (np.abs(np.diff(alpha, axis=0)) * rate <= limits.jerk * (1 + 1e-6)).all()
    assert cycles[-1]["omega"] == [0.0] * 6 and cycles[-1]["alpha"] == [0.0] * 6
    # assembled: the core FK, warm-started along the stream, closes every rod
    guess = (np.array(prob.stream.initial_pose[:3]), np.array(prob.stream.initial_pose[3:]))
    for th in theta[:: max(1, len(theta) // 300)]:
        r = fk(platform, th, guess=guess)
        assert r.status == FKStatus.CONVERGED
        assert np.abs(closure_residual(platform, th, r.position, r.orientation)).max() < 1e-6
        guess = (r.position, r.orientation)


# ---------------------------------------------------------------------------
# one bad line at a time: refused with a reason, the motion goes on
# ---------------------------------------------------------------------------
GOOD = '{"t": 0, "pose": [-40, 20, 245, 0, 0, 0]}'
HOSTILE = [
    ('{"t": 0.01, "pose": [' + BIG + ", 0, 250, 0, 0, 0]}", "pose: a number is too large for a float"),
    ('{"t": ' + BIG + ', "pose": [0, 0, 250, 0, 0, 0]}', "t: the number is too large for a float"),
    ("[" * 100_000, "bad JSON: nested too deeply"),
    ('{"t": 0.01, "pose": [' + "[" * 50_000 + "]}", "bad JSON: nested too deeply"),
    ('{"t": 0.01, "pose": [NaN, 0, 250, 0, 0, 0]}', "non-finite value in pose"),
    ('{"t": 0.01, "pose": [1e400, 0, 250, 0, 0, 0]}', "non-finite value in pose"),
    ('{"t": 0.01, "theta": [Infinity, 0, 0, 0, 0, 0]}', "non-finite value in theta"),
    ('{"t": 0.01, "pose": [1e300, 0, 250, 0, 0, 0]}', "unreachable"),
    ('{"t": 0.01, "pose": ["0", 0, 250, 0, 0, 0]}', "pose must hold numbers only"),
]


def test_each_hostile_line_is_rejected_and_the_motion_goes_on():
    """Hostile lines between valid targets (one run): each refused with its reason, the motion reaches the
    last target."""
    lines, expected = [GOOD], {}
    for k, (line, fragment) in enumerate(HOSTILE):
        t = round(0.01 * (k + 1), 6)
        lines += [
            line.replace('"t": 0.01,', f'"t": {t},'),
            json.dumps({"t": t, "pose": [-40 + 5 * k, 20, 245, 0, 0, 0]}),
        ]
        expected[len(lines) - 1] = fragment
    done = cli(PROBLEM, stdin=("\n".join(lines) + "\n").encode())
    assert done.returncode == 0, done.stderr
    cycles, events = parse_output(done.stdout)
    rejected = {e["line"]: e["reason"] for e in events if e["event"] == "rejected"}
    assert sorted(rejected) == sorted(expected)
    for number, fragment in expected.items():
        assert fragment in rejected[number], (number, rejected[number])
    assert_accounted(events, len(lines), summary_counts(done.stderr))
    assert_setpoints_ok(cycles)
    end = ik(Platform.paper(), [-40 + 5 * (len(HOSTILE) - 1), 20, 245]).theta
    assert np.abs(np.array(cycles[-1]["theta"]) - end).max() < 1e-9


def test_a_bad_byte_rejects_its_line_only():
    stdin = (
        GOOD.encode()
        + b"\n"
        + b'{"t": 0.01, "pose": [\xff, 0, 250, 0, 0, 0]}\n'
        + b'{"t": 0.02, "pose": [10, 5, 250, 0, 0, 0]}\n'
    )
    done = cli(PROBLEM, stdin=stdin)
    assert done.returncode == 0
    cycles, events = parse_output(done.stdout)
    assert [(e["line"], e["reason"]) for e in events if e["event"] == "rejected"] == [
        (2, "not UTF-8: byte 0xff at position 21")
    ]
    assert "3 lines read: 2 accepted, 1 rejected (not UTF-8 1)" in done.stderr.decode()
    assert_setpoints_ok(cycles)


def test_a_first_line_far_in_the_future_is_refused_not_waited_for():
    done = cli(PROBLEM, stdin=b'{"t": 1e6, "pose": [0, 0, 250, 0, 0, 0]}\n', timeout=60)
    assert done.returncode == 0
    assert len(done.stdout) < 10_000, "must not write a cycle per millisecond up to t = 1e6 s"
    _, events = parse_output(done.stdout)
    assert events[0]["reason"] == "time jumps ahead by 1e+06 s > --max-gap 60 s"


def test_a_line_too_long_is_refused_unread():
    stdin = GOOD.encode() + b"\n" + b"x" * (3 << 20) + b"\n" + b'{"t": 0.02, "pose": [10, 5, 250, 0, 0, 0]}\n'
    done = cli(PROBLEM, stdin=stdin)
    assert done.returncode == 0
    _, events = parse_output(done.stdout)
    assert [(e["line"], e["reason"]) for e in events if e["event"] == "rejected"] == [
        (2, "line longer than 1048576 bytes")
    ]


# ---------------------------------------------------------------------------
# options and problem files
# ---------------------------------------------------------------------------
def test_in_and_out_the_same_file_is_refused(tmp_path):
    path = tmp_path / "io.jsonl"
    path.write_text(GOOD + "\n")
    done = cli(PROBLEM, "--in", path, "--out", path)
    assert done.returncode == 2 and b"is the input file" in done.stderr
    assert path.read_text() == GOOD + "\n"


@pytest.mark.parametrize("address", ["192.0.2.1:9", "127.0.0.1:70000", "no.such.host.invalid:9", "nonsense"])
def test_udp_on_an_address_that_cannot_be_bound(address):
    done = cli(PROBLEM, "--udp", address, timeout=60)
    assert done.returncode == 2
    assert re.search(rb"cannot listen on udp://|--udp expects|--udp port must be", done.stderr), done.stderr


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("[output]\nrate_hz = 0.001\n", b"[output] rate_hz: must be from 1 to 100000 Hz, got 0.001"),
        ("[output]\nrate_hz = 1e9\n", b"[output] rate_hz: must be from 1 to 100000 Hz, got 1e+09"),
        ("[limits]\nvelocity = inf\n", b"[limits] velocity: must be at most 1000 rad/s, got inf"),
        ("[limits]\njerk = inf\n", b"[limits] jerk: must be at most 1e+09 rad/s^3, got inf"),
    ],
)
def test_stream_settings_out_of_range_are_refused(tmp_path, text, fragment):
    (tmp_path / "p.toml").write_text(text)
    done = cli(tmp_path / "p.toml", stdin=GOOD.encode(), timeout=60)
    assert done.returncode == 2 and fragment in done.stderr, done.stderr


@pytest.mark.parametrize("gap", ["inf", "nan", "0", "1e9"])
def test_max_gap_out_of_range(gap):
    done = cli(PROBLEM, "--max-gap", gap, timeout=60)
    assert done.returncode == 2 and b"--max-gap must be a number of seconds in (0, 86400]" in done.stderr


def test_a_jerk_too_small_for_ruckig_rejects_each_target(tmp_path):
    (tmp_path / "p.toml").write_text("[limits]\njerk = 1e-12\n")
    stdin = b'{"t": 0, "pose": [10, 0, 250, 0, 0, 0]}\n{"t": 0.01, "pose": [0, 0, 250, 0, 0, 0]}\n'
    done = cli(tmp_path / "p.toml", stdin=stdin)
    assert done.returncode == 0
    _, events = parse_output(done.stdout)
    rejected = [e for e in events if e["event"] == "rejected"]
    assert [e["line"] for e in rejected] == [1, 2]
    assert all(e["reason"].startswith("ruckig could not plan it (no valid result") for e in rejected)
    assert "no plan 2" in done.stderr.decode()


def test_limits_so_small_that_a_move_takes_hours_are_refused_per_target(tmp_path):
    """jerk = 1e-10 rad/s^3: ruckig plans the 10 mm move, but it would take thousands of seconds (gigabytes of
    setpoints)."""
    (tmp_path / "p.toml").write_text("[limits]\njerk = 1e-10\n")
    done = cli(tmp_path / "p.toml", stdin=b'{"t": 0, "pose": [10, 0, 250, 0, 0, 0]}\n', timeout=60)
    assert done.returncode == 0 and len(done.stdout) < 10_000
    _, events = parse_output(done.stdout)
    assert events[0]["event"] == "rejected" and events[0]["reason"].startswith(
        "the move would take too long: "
    )
    assert events[0]["reason"].endswith(" s > 600 s")


# ---------------------------------------------------------------------------
# errors that end the stream: the stop runs first
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("realtime", [False, True], ids=["input-clock", "realtime"])
def test_an_input_that_fails_to_read_ends_with_a_stop(realtime):
    """/proc/self/mem opens but every read fails (EIO): a real failing reader."""
    args = [PROBLEM, "--in", "/proc/self/mem"] + (["--realtime"] if realtime else [])
    done = cli(*args, timeout=60)
    assert done.returncode == 2
    assert (
        b"reading the input failed" in done.stderr
        and b"brought to rest by a jerk-limited stop" in done.stderr
    )
    cycles, _ = parse_output(done.stdout)
    assert cycles[-1]["omega"] == [0.0] * 6


def test_a_closed_output_ends_with_a_stop_and_a_message():
    lines = b'{"t": 0, "pose": [-60, 30, 240, 0, 0, 0]}\n{"t": 5, "pose": [0, 0, 250, 0, 0, 0]}\n'
    proc = subprocess.Popen(
        rss_plan_command("stream", PROBLEM),
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        preexec_fn=limit_memory,
    )
    proc.stdin.write(lines)
    proc.stdin.close()
    proc.stdout.read(3000)
    proc.stdout.close()  # the consumer goes away mid-motion
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 2
    assert "Traceback" not in err and "Exception ignored" not in err, err
    assert "writing the output failed" in err and "brought to rest by a jerk-limited stop" in err
    assert "final: stopped" in err
    assert "2 lines read: 1 accepted, 1 rejected (not applied (the stream stopped) 1)" in err


# ---------------------------------------------------------------------------
# fuzz: random bytes, huge numbers, deep nesting and valid targets, over stdin and UDP
# ---------------------------------------------------------------------------
def _fuzz_lines(rng: np.random.Generator, n: int) -> list[bytes]:
    platform = Platform.paper()
    out, t = [], 0.0
    for _ in range(n):
        t += float(rng.choice([0.0, 0.003, 0.01, 0.02]))
        r = rng.random()
        if r < 0.12:  # random bytes, no line breaks
            raw = rng.integers(0, 256, int(rng.integers(0, 60)), dtype=np.uint8).tobytes()
            out.append(raw.replace(b"\n", b" ").replace(b"\r", b" "))
        elif r < 0.2:  # huge numbers
            big = "9" * int(rng.integers(310, 500))
            where = rng.integers(3)
            pose = [big if where == 0 else 0, 0, 250, 0, 0, 0]
            out.append(f'{{"t": {big if where == 1 else t}, "pose": [{", ".join(map(str, pose))}]}}'.encode())
        elif r < 0.26:  # deep nesting
            depth = int(rng.integers(2_000, 60_000))
            out.append((rng.choice(["[", '{"a":'])).encode() * depth)
        elif r < 0.3:
            out.append(
                rng.choice(
                    [
                        b'{"command": "stop"}',
                        b'{"command": "resume"}',
                        b'{"t": 0.1, "pose": [NaN, 0, 250, 0, 0, 0]}',
                    ]
                )
            )
        elif r < 0.45:
            x = rng.uniform([-60, -60, 225], [60, 60, 280])
            out.append(json.dumps({"t": t, "theta": ik(platform, x).theta.tolist()}).encode())
        elif r < 0.7:
            x = rng.uniform([-90, -90, 205], [90, 90, 295])
            v = rng.uniform(-50, 50, 3)
            out.append(
                json.dumps(
                    {"t": t, "pose": [*x, *rng.uniform(-0.1, 0.1, 3)], "velocity": [*v, 0, 0, 0]}
                ).encode()
            )
        else:
            x = rng.uniform([-90, -90, 205], [90, 90, 295])
            out.append(json.dumps({"t": t, "pose": [*x, *rng.uniform(-0.1, 0.1, 3)]}).encode())
    return out


@pytest.mark.parametrize("seed", [0, 1])
def test_fuzz_over_stdin(seed):
    lines = _fuzz_lines(np.random.default_rng(seed), 250)
    done = cli(PROBLEM, stdin=b"\n".join(lines) + b"\n", timeout=300)
    assert done.returncode == 0, done.stderr
    cycles, events = parse_output(done.stdout)
    assert_accounted(events, len(lines), summary_counts(done.stderr))
    assert_setpoints_ok(cycles)


def test_fuzz_over_udp(tmp_path, udp_port, wait_until_bound):
    lines = _fuzz_lines(np.random.default_rng(7), 120)
    port = udp_port
    out = tmp_path / "o.jsonl"
    proc = subprocess.Popen(
        rss_plan_command("stream", PROBLEM, "--udp", port, "--out", out),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        preexec_fn=limit_memory,
    )
    try:
        wait_until_bound(port, 60)  # wait until the stream listens
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
            for raw in lines:  # one line per datagram; the lines' t are relative to the stream's clock
                tx.sendto(raw[:60_000], ("127.0.0.1", port))
                time.sleep(0.004)
            tx.sendto(b'{"command": "end"}', ("127.0.0.1", port))
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert b"Traceback" not in err
    cycles, events = parse_output(out.read_bytes())
    assert_accounted(events, len(lines) + 1, summary_counts(err))
    assert_setpoints_ok(cycles)


def test_an_interrupt_of_a_realtime_stream_from_stdin_exits_130_not_a_fatal_error():
    """The reader thread blocked on standard input when the stream ends: the interpreter used to abort
    closing sys.stdin ("Fatal Python error: ... could not acquire lock for <stdin>", exit 134)."""
    import signal

    p = subprocess.Popen(
        rss_plan_command("stream", ROOT / "problems" / "stream_paper.toml", "--realtime"),
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        preexec_fn=limit_memory,
    )
    try:
        p.stdin.write(b'{"t": 0, "pose": [0, 0, 252, 0, 0, 0]}\n')
        p.stdin.flush()
        for _ in range(20):  # setpoints flow (a fresh checkout compiles the kernels first)
            assert p.stdout.readline()
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)  # stdin stays open: the reader is still blocked in its read
    finally:
        p.kill()
    err = err.decode()
    assert p.returncode == 130, err
    assert "Fatal Python error" not in err and "interrupted" in err


def test_a_closed_standard_input_is_an_input_error():
    done = subprocess.run(
        rss_plan_command("stream", ROOT / "problems" / "stream_paper.toml"),
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=lambda: (limit_memory(), __import__("os").close(0)),
    )
    assert done.returncode == 2 and "standard input is closed" in done.stderr, done.stderr


def test_a_realtime_file_is_parsed_as_its_lines_come_due_not_all_at_once(tmp_path):
    """20 s of 1 kHz target lines, interrupted after about a second: the lines read are those due (all
    20000 were parsed in the first cycles, seconds late, the whole file held in memory)."""
    import signal

    lines = tmp_path / "targets.jsonl"
    lines.write_text(
        "".join(
            f'{{"t": {k / 1000:.3f}, "pose": [{0.005 * k:.4f}, 0, 250, 0, 0, 0]}}\n' for k in range(20000)
        )
    )
    p = subprocess.Popen(
        rss_plan_command("stream", ROOT / "problems" / "stream_paper.toml", "--realtime", "--in", lines),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        preexec_fn=limit_memory,
    )
    try:
        assert p.stdout.readline()  # setpoints flow (a fresh checkout compiles the kernels first)
        time.sleep(1.0)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
    finally:
        p.kill()
    err = err.decode()
    assert p.returncode == 130, err
    read = int(re.search(r"(\d+) lines read", err).group(1))
    assert 0 < read < 15000 and "unaccounted" not in err, err


def test_a_stream_line_with_a_key_given_twice_is_refused():
    """A line with two poses moved to the second without a word (json keeps the last key)."""
    from rss_plan.cli.stream import parse_line

    refused = parse_line('{"t": 0, "pose": [0, 0, 250, 0, 0, 0], "pose": [0, 0, 260, 0, 0, 0]}').refusal
    assert refused is not None and refused.text == "bad JSON: key 'pose' given twice"
