"""The streaming guard's compiled plan kernels against ruckig and the Python sampling rule they replace."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rss_plan import MotionLimits
from rss_plan._kernels import plan as _kp
from rss_plan.planning.streaming.backend import Backend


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
