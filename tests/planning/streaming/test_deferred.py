"""The streamer's real-time mode (``samples_per_cycle``): checks spread over the cycles after a submission."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rss_plan import MotionLimits, Platform, ik
from rss_plan._kernels import plan as _kp
from rss_plan.dynamics import TorqueLimits, drive_torques_from_drives, torque_ratios
from rss_plan.errors import ProblemFileError
from rss_plan.planning.streaming import EventKind, RejectReason, Streamer, StreamStatus, TargetStatus
from rss_plan.planning.streaming.guard import Plan
from rss_plan.problem import load_problem

from _cli import run_cli
from _repo import ROOT

PAYLOAD = ROOT / "problems" / "payload_spiral.toml"
HOME = [0.0, 0.0, 250.0, 0.0, 0.0, 0.0]
LIMITS = MotionLimits(2.0, 20.0, 400.0)


@pytest.fixture(scope="module")
def payload():
    return load_problem(PAYLOAD)


def _guarded(p, **kwargs):
    return Streamer(
        p.platform, p.limits, start=HOME, torque=TorqueLimits(p.dynamics, p.torque_limit), **kwargs
    )


def _samples_done(walk) -> int:
    return int(walk.walk[_kp.W_S] + walk.walk[_kp.W_K])


def test_a_check_split_into_steps_is_the_check_in_one_call(payload):
    """Every budget gives the one-call outcome (refusal, end pose bit for bit, sign), and no call does more
    than its budget and the torque samples of one row."""
    s = _guarded(payload)
    guard = s._guard
    backend = guard.backend
    rng = np.random.default_rng(3)
    start_theta = s.setpoint.theta.tolist()
    pose, sign = np.array(HOME), s._motion._sign
    outcomes = set()
    for trial in range(12):
        target, refusal = guard.pose_target(
            np.r_[
                rng.uniform(-8, 8, 2) * (1 + 3 * (trial % 2)),
                rng.uniform(246, 254),
                rng.uniform(-0.03, 0.03, 3),
            ],
            np.r_[rng.uniform(-5, 5, 3), 0.0, 0.0, 0.0] if trial % 2 else None,
            None,
        )
        assert refusal is None
        trajectory = backend.reach(  # some slow enough to pass, some not
            start_theta,
            [0.0] * 6,
            [0.0] * 6,
            target.theta_list,
            target.omega_list,
            synchronized=True,
            min_duration=[None, 1.0, 2.0][trial % 3],
        )
        plan = Plan(trajectory, backend.packed(trajectory))
        whole = guard.check_plan(plan, pose, sign, start_theta, torque=True)
        switches = len(_kp.torque_times(plan.prof, plan.duration, np.empty(0)))
        for budget in (1, 3, 16):
            walk = guard.start_check(plan, pose, sign, start_theta, torque=True)
            calls = 0
            while True:
                before = _samples_done(walk)
                check = guard.check_steps(walk, budget)
                calls += 1
                if check is None:
                    assert before < _samples_done(walk) <= before + budget + switches + 1
                else:
                    break
            assert check.refusal == whole.refusal and check.end_sign == whole.end_sign
            assert np.array_equal(check.end_pose, whole.end_pose)
            if budget == 1 and whole.refusal is None:
                assert calls > 10  # split indeed
        outcomes.add(whole.refusal is None)
    assert outcomes == {True, False}  # plans that pass and plans refused part way (torque)


def _events(s):
    return [(e.kind, e.tag, e.cause) for e in s.pop_events()]


def test_a_target_from_rest_is_the_default_modes_motion_a_few_cycles_later():
    platform = Platform.paper()
    now = Streamer(platform, LIMITS)
    later = Streamer(platform, LIMITS, samples_per_cycle=16)
    assert now.submit_pose([10.0, -5.0, 255.0], [0.02, 0.0, 0.1], tag="a").accepted
    verdict = later.submit_pose([10.0, -5.0, 255.0], [0.02, 0.0, 0.1], tag="a")
    assert verdict.status == TargetStatus.CHECKING and verdict.theta is not None and not verdict.accepted
    first = [now.step() for _ in range(1500)]
    second = [later.step() for _ in range(1500)]
    shift = next(k for k, sp in enumerate(second) if sp.status == StreamStatus.MOVING)
    assert 1 <= shift <= 40
    assert all(sp.status == StreamStatus.IDLE for sp in second[:shift])
    for a, b in zip(first, second[shift:]):  # the same plan from the same rest (to the rounding of t - start)
        assert np.allclose(a.theta, b.theta, rtol=0, atol=1e-12)
        assert np.allclose(a.omega, b.omega, rtol=0, atol=1e-10)
    assert _events(later) == [(EventKind.ACTIVATED, "a", None), (EventKind.SETTLED, "a", None)]


def _lissajous(s, cycles, burst=True):
    """100 Hz moving targets along a Lissajous figure, a burst of three at rest each second: every setpoint,
    and the outcome of each valid target."""
    setpoints, outcome, verdicts = [], {}, {}
    tag = 0
    for k in range(cycles):
        if k % 10 == 0 and k:
            t = k * 1e-3
            pos = [35 * math.sin(1.2 * t), 25 * math.sin(2.4 * t), 250 + 8 * math.sin(0.8 * t)]
            vel = [42 * math.cos(1.2 * t), 60 * math.cos(2.4 * t), 6.4 * math.cos(0.8 * t)]
            verdicts[tag] = s.submit_pose(pos, [0, 0, 0.1 * math.sin(1.2 * t)], velocity=vel, tag=tag)
            tag += 1
            if burst and k % 1000 == 0:
                for dz in (1.0, 2.0, 3.0):
                    verdicts[tag] = s.submit_pose([pos[0], pos[1], pos[2] + dz], tag=tag)
                    tag += 1
        setpoints.append(s.step())
        for e in s.pop_events():
            if e.kind in (EventKind.ACTIVATED, EventKind.REJECTED, EventKind.SUPERSEDED):
                assert e.tag not in outcome, f"two outcomes for target {e.tag}"
                outcome[e.tag] = e
    return setpoints, outcome, verdicts


def test_every_checked_target_gets_one_outcome_and_the_motion_stays_in_range_and_continuous():
    platform = Platform.paper()
    s = Streamer(platform, LIMITS, samples_per_cycle=6)
    setpoints, outcome, verdicts = _lissajous(s, 2600)
    for _ in range(3000):  # to rest
        setpoints.append(s.step())
        for e in s.pop_events():
            if e.kind in (EventKind.ACTIVATED, EventKind.REJECTED, EventKind.SUPERSEDED):
                outcome[e.tag] = e
    assert setpoints[-1].status == StreamStatus.IDLE and not s.pending
    checking = {tag for tag, v in verdicts.items() if v.status == TargetStatus.CHECKING}
    assert checking == set(outcome) and len(checking) == len(verdicts)
    kinds = [e.kind for e in outcome.values()]
    assert kinds.count(EventKind.ACTIVATED) > 0.6 * len(kinds)  # a 100 Hz stream is mostly followed
    assert kinds.count(EventKind.SUPERSEDED) >= 2 * 2  # two of each burst at least
    theta = np.array([sp.theta for sp in setpoints])
    omega = np.array([sp.omega for sp in setpoints])
    lo, hi = platform.drive_limits[:, 0], platform.drive_limits[:, 1]
    assert (theta >= lo).all() and (theta <= hi).all() and all(sp.assembled for sp in setpoints)
    assert (np.abs(omega) <= LIMITS.velocity * (1 + 1e-9)).all()
    # continuous across every switch: no step larger than the velocity limit allows
    assert (np.abs(np.diff(theta, axis=0)) <= LIMITS.velocity * 1e-3 * (1 + 1e-6)).all()
    assert (np.abs(np.diff(omega, axis=0)) <= LIMITS.acceleration * 1e-3 * (1 + 1e-6)).all()


def test_with_the_torque_guard_refusals_come_as_events_and_accepted_motion_stays_within_the_limit(payload):
    p = payload
    s = _guarded(p, samples_per_cycle=6)
    setpoints, outcome, verdicts = _lissajous(s, 2100, burst=False)
    causes = {e.cause for e in outcome.values() if e.kind == EventKind.REJECTED}
    assert RejectReason.TORQUE_LIMIT in causes
    assert any(e.kind == EventKind.ACTIVATED for e in outcome.values())
    theta = np.array([sp.theta for sp in setpoints])
    omega = np.array([sp.omega for sp in setpoints])
    alpha = np.array([sp.alpha for sp in setpoints])
    poses = np.array([np.r_[sp.position, sp.orientation] for sp in setpoints])
    tau = drive_torques_from_drives(
        p.platform, p.dynamics, theta, omega, alpha, guess=(poses[:, :3], poses[:, 3:])
    )
    assert torque_ratios(tau, omega, p.torque_limit).max() <= 1.0 + 1e-6


def test_a_target_that_is_bad_where_it_is_is_still_refused_at_once():
    s = Streamer(Platform.paper(), LIMITS, samples_per_cycle=4)
    verdict = s.submit_pose([500.0, 0.0, 250.0])
    assert verdict.status == TargetStatus.REJECTED and verdict.cause == RejectReason.UNREACHABLE
    assert s.submit_pose([np.nan, 0.0, 250.0]).cause == RejectReason.NON_FINITE
    assert s.submit_theta([2.0] * 6).cause == RejectReason.OUT_OF_RANGE
    assert not s.pending and _events(s) == []


def test_a_newer_target_replaces_the_one_waiting_not_the_one_being_checked():
    s = Streamer(Platform.paper(), LIMITS, samples_per_cycle=2)
    for tag, z in enumerate((252.0, 254.0, 256.0)):
        assert s.submit_pose([0.0, 0.0, z], tag=tag).status == TargetStatus.CHECKING
    assert s.pending
    assert _events(s) == [(EventKind.SUPERSEDED, 1, None)]
    for _ in range(2000):
        s.step()
    assert _events(s) == [
        (EventKind.ACTIVATED, 0, None),
        (EventKind.ACTIVATED, 2, None),
        (EventKind.SETTLED, 2, None),
    ]
    assert np.allclose(s.setpoint.position, [0.0, 0.0, 256.0], atol=1e-6)


def test_a_stop_drops_the_targets_being_checked():
    s = Streamer(Platform.paper(), LIMITS, samples_per_cycle=2)
    s.submit_pose([0.0, 0.0, 252.0], tag="a")
    s.submit_pose([0.0, 0.0, 254.0], tag="b")
    s.step()
    assert s.stop().accepted
    assert [(k, t, c) for k, t, c in _events(s) if k == EventKind.REJECTED] == [
        (EventKind.REJECTED, "a", RejectReason.DROPPED_BY_STOP),
        (EventKind.REJECTED, "b", RejectReason.DROPPED_BY_STOP),
    ]
    assert not s.pending and s.submit_pose([0.0, 0.0, 252.0]).cause == RejectReason.STOPPED
    for _ in range(50):
        assert s.step().status in (StreamStatus.STOPPED, StreamStatus.IDLE)


def test_a_moving_target_whose_brake_is_unsafe_is_approached_to_rest_instead():
    """At the workspace edge, moving outward (as the default mode's test of the same): the brake past the
    target would leave the workspace."""
    platform = Platform.paper()
    edge = _edge_x(platform)
    s = Streamer(platform, LIMITS, samples_per_cycle=8)
    verdict = s.submit_pose([edge - 0.5, 0, 250], velocity=[20.0, 0, 0], tag="edge")
    assert verdict.status == TargetStatus.CHECKING
    setpoints = [s.step() for _ in range(2000)]
    events = [e for e in s.pop_events() if e.kind in (EventKind.ADJUSTED, EventKind.ACTIVATED)]
    assert [(e.kind, e.tag) for e in events] == [(EventKind.ADJUSTED, "edge"), (EventKind.ACTIVATED, "edge")]
    assert "the brake past the target velocity is not safe" in events[0].reason
    assert events[0].reason.endswith("stopping on the target instead")
    assert np.array_equal(s.setpoint.theta, verdict.theta) and s.status == StreamStatus.IDLE
    assert all(sp.assembled for sp in setpoints)


def _edge_x(platform) -> float:
    """The largest x (0.1 mm steps) at y = 0, z = 250 mm that the platform reaches."""
    xs = np.arange(0.0, 200.0, 0.1)
    feasible = ik(platform, np.c_[xs, np.zeros_like(xs), np.full_like(xs, 250.0)]).feasible
    return float(xs[np.argmin(feasible) - 1])


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "8", 10**7])
def test_samples_per_cycle_must_be_a_positive_integer(bad):
    with pytest.raises(ValueError, match="samples_per_cycle"):
        Streamer(Platform.paper(), LIMITS, samples_per_cycle=bad)


def _problem_file(tmp_path, stream_keys: str):
    path = tmp_path / "s.toml"
    path.write_text(
        PAYLOAD.read_text().replace(
            "[output]", f"[stream]\ninitial_pose = [0, 0, 250, 0, 0, 0]\n{stream_keys}\n\n[output]"
        )
    )
    return path


def test_the_problem_key_turns_the_real_time_mode_on_and_is_checked(tmp_path):
    s = Streamer.from_problem(load_problem(_problem_file(tmp_path, "samples_per_cycle = 6")))
    assert s.samples_per_cycle == 6 and s.submit_pose([2.0, 0.0, 250.0]).status == TargetStatus.CHECKING
    assert Streamer.from_problem(load_problem(_problem_file(tmp_path, ""))).samples_per_cycle is None
    for bad in ("0", "2.5", "true", '"6"'):
        with pytest.raises(
            ProblemFileError, match=r"\[stream\] samples_per_cycle: must be an integer from 1"
        ):
            load_problem(_problem_file(tmp_path, f"samples_per_cycle = {bad}"))


def test_cli_stream_in_the_real_time_mode_accounts_for_every_line(tmp_path):
    problem = _problem_file(tmp_path, "torque_guard = true\nsamples_per_cycle = 6")
    lines = (
        b'{"t": 0.0, "pose": [0, 30, 260, 0, 0, 0]}\n'  # more torque than the limit: refused later
        b'{"t": 0.1, "pose": [2, 0, 250, 0, 0, 0]}\n'
        b'{"t": 0.1, "pose": [3, 0, 250, 0, 0, 0]}\n'  # (the one before is being checked: this waits)
        b'{"t": 0.1, "pose": [4, 0, 250, 0, 0, 0]}\n'  # replaces the waiting one
        b'{"t": 0.2, "pose": [900, 0, 250, 0, 0, 0]}\n'  # refused at once
    )
    done = run_cli("stream", problem, input=lines, timeout=300, memory=False)
    err = done.stderr.decode()
    assert "Traceback" not in err and done.returncode == 0, err
    events = {}
    for x in done.stdout.decode().splitlines():
        if '"event"' in x:
            e = json.loads(x)
            events.setdefault(e["event"], []).append(e.get("line"))
    assert events["rejected"] == [1, 5] and events["superseded"] == [3] and events["activated"] == [2, 4]
    assert "5 lines read: 2 accepted, 2 rejected" in err and "1 superseded" in err
    setpoints = [json.loads(x) for x in done.stdout.decode().splitlines() if '"theta"' in x]
    assert setpoints[-1]["omega"] == [0.0] * 6


def test_a_target_refused_while_a_newer_one_waits_is_rejected_with_its_reason(payload):
    s = _guarded(payload, samples_per_cycle=6)
    s.submit_pose([10.957, -18.417, 217.663], [-0.193, 0.125, 0.165], tag="bad")  # over the torque limit
    s.step()
    s.submit_pose([0.0, 0.0, 251.0], tag="ok")
    outcomes = []
    for _ in range(400):
        s.step()
        outcomes += [(e.kind, e.tag, e.cause) for e in s.pop_events() if e.kind != EventKind.SETTLED]
    assert outcomes == [
        (EventKind.REJECTED, "bad", RejectReason.TORQUE_LIMIT),
        (EventKind.ACTIVATED, "ok", None),
    ]


def test_the_target_timeout_runs_from_the_switch_not_the_submission():
    """At 10 Hz the checks take longer than the timeout: the target must still be reached."""
    s = Streamer(Platform.paper(), LIMITS, 0.1, samples_per_cycle=6, target_timeout=0.5)
    s.submit_pose([10.0, 0.0, 255.0], tag="t")
    for _ in range(60):
        s.step()
    kinds = [e.kind for e in s.pop_events()]
    assert kinds == [EventKind.ACTIVATED, EventKind.SETTLED], kinds
    assert np.allclose(s.setpoint.position, [10.0, 0.0, 255.0], atol=1e-6)


def test_a_long_check_does_not_slow_the_targets_after_it():
    s = Streamer(Platform.paper(), LIMITS, samples_per_cycle=6)
    s.submit_pose([0.0, 0.0, 256.0], duration=60.0, tag="long")  # a check of hundreds of cycles
    k = 0
    while not [e for e in s.pop_events() if e.kind == EventKind.ACTIVATED]:
        s.step()
        k += 1
    assert k > 100
    s.stop()
    while s.step().status != StreamStatus.STOPPED:
        pass
    s.resume()
    s.pop_events()
    s.submit_pose([5.0, 0.0, 255.0], tag="next")
    k = 0
    while not [e for e in s.pop_events() if e.kind == EventKind.ACTIVATED]:
        s.step()
        k += 1
    assert k <= 20


@pytest.mark.parametrize("bad", [True, "x", 0, -1.0, float("nan")])
def test_the_target_timeout_setter_checks_as_the_constructor_does(bad):
    s = Streamer(Platform.paper(), LIMITS)
    with pytest.raises(ValueError, match="target_timeout must be positive"):
        s.target_timeout = bad
