"""The streaming guard's compiled plan kernels against ruckig and the Python sampling rule they replace."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rss_plan import MotionLimits, Platform, ik
from rss_plan._kernels import chain as _kc
from rss_plan._kernels import kernel_input
from rss_plan._kernels import plan as _kp
from rss_plan.planning.streaming.backend import Backend
from rss_plan.planning.streaming.guard import _chain_params


@pytest.fixture(scope="module")
def plans():
    """Reaches (synchronised or not, moving or at rest) and brakes from random states, some braking first."""
    rng = np.random.default_rng(1)
    backend = Backend(1e-3, MotionLimits(2.0, 20.0, 400.0), math.radians(1.0))
    out = []
    for trial in range(60):
        p, v, a = (
            rng.uniform(-1, 1, 6).tolist(),
            rng.uniform(-2.5, 2.5, 6).tolist(),
            rng.uniform(-25, 25, 6).tolist(),
        )
        if trial % 3 == 0:
            plan = backend.reach(
                p, v, a, rng.uniform(-1, 1, 6).tolist(), rng.uniform(-1, 1, 6).tolist(), synchronized=True
            )
        elif trial % 3 == 1:
            plan = backend.reach(p, v, a, rng.uniform(-1, 1, 6).tolist(), [0.0] * 6, synchronized=False)
        else:
            plan = backend.brake(p, v, a, synchronized=bool(trial % 2))
        if hasattr(plan, "duration"):
            out.append((p, plan))
    return backend, out


def test_the_compiled_profile_evaluation_is_ruckigs_at_time_bit_for_bit(plans):
    backend, items = plans
    braked = 0
    for _, plan in items:
        prof = backend.packed(plan)
        braked += bool((prof[:, _kp.PR_BD] > 0).any())
        for t in [*np.linspace(0.0, plan.duration, 23), plan.duration * 1.2]:
            p, v, a = plan.at_time(float(t))
            got = [_kp.drive_state(prof, d, plan.duration, float(t)) for d in range(6)]
            assert [g[0] for g in got] == p and [g[1] for g in got] == v and [g[2] for g in got] == a
    assert braked >= 5 and len(items) >= 50  # the brake pre-profiles are exercised too


def test_the_compiled_samples_are_those_of_the_python_rule(plans):
    backend, items = plans
    for start, plan in items:
        times, thetas = backend.samples(plan, start)
        got_t, got_theta = _kp.samples(
            backend.packed(plan),
            plan.duration,
            np.array(start),
            backend.coarse_step,
            backend.bow,
            backend.check_step,
        )
        assert np.array_equal(np.array(times), got_t) and np.array_equal(thetas, got_theta)


def test_torque_times_are_the_distinct_sorted_samples_and_phase_switches(plans):
    backend, items = plans
    for start, plan in items[:10]:
        times = np.array(backend.samples(plan, start)[0])
        switches = []
        for profile in plan.profiles[0]:
            t = 0.0
            for dt in (*profile.brake.t, *profile.t):
                t += dt
                if 0.0 < t < plan.duration:
                    switches.append(t)
        assert _kp.torque_times(backend.packed(plan), plan.duration, times).tolist() == sorted(
            {*times.tolist(), *switches}
        )


def test_verify_walks_the_samples_as_the_chain_does_and_stops_at_the_first_that_fails(plans):
    backend, items = plans
    platform = Platform.paper()
    # the arrays as the guard passes them (verify: a read-only pose, limit and speeds; chain: a writable
    # guess), so that the test compiles no kernel of its own
    home = kernel_input([0.0, 0.0, 250.0, 0.0, 0.0, 0.0])
    grid = np.array([backend.coarse_step, backend.bow, backend.check_step])
    limit, speeds = kernel_input(np.ones(6)), kernel_input(np.zeros(6))
    no_torque = (np.zeros((6, 5)), np.zeros(16), limit, speeds, np.empty(8))
    outcomes = set()
    rng = np.random.default_rng(2)
    theta = ik(platform, home[:3]).theta.tolist()
    near = [  # small moves from rest at the home pose: these assemble all along
        (
            theta,
            backend.reach(
                theta,
                [0.0] * 6,
                [0.0] * 6,
                (theta + rng.uniform(-0.1, 0.1, 6)).tolist(),
                [0.0] * 6,
                synchronized=True,
            ),
        )
        for _ in range(5)
    ]
    for start, plan in items + near:
        prof = backend.packed(plan)
        params = _chain_params(60.0, 1e-10, 1e-4, 30, 0.05, 0.0, 0.0, True)
        times, thetas = _kp.samples(prof, plan.duration, np.array(start), *grid)
        poses, margins = np.empty((len(times), 6)), np.empty((len(times), 2))
        bad, code, sign = _kc.chain(platform.legs, thetas, np.array(home), params, poses, margins)
        end = np.empty(6)
        got = _kp.verify(
            platform.legs,
            prof,
            plan.duration,
            np.array(start),
            grid,
            home,
            params,
            False,
            *no_torque[:4],
            end,
            no_torque[4],
        )
        assert got[:2] == (bad, code) and got[3] == sign
        if bad >= 0:
            assert got[2] == times[bad]
        else:
            assert np.array_equal(end, poses[-1])
        outcomes.add(bad >= 0)
    assert outcomes == {True, False}  # both a refusal part way and a plan that passes


def test_the_extrema_are_those_of_the_setpoints_formula_and_ruckigs_at_time(plans):
    """At least as wide as a dense sampling of the plan, and attained to rounding (ruckig's own
    ``position_extrema`` is narrower for some of these plans and reports 0 within a brake's)."""
    backend, items = plans
    out = np.empty((6, 2))
    for _, plan in items:
        prof = backend.packed(plan)
        _kp.extrema(prof, plan.duration, out)
        ts = np.linspace(0.0, plan.duration, 4001)
        dense = np.array([plan.at_time(float(t))[0] for t in ts])
        assert (out[:, 0] <= dense.min(axis=0) + 1e-12).all() and (
            out[:, 1] >= dense.max(axis=0) - 1e-12
        ).all()
        # the sampling's own extrema are within a quadratic of the sample spacing of the exact ones
        gap = 0.5 * 20.0 * (plan.duration / 4000) ** 2 + 1e-12
        assert (out[:, 0] >= dense.min(axis=0) - gap).all() and (out[:, 1] <= dense.max(axis=0) + gap).all()
