"""Torque limits in planning, [dynamics] in problem files, tau columns in trajectory files."""

from __future__ import annotations

import re

import numpy as np
import pytest

from rss_plan.dynamics import KGCM, TorqueLimits, drive_torques_from_drives
from rss_plan.errors import ProblemFileError
from rss_plan.io import read_trajectory_csv, write_trajectory_csv
from rss_plan.planning.timing import JerkOptions
from rss_plan.planning.timing.optimal import plan_trajectory
from rss_plan.problem import load_problem, plan_problem, problem_from_dict

from _repo import PROBLEMS_DIR

PROBLEMS = PROBLEMS_DIR


@pytest.fixture(scope="module")
def payload_problem():
    return load_problem(PROBLEMS / "payload_spiral.toml")


@pytest.fixture(scope="module")
def unlimited(payload_problem):
    p = payload_problem
    return plan_trajectory(
        p.platform, p.require_path(), p.limits, rate_hz=p.output.rate_hz, torque=TorqueLimits(p.dynamics)
    )


def test_shipped_problem_reads_its_dynamics(payload_problem):
    p = payload_problem
    assert p.dynamics.payload.mass == 2.0 and p.dynamics.payload.com.tolist() == [0.0, 0.0, 30.0]
    assert float(p.dynamics.rods.inertia[0]) == 2.8e-5
    np.testing.assert_allclose(p.torque_limit, 4.5 * KGCM)


def test_a_torque_limit_below_the_optimum_slows_the_spiral_and_holds(payload_problem, unlimited):
    p = payload_problem
    need = np.abs(unlimited.torque).max()
    assert need > p.torque_limit.max()  # the limit bites
    limited = plan_problem(p)
    assert limited.duration > unlimited.duration * 1.05
    # per-sample torques, recomputed independently from the drive trajectory
    tau = drive_torques_from_drives(
        p.platform,
        p.dynamics,
        limited.theta,
        limited.omega,
        limited.alpha,
        guess=(limited.position, limited.orientation),
    )
    np.testing.assert_allclose(limited.torque, tau, rtol=0, atol=1e-6 * need)
    assert (np.abs(tau) <= p.torque_limit * (1 + 1e-3)).all()
    assert limited.max_velocity_ratio <= 1 + 1e-6 and limited.max_acceleration_ratio <= 1 + 1e-6
    binding = limited.torque_binding
    ratio = np.abs(tau) / p.torque_limit
    k, i = np.unravel_index(np.argmax(ratio), ratio.shape)
    assert binding.drive == i + 1 and binding.t == limited.t[k]
    assert binding.ratio > 0.99  # it binds: the timing is not slower than it must be
    assert f"drive {i + 1}" in limited.message and "binds" in limited.message
    assert limited.feasible


def test_jerk_limited_with_torque_limit(payload_problem):
    limited = plan_problem(payload_problem, jerk=JerkOptions())
    assert limited.max_torque_ratio <= 1 + 1e-6 and limited.max_jerk_ratio <= 1 + 1e-6


def test_holding_torque_above_the_limit_is_infeasible_naming_the_drive(payload_problem):
    p = payload_problem
    result = plan_trajectory(p.platform, p.require_path(), p.limits, torque=TorqueLimits(p.dynamics, 0.1))
    assert result.status.name == "INFEASIBLE" and result.infeasible.reason.name == "HOLDING_TORQUE"
    assert re.search(r"no timing can hold .*holding torque of drive \d is", result.message)
    with pytest.raises(ValueError, match="needs a dynamics model"):
        TorqueLimits(None, 1.0)
    with pytest.raises(TypeError, match="expected torque as a TorqueLimits"):
        plan_trajectory(p.platform, p.require_path(), p.limits, torque=1.0)


def test_the_old_torque_keywords_plan_the_same_with_a_warning(payload_problem, unlimited):
    p = payload_problem
    with pytest.warns(DeprecationWarning, match=r"plan_trajectory\(dynamics=.*is deprecated"):
        old = plan_trajectory(
            p.platform, p.require_path(), p.limits, rate_hz=p.output.rate_hz, dynamics=p.dynamics
        )
    np.testing.assert_array_equal(old.torque, unlimited.torque)
    with pytest.warns(DeprecationWarning), pytest.raises(ValueError, match="needs a dynamics model"):
        plan_trajectory(p.platform, p.require_path(), p.limits, torque_limit=1.0)


def test_trajectory_csv_carries_tau_columns(tmp_path, unlimited):
    path = write_trajectory_csv(tmp_path / "t.csv", unlimited)
    header = path.read_text().splitlines()[0].split(",")
    assert header[-6:] == [f"tau_{i}" for i in range(1, 7)] and header[:2] == ["t", "x"]
    back = read_trajectory_csv(path)
    np.testing.assert_allclose(back.torque, unlimited.torque, rtol=1e-12)


