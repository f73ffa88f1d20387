"""The kernels' own atan2, sin and cos (rss_plan._kernels.trig), and the chunked batch IK built on them.

The reference is numpy's long double (80-bit x87 on x86-64 Linux, about
three more decimal digits than a double), so an error in units of the last
place of a double is measured, not compared with another rounding.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from rss_plan import Platform, ik
from rss_plan._kernels import trig

pytestmark = pytest.mark.skipif(
    np.finfo(np.longdouble).nmant < 63, reason="needs an 80-bit long double for the reference"
)


@numba.njit(error_model="numpy")
def _atan2_loop(y, x, out):
    for j in range(y.shape[0]):  # a loop LLVM vectorises
        out[j] = trig.atan2(y[j], x[j])


@numba.njit
def _atan2_scalar(y, x, out):
    for j in range(y.shape[0]):  # python error model: not vectorised, and no division error either
        out[j] = trig.atan2(y[j], x[j])
        if y[j] > 1e300:
            out[j] += 0.0


@numba.njit(error_model="numpy")
def _sincos_loop(t, s, c):
    for j in range(t.shape[0]):
        s[j], c[j] = trig.sincos(t[j])
    for j in range(t.shape[0]):
        s[j], c[j] = trig.sincos_fix(t[j], s[j], c[j])


def _ulps(value, reference):
    ref = np.asarray(reference, dtype=np.longdouble)
    spacing = np.spacing(np.abs(ref).astype(np.float64)).astype(np.longdouble)
    return np.abs((value.astype(np.longdouble) - ref) / spacing)


def _pairs(rng, n):
    scale = np.exp(rng.normal(size=n) * 4.0)
    y = rng.normal(size=n) * scale
    x = rng.normal(size=n)
    return y, x


def test_atan2_is_within_two_ulps_everywhere():
    rng = np.random.default_rng(3)
    y, x = _pairs(rng, 400_000)
    out = np.empty_like(y)
    _atan2_loop(y, x, out)
    reference = np.arctan2(y.astype(np.longdouble), x.astype(np.longdouble))
    assert _ulps(out, reference).max() < 2.0
    assert np.abs(out - np.arctan2(y, x)).max() <= 4.5e-16  # and the C library's to two ulps of pi


def test_atan2_octant_boundaries_and_reduction_edges():
    t = np.array([7 / 16, 11 / 16, 1.0, 0.5, 1e-300, 1e-17, 0.4374999999999, 0.6875000000001])
    y = np.concatenate([t, -t, t, -t, 1 / t, -1 / t])
    x = np.concatenate([np.ones(16), -np.ones(16), np.ones(8), -np.ones(8)])
    out = np.empty_like(y)
    _atan2_loop(y, x, out)
    reference = np.arctan2(y.astype(np.longdouble), x.astype(np.longdouble))
    assert _ulps(out, reference).max() < 2.0


def test_atan2_special_values_are_the_c_standards():
    values = [0.0, -0.0, 1.0, -1.0, math.inf, -math.inf, math.nan, 5e-324, 1e308, -1e-310]
    y, x = (a.ravel() for a in np.meshgrid(values, values))
    fast, scalar = np.empty_like(y), np.empty_like(y)
    _atan2_loop(y, x, fast)
    _atan2_scalar(y, x, scalar)
    for got in (fast, scalar):
        for a, b, g in zip(y, x, got):
            want = math.atan2(a, b)
            if math.isnan(want):
                assert math.isnan(g), (a, b)
            else:
                assert abs(g - want) <= 4.5e-16 and math.copysign(1.0, g) == math.copysign(1.0, want), (a, b)


@pytest.mark.parametrize("scale", [0.7, 3.0, 100.0, 8e5])
def test_sin_and_cos_are_within_one_ulp(scale):
    t = np.random.default_rng(5).uniform(-scale, scale, 300_000)
    s, c = np.empty_like(t), np.empty_like(t)
    _sincos_loop(t, s, c)
    tl = t.astype(np.longdouble)
    assert _ulps(s, np.sin(tl)).max() < 1.0
    assert _ulps(c, np.cos(tl)).max() < 1.0


def test_sin_and_cos_of_special_and_huge_angles():
    t = np.array(
        [0.0, -0.0, math.pi / 4, -math.pi / 2, math.pi, 1e6, -3e9, 1e300, math.inf, -math.inf, math.nan]
    )
    s, c = np.empty_like(t), np.empty_like(t)
    _sincos_loop(t, s, c)
    with np.errstate(invalid="ignore"):
        np.testing.assert_allclose(s, np.sin(t), rtol=0, atol=2.3e-16)
        np.testing.assert_allclose(c, np.cos(t), rtol=0, atol=2.3e-16)
    assert math.copysign(1.0, s[1]) == -1.0  # sin(-0) = -0


@pytest.mark.parametrize("n", [1, 127, 128, 129, 1000, 2049, 5000])
def test_chunked_batch_ik_equals_the_single_pose_path_bit_for_bit(n):
    """The batch kernel's passes (its atan2 vectorised) give the single-pose kernel's angles exactly."""
    p = Platform.paper()
    rng = np.random.default_rng(n)
    pos = rng.uniform([-150, -150, 150], [150, 150, 330], (n, 3))
    rpy = rng.uniform(-0.8, 0.8, (n, 3))
    pos[::37] = np.nan
    rpy[::41, 1] = np.inf
    rpy[::43, 2] = 1e7  # beyond the kernels' own reduction: the C library's sin and cos
    batch = ik(p, pos, rpy)
    for j in range(0, n, max(1, n // 60)):
        one = ik(p, pos[j].tolist(), rpy[j].tolist())
        np.testing.assert_array_equal(batch.theta[j], one.theta)
        np.testing.assert_array_equal(batch.status[j], one.status)
        np.testing.assert_array_equal(batch.closure_margin[j], one.closure_margin)


@pytest.mark.parametrize("form", ["none", "quaternion", "matrix", "paper"])
def test_chunked_batch_ik_other_orientation_forms(form):
    """Poses without rotation, as quaternions and as matrices, and the paper's planar form, chunk by chunk."""
    from scipy.spatial.transform import Rotation

    p = Platform.paper()
    rng = np.random.default_rng(11)
    n = 700
    pos = rng.uniform([-60, -60, 210], [60, 60, 290], (n, 3))
    rot = Rotation.from_euler("xyz", rng.uniform(-0.3, 0.3, (n, 3)))
    orientation = {"none": None, "quaternion": rot.as_quat(), "matrix": rot.as_matrix(), "paper": rot}[form]
    method = "paper" if form == "paper" else "exact"
    batch = ik(p, pos, orientation, method=method)
    for j in range(0, n, 23):
        one = ik(p, pos[j], None if orientation is None else orientation[j], method=method)
        np.testing.assert_array_equal(batch.theta[j], one.theta)
        np.testing.assert_array_equal(batch.status[j], one.status)
    # and the libm-based formulas of the conventions, to rounding
    matrices = np.eye(3)[None] if orientation is None else rot.as_matrix()
    d = np.einsum("nab,ib->nia", np.broadcast_to(matrices, (n, 3, 3)), p.platform_joints) + pos[:, None]
    d -= p.base_joints
    k = (np.sum(d * d, axis=-1) + p.crank_lengths**2 - p.rod_lengths**2) / (2 * p.crank_lengths)
    a = np.sum(d * p.crank_directions, axis=-1)
    if method == "paper":
        rho = np.linalg.norm(d, axis=-1)
    else:
        rho = np.hypot(a, d[..., 2])
    with np.errstate(invalid="ignore"):
        theta = np.arctan2(a, d[..., 2]) - p.branches * np.arccos(k / rho)
    theta = np.remainder(theta + np.pi, 2 * np.pi) - np.pi
    assert np.nanmax(np.abs(batch.theta - np.where(np.abs(k) <= rho, theta, np.nan))) < 1e-12
