"""The speed-torque line |tau| <= tau_stall (1 - |omega| / omega_no_load) in planning, in problem files and in
check."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rss_plan.cli import main
from rss_plan.dynamics import TorqueLimits, drive_torques_from_drives
from rss_plan.errors import ProblemFileError
from rss_plan.io import write_trajectory_csv
from rss_plan.planning.timing import JerkOptions
from rss_plan.planning.timing.optimal import plan_trajectory
from rss_plan.problem import load_problem, problem_from_dict

from _repo import ROOT

PAYLOAD = ROOT / "problems" / "payload_spiral.toml"
NO_LOAD = np.array([8.0, 7.5, 8.0, 9.0, 8.0, 7.0])  # rad/s, per drive


@pytest.fixture(scope="module")
def payload():
    return load_problem(PAYLOAD)


@pytest.fixture(scope="module")
def flat(payload):
    p = payload
    return plan_trajectory(
        p.platform, p.require_path(), p.limits, torque=TorqueLimits(p.dynamics, p.torque_limit)
    )


@pytest.fixture(scope="module")
def line(payload):
    p = payload
    return plan_trajectory(
        p.platform, p.require_path(), p.limits, torque=TorqueLimits(p.dynamics, p.torque_limit, NO_LOAD)
    )


def _line_ratio(p, result):
    """|tau| / (tau_stall (1 - |omega| / omega0)) per sample and drive, from the samples alone."""
    tau = drive_torques_from_drives(
        p.platform,
        p.dynamics,
        result.theta,
        result.omega,
        result.alpha,
        guess=(result.position, result.orientation),
    )
    capacity = p.torque_limit * (1 - np.abs(result.omega) / NO_LOAD)
    assert (capacity > 0).all()
    return np.abs(tau) / capacity, tau


def test_a_plan_under_the_line_keeps_every_sample_within_it_and_is_slower(payload, flat, line):
    ratio, tau = _line_ratio(payload, line)
    assert ratio.max() <= 1 + 1e-3
    assert line.duration > flat.duration * 1.05
    # the flat plan breaks the line: the line is what slows it
    assert _line_ratio(payload, flat)[0].max() > 1.05
    np.testing.assert_allclose(line.torque, tau, rtol=0, atol=1e-6 * np.abs(tau).max())
    assert line.max_velocity_ratio <= 1 + 1e-6 and line.max_acceleration_ratio <= 1 + 1e-6
    assert line.feasible and line.max_torque_ratio == pytest.approx(ratio.max(), rel=1e-9)
    assert line.time_scale < 1.01  # the tangent bounds already give toppra a timing within the line, nearly


def test_the_binding_drive_is_reported(payload, line):
    ratio, _ = _line_ratio(payload, line)
    k, i = np.unravel_index(np.argmax(ratio), ratio.shape)
    binding = line.torque_binding
    assert binding.drive == i + 1 and binding.t == line.t[k] and binding.ratio > 0.99
    assert (
        f"binds: drive {i + 1} at t = {line.t[k]:.4f} s" in line.message
        and "on its speed-torque line" in line.message
    )
    assert line.summary()["no_load_speed_rad_s"] == NO_LOAD.tolist()


def test_jerk_limited_under_the_line(payload):
    p = payload
    r = plan_trajectory(
        p.platform,
        p.require_path(),
        p.limits,
        torque=TorqueLimits(p.dynamics, p.torque_limit, 8.0),
        jerk=JerkOptions(),
    )
    assert r.max_torque_ratio <= 1 + 1e-6 and r.max_jerk_ratio <= 1 + 1e-6


def test_no_load_speed_arguments(payload):
    p = payload
    with pytest.raises(ValueError, match="speed-torque line of a torque limit: give the limit"):
        TorqueLimits(p.dynamics, no_load_speed=8.0)
    with pytest.raises(ValueError, match="no-load speed"):
        TorqueLimits(p.dynamics, 0.5, no_load_speed=-1.0)
    with pytest.raises(ValueError, match=r"no-load speed \[rad/s\] of shape \(6,\)"):
        TorqueLimits(p.dynamics, 0.5, no_load_speed=[1.0, 2.0])
    with pytest.raises(TypeError, match="expected the model as a DynamicsModel"):
        TorqueLimits("model", 0.5)


def _with_line(tmp_path, value: str, name: str = "line.toml") -> Path:
    path = tmp_path / name
    path.write_text(
        PAYLOAD.read_text().replace("torque_kgcm = 4.5", f"torque_kgcm = 4.5\nno_load_speed = {value}")
    )
    return path


def test_problem_files_carry_the_line_and_check_holds_samples_to_it_exactly(
    tmp_path, capsys, payload, flat, line
):
    problem = _with_line(tmp_path, str(NO_LOAD.tolist()))
    assert load_problem(problem).no_load_speed.tolist() == NO_LOAD.tolist()
    assert load_problem(_with_line(tmp_path, "6.5", "one.toml")).no_load_speed.tolist() == [6.5] * 6
    fast = write_trajectory_csv(tmp_path / "flat.csv", flat)
    assert main(["check", str(problem), "--trajectory", str(fast), "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    ratio, _ = _line_ratio(payload, flat)
    assert report["max_ratio"] == pytest.approx(ratio.max(), rel=1e-6)
    assert report["violations"] == int((ratio.max(axis=1) > 1).sum())
    slow = write_trajectory_csv(tmp_path / "line.csv", line)
    assert main(["check", str(problem), "--trajectory", str(slow)]) == 0
    # the flat check of the same plan allows more: the line is checked, not the flat limit
    assert main(["check", str(PAYLOAD), "--trajectory", str(fast)]) == 0
    capsys.readouterr()


@pytest.mark.parametrize(
    "limits, match",
    [
        (
            {"no_load_speed": 5.0},
            (
                r"\[limits\] torque and no_load_speed with \[dynamics\]: a no-load speed is the speed-torque"
                r" line"
            ),
        ),
        (
            {"torque": 0.5, "no_load_speed": 0.0},
            r"\[limits\] no_load_speed: must be from 1e-06 to 10000 rad/s",
        ),
        (
            {"torque": 0.5, "no_load_speed": [1.0, 2.0]},
            r"\[limits\] no_load_speed: must be a list of 1 or 6 numbers",
        ),
        ({"torque": 0.5, "no_load_speed": float("inf")}, r"\[limits\] no_load_speed: must be from"),
    ],
)
def test_bad_no_load_speeds_name_key_and_file(limits, match):
    with pytest.raises(ProblemFileError, match=r"p\.toml: " + match):
        problem_from_dict({"limits": limits, "dynamics": {}}, "p.toml")