SPIRAL = {
    "path": {"kind": "helix", "radius": 30.0, "omega": 0.4, "pitch": 1.5, "z0": 225.0, "s": [1.0, 20.0]}
}


@pytest.mark.parametrize(
    "tables, match",
    [
        ({"dynamics": {"payload": {"mass": 1.0, "colour": 3}}}, r"\[dynamics.payload\] colour: unknown key"),
        ({"dynamics": {"pay_load": {}}}, r"\[dynamics\] pay_load: unknown key"),
        (
            {"dynamics": {"crank": {"mass": [1, 2]}}},
            r"\[dynamics.crank\] mass: must be a list of 1 or 6 numbers",
        ),
        (
            {"dynamics": {"rod": {"mass": 0.01, "crank_end_mass": 0.005}}},
            r"\[dynamics.rod\] mass: give either",
        ),
        ({"dynamics": {"payload": {"mass": -1.0}}}, r"\[dynamics.payload\] mass: must be >= 0"),
        (
            {"dynamics": {"crank": {"mass": 0.1, "com_distance": 50, "inertia": 1e-6}}},
            r"\[dynamics.crank\] crank inertia of leg 1",
        ),
        ({"limits": {"torque": 1.0, "torque_kgcm": 10}, "dynamics": {}}, r"\[limits\] torque: give torque"),
        ({"limits": {"torque": -1.0}, "dynamics": {}}, r"\[limits\] torque: must be positive"),
        (
            {"limits": {"torque": 1.0}},
            r"\[limits\] torque and no_load_speed with \[dynamics\]: a torque limit needs a dynamics model",
        ),
    ],
)
def test_bad_dynamics_tables_name_key_and_file(tables, match):
    with pytest.raises(ProblemFileError, match=r"p\.toml: " + match):
        problem_from_dict({**SPIRAL, **tables}, "p.toml")


def test_dynamics_table_options():
    p = problem_from_dict(
        {
            **SPIRAL,
            "limits": {"torque": [1, 2, 3, 4, 5, 6]},
            "dynamics": {
                "payload": {"mass": 1.0, "inertia": [0.02, 0.02, 0.03, 0.001, 0.0, -0.002]},
                "crank": {
                    "mass": [0.03] * 6,
                    "com_distance": 20.0,
                    "inertia": 2e-5,
                    "gear_ratio": 100,
                    "rotor_inertia": 1e-8,
                },
                "rod": {"crank_end_mass": 0.004, "platform_end_mass": 0.006},
                "gravity": [0, 0, -9.81],
            },
        },
        "p.toml",
    )
    assert p.torque_limit.tolist() == [1, 2, 3, 4, 5, 6]
    assert p.dynamics.payload.inertia[1, 2] == -0.002 and p.dynamics.payload.inertia[2, 1] == -0.002
    assert float(p.dynamics.cranks.shaft_inertia[0]) == pytest.approx(2e-5 + 1e-8 * 100**2)
    assert float(p.dynamics.rods.com_fraction[0]) == pytest.approx(0.6) and p.dynamics.rods.inertia is None
    assert p.dynamics.gravity.tolist() == [0, 0, -9.81]
    assert problem_from_dict(SPIRAL).dynamics is None


def test_check_reports_torque_violations_of_a_timed_trajectory(tmp_path, capsys, payload_problem, unlimited):
    import json

    from rss_plan.cli import main

    fast = write_trajectory_csv(tmp_path / "fast.csv", unlimited)
    slow = write_trajectory_csv(tmp_path / "slow.csv", plan_problem(payload_problem))
    problem = str(PROBLEMS / "payload_spiral.toml")
    out_csv = tmp_path / "tq.csv"
    assert main(["check", problem, "--trajectory", str(fast), "--json", "--torque-out", str(out_csv)]) == 1
    report = json.loads(capsys.readouterr().out)
    ratio = np.abs(unlimited.torque) / payload_problem.torque_limit
    assert report["violations"] == int((ratio.max(1) > 1).sum()) > 0
    assert report["worst_drive"] == int(np.unravel_index(ratio.argmax(), ratio.shape)[1]) + 1
    assert report["max_ratio"] == pytest.approx(ratio.max(), rel=1e-6)
    rows = np.loadtxt(out_csv, delimiter=",", skiprows=1)
    np.testing.assert_allclose(rows[:, 7], ratio.max(1), rtol=1e-6)
    assert main(["check", problem, "--trajectory", str(slow)]) == 0
    assert "within the torque limits" in capsys.readouterr().out
    assert main(["check", str(PROBLEMS / "paper_spiral.toml"), "--trajectory", str(fast)]) == 2
