"""General drive shaft axes: a zero direction w_i per leg, u_i perpendicular to it
(Platform.zero_directions)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rss_plan import Platform, closure_residual, crank_tips, drive_derivatives, fk, ik, jacobian
from rss_plan.analysis.workspace import ZoneOptions, operating_zone
from rss_plan.errors import GeometryError
from rss_plan.kinematics.core import LegStatus

PAPER = Platform.paper()
HOME = np.array([0.0, 0.0, 250.0])


def rezeroed(platform: Platform, delta) -> Platform:
    """The same mechanism with each crank's zero turned by delta [rad] about its shaft: theta' = theta -
    delta."""
    delta = np.broadcast_to(np.asarray(delta, dtype=float), (6,))[:, None]
    u, w = platform.crank_directions, platform.crank_zero_directions
    return Platform(
        platform.base_joints,
        platform.platform_joints,
        np.cos(delta) * u - np.sin(delta) * w,
        platform.crank_lengths,
        platform.rod_lengths,
        platform.branches,
        platform.drive_limits - delta,
        name="rezeroed",
        zero_directions=np.cos(delta) * w + np.sin(delta) * u,
    )


def tilted(platform: Platform, degrees: float, seed: int = 3) -> Platform:
    """Each leg's crank plane (u_i, w_i) turned by ``degrees`` about an axis near u_i: shafts out of
    horizontal."""
    rng = np.random.default_rng(seed)
    axes = np.array(platform.crank_directions) + rng.normal(scale=0.3, size=(6, 3))
    rot = Rotation.from_rotvec(np.radians(degrees) * axes / np.linalg.norm(axes, axis=1, keepdims=True))
    return Platform(
        platform.base_joints,
        platform.platform_joints,
        rot.apply(np.array(platform.crank_directions)),
        platform.crank_lengths,
        platform.rod_lengths,
        platform.branches,
        platform.drive_limits,
        name="tilted",
        zero_directions=rot.apply(np.array(platform.crank_zero_directions)),
    )


TILTED = tilted(PAPER, 20.0)


def reference_ik(platform: Platform, positions, rpy) -> tuple[np.ndarray, np.ndarray]:
    """(theta (n, 6), within range (n, 6)) from the textbook formula, in numpy, with the arc test."""
    rot = Rotation.from_euler("xyz", rpy).as_matrix()
    d = np.einsum("nab,ib->nia", rot, platform.platform_joints) + positions[:, None, :] - platform.base_joints
    l1, l2 = platform.crank_lengths, platform.rod_lengths
    k = (np.sum(d * d, axis=-1) + l1**2 - l2**2) / (2 * l1)
    a = np.einsum("nia,ia->ni", d, platform.crank_directions)
    b = np.einsum("nia,ia->ni", d, platform.crank_zero_directions)
    rho = np.hypot(a, b)
    with np.errstate(invalid="ignore"):
        theta = np.arctan2(a, b) - platform.branches * np.arccos(k / rho)
    lo, hi = platform.drive_limits[:, 0], platform.drive_limits[:, 1]
    mid = 0.5 * (lo + hi)
    theta = mid - np.remainder(mid - theta + math.pi, 2 * math.pi) + math.pi  # mid + wrap into (-pi, pi]
    with np.errstate(invalid="ignore"):
        return theta, (lo <= theta) & (theta <= hi)


def random_poses(rng, n, spread=(25.0, 25.0, 20.0), angle=0.12, centre=HOME):
    pos = centre + rng.uniform(-1, 1, (n, 3)) * spread
    rpy = rng.uniform(-angle, angle, (n, 3))
    return pos, rpy


def feasible_poses(platform, rng, n):
    pos, rpy = random_poses(rng, 4 * n)
    ok = ik(platform, pos, rpy).feasible
    assert ok.sum() >= n, f"only {ok.sum()} of {4 * n} random poses feasible on {platform.name}"
    return pos[ok][:n], rpy[ok][:n]


# ---------------------------------------------------------------------------
# the geometry
# ---------------------------------------------------------------------------
def test_tilted_platform_really_has_tilted_shafts():
    assert not TILTED.vertical_cranks and PAPER.vertical_cranks
    assert np.abs(TILTED.shaft_axes[:, 2]).min() > 0.15  # out of horizontal
    assert np.allclose(np.linalg.norm(TILTED.shaft_axes, axis=1), 1.0)
    assert np.allclose(
        np.einsum("ia,ia->i", TILTED.crank_directions, TILTED.crank_zero_directions), 0.0, atol=1e-12
    )


def test_default_shaft_axes_are_e_z_cross_u():
    assert PAPER.zero_directions is None
    assert np.array_equal(PAPER.crank_zero_directions, np.tile([0.0, 0.0, 1.0], (6, 1)))
    assert np.allclose(PAPER.shaft_axes, np.cross([0.0, 0.0, 1.0], PAPER.crank_directions))


@pytest.mark.parametrize("platform", [PAPER, TILTED], ids=["paper", "tilted"])
def test_positive_theta_is_the_right_hand_rotation_about_the_shaft(platform):
    rng = np.random.default_rng(1)
    theta = rng.uniform(-1.0, 1.0, 6)
    eps = 1e-3
    before = crank_tips(platform, theta) - platform.base_joints
    after = crank_tips(platform, theta + eps) - platform.base_joints
    turned = Rotation.from_rotvec(eps * platform.shaft_axes).apply(before)
    assert np.abs(after - turned).max() < 1e-9
    # theta = 0 points along w, theta = pi/2 along u
    l1 = platform.crank_lengths[:, None]
    assert np.allclose(
        crank_tips(platform, np.zeros(6)) - platform.base_joints, l1 * platform.crank_zero_directions
    )
    assert np.allclose(
        crank_tips(platform, np.full(6, math.pi / 2)) - platform.base_joints, l1 * platform.crank_directions
    )


def test_bad_zero_directions_are_geometry_errors_naming_the_leg():
    w = np.tile([0.0, 0.0, 1.0], (6, 1))
    bad = w.copy()
    bad[2] = [0.0, 0.0, 2.0]
    with pytest.raises(GeometryError, match="zero_direction of leg 3 must be a unit vector"):
        Platform(
            PAPER.base_joints, PAPER.platform_joints, PAPER.crank_directions, 68, 168, zero_directions=bad
        )
    lean = w.copy()
    lean[4] = [0.6, 0.0, 0.8]  # not perpendicular to u_5 = (-sin g, cos g, 0) at g = 270 deg: u_5 = (1, 0, 0)
    with pytest.raises(GeometryError, match="crank_direction of leg 5 must be a unit vector perpendicular"):
        Platform(
            PAPER.base_joints, PAPER.platform_joints, PAPER.crank_directions, 68, 168, zero_directions=lean
        )
    nan = w.copy()
    nan[0, 0] = np.nan
    with pytest.raises(GeometryError, match="zero_direction of leg 1 is not finite"):
        Platform(
            PAPER.base_joints, PAPER.platform_joints, PAPER.crank_directions, 68, 168, zero_directions=nan
        )


def test_explicit_e_z_gives_the_default_bit_for_bit():
    explicit = Platform(
        PAPER.base_joints,
        PAPER.platform_joints,
        PAPER.crank_directions,
        68,
        168,
        zero_directions=np.tile([0.0, 0.0, 1.0], (6, 1)),
    )
    assert explicit.vertical_cranks
    pos, rpy = random_poses(np.random.default_rng(2), 500)
    assert np.array_equal(ik(explicit, pos, rpy).theta, ik(PAPER, pos, rpy).theta, equal_nan=True)


def test_with_drive_limits_keeps_the_zero_directions():
    other = TILTED.with_drive_limits((-1.0, 1.0))
    assert np.array_equal(other.crank_zero_directions, TILTED.crank_zero_directions)
    assert np.array_equal(other.shaft_axes, TILTED.shaft_axes)


# ---------------------------------------------------------------------------
# kinematics on tilted shafts
# ---------------------------------------------------------------------------
def test_tilted_ik_closes_the_rods_and_matches_the_reference():
    pos, rpy = random_poses(np.random.default_rng(4), 3000)
    result = ik(TILTED, pos, rpy)
    ref, within = reference_ik(TILTED, pos, rpy)
    closes = result.reachable
    assert closes.mean() > 0.5 and result.feasible.mean() > 0.2
    assert np.abs(result.theta[closes] - ref[closes]).max() < 1e-9
    assert np.array_equal(result.within_limits, closes & within)
    res = closure_residual(TILTED, result.theta, pos, rpy)
    assert np.abs(res[closes]).max() < 1e-9


def test_tilted_fk_inverts_ik():
    rng = np.random.default_rng(5)
    pos, rpy = feasible_poses(TILTED, rng, 200)
    theta = ik(TILTED, pos, rpy).theta
    guess = (pos + rng.normal(scale=2.0, size=pos.shape), rpy + rng.normal(scale=0.01, size=rpy.shape))
    back = fk(TILTED, theta, guess)
    assert back.converged.all()
    assert np.abs(back.position - pos).max() < 1e-7
    assert np.abs(back.orientation - rpy).max() < 1e-9


def test_a_rezeroed_crank_reads_theta_minus_the_offset():
    delta = np.radians([20.0, -20.0, 35.0, 0.0, 10.0, -5.0])
    other = rezeroed(PAPER, delta)
    pos, rpy = random_poses(np.random.default_rng(6), 2000)
    a, b = ik(PAPER, pos, rpy), ik(other, pos, rpy)
    assert np.array_equal(a.status, b.status)
    ok = a.reachable
    assert np.abs((b.theta + delta - a.theta)[ok]).max() < 1e-9


def test_a_leg_rotated_as_a_whole_gives_the_same_theta():
    """A, B, u and w of one leg turned together about the leg's radial line through A: same theta there."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        leg = int(rng.integers(6))
        pos = HOME + rng.uniform(-20, 20, 3)
        a = PAPER.base_joints[leg]
        radial = np.array([a[0], a[1], 0.0]) / math.hypot(a[0], a[1])
        q = Rotation.from_rotvec(math.radians(rng.uniform(-40, 40)) * radial)
        top = PAPER.platform_joints.copy()
        top[leg] = a + q.apply(top[leg] + pos - a) - pos  # B turned about the line through A
        u = PAPER.crank_directions.copy()
        w = PAPER.crank_zero_directions.copy()
        u[leg], w[leg] = q.apply(u[leg]), q.apply(w[leg])
        turned = Platform(PAPER.base_joints, top, u, 68, 168, zero_directions=w)
        before, after = ik(PAPER, pos).theta[leg], ik(turned, pos).theta[leg]
        assert abs(after - before) < 1e-12


def _twist_fd(platform, pos, rpy, h=1e-5):
    """d theta / d (v, w) by central differences: w turns the platform in the base frame."""
    rot = Rotation.from_euler("xyz", rpy)
    cols = []
    for k in range(6):
        e = np.zeros(3)
        e[k % 3] = h
        if k < 3:
            plus, minus = ik(platform, pos + e, rpy).theta, ik(platform, pos - e, rpy).theta
        else:
            plus = ik(platform, pos, (Rotation.from_rotvec(e) * rot).as_euler("xyz")).theta
            minus = ik(platform, pos, (Rotation.from_rotvec(-e) * rot).as_euler("xyz")).theta
        cols.append((plus - minus) / (2 * h))
    return np.stack(cols, axis=-1)


def test_tilted_jacobian_matches_finite_differences():
    rng = np.random.default_rng(8)
    pos, rpy = feasible_poses(TILTED, rng, 10)
    jac = jacobian(TILTED, pos, rpy).matrix
    for j in range(len(pos)):
        fd = _twist_fd(TILTED, pos[j], rpy[j])
        assert np.abs(jac[j] - fd).max() < 1e-6 * max(1.0, np.abs(fd).max())


def _theta_along(pos, rpy, v, w, acc, wd, s):
    """IK of the tilted platform at s on the pose curve O + v s + acc s^2 / 2, exp((w s + wd s^2 / 2)^) R0."""
    o = (Rotation.from_rotvec(w * s + 0.5 * wd * s * s) * Rotation.from_euler("xyz", rpy)).as_euler("xyz")
    return ik(TILTED, pos + v * s + 0.5 * acc * s * s, o).theta


def test_tilted_drive_derivatives_match_finite_differences():
    rng = np.random.default_rng(9)
    pos, rpy = feasible_poses(TILTED, rng, 8)
    for j in range(len(pos)):
        v, acc = rng.normal(size=3) * 5, rng.normal(size=3) * 3
        w, wd = rng.normal(size=3) * 0.05, rng.normal(size=3) * 0.03
        h = 1e-4
        plus, at0, minus = (_theta_along(pos[j], rpy[j], v, w, acc, wd, s) for s in (h, 0.0, -h))
        theta, dtheta, ddtheta = drive_derivatives(TILTED, pos[j], rpy[j], v, w, acc, wd)
        fd1 = (plus - minus) / (2 * h)
        fd2 = (plus - 2 * at0 + minus) / (h * h)
        assert np.abs(theta - at0).max() < 1e-12
        assert np.abs(dtheta - fd1).max() < 1e-7
        assert np.abs(ddtheta - fd2).max() < 1e-4


def test_tilted_jacobian_and_crank_rod_margin_are_finite_where_feasible():
    pos, rpy = feasible_poses(TILTED, np.random.default_rng(10), 50)
    jr = jacobian(TILTED, pos, rpy)
    assert np.isfinite(jr.matrix).all() and (jr.crank_rod_margin > 0).all() and (jr.wrench_sv_ratio > 0).all()


# ---------------------------------------------------------------------------
# the operating zone's general path
# ---------------------------------------------------------------------------
def _grid_points(zone):
    x, y, z = np.meshgrid(zone.x, zone.y, zone.z, indexing="ij")
    return np.stack([x, y, z], axis=-1).reshape(-1, 3)


@pytest.mark.parametrize("method", ["fast", "sweep"])
def test_tilted_zone_equals_pointwise_ik_and_the_reference(method):
    zone = operating_zone(
        TILTED, x=(-60, 60), y=(-60, 60), z=(200, 300), step=6.0, options=ZoneOptions(method=method)
    )
    assert zone.method == "general"
    pts = _grid_points(zone)
    assert 0 < zone.count < zone.total_points
    assert np.array_equal(zone.mask.ravel(), ik(TILTED, pts).feasible)
    _, within = reference_ik(TILTED, pts, np.zeros_like(pts))
    assert np.array_equal(zone.mask.ravel(), within.all(axis=1))


def test_tilted_zone_refined_bounds_bracket_the_boundary():
    zone = operating_zone(
        TILTED, x=(-40, 40), y=(-40, 40), z=(200, 300), step=8.0, orientation=[0.05, -0.03, 0.1]
    )
    rpy = zone.orientation
    ix, iy = np.nonzero(np.isfinite(zone.z_max) & (zone.upper_binding != 5))
    assert len(ix) > 10
    for i, j in zip(ix, iy, strict=True):
        z = zone.z_max[i, j]
        inside = ik(TILTED, [zone.x[i], zone.y[j], z - 2e-6], rpy)
        outside = ik(TILTED, [zone.x[i], zone.y[j], z + 2e-6], rpy)
        assert inside.feasible and not outside.feasible
        leg = zone.upper_leg[i, j] - 1
        assert outside.status[leg] == zone.upper_binding[i, j] != LegStatus.OK


def test_rezeroed_zone_on_the_general_path_equals_the_papers_fast_zone():
    other = rezeroed(PAPER, np.radians([20.0, -20.0, 35.0, 0.0, 10.0, -5.0]))
    grid = dict(x=(-130, 130), y=(-130, 130), z=(210, 290), step=5.0)
    a, b = operating_zone(PAPER, **grid), operating_zone(other, **grid)
    assert a.method == "fast" and b.method == "general"
    assert a.count > 0 and np.array_equal(a.mask, b.mask)
    found = np.isfinite(a.z_max) & (a.upper_binding != 5)
    assert np.abs(a.z_max[found] - b.z_max[found]).max() < 2e-6
    # the binding leg: the first that fails just above (the fast path may name another one failing there too)
    ix, iy = np.nonzero(found)
    above = np.stack([a.x[ix], a.y[iy], b.z_max[ix, iy] + 2e-6], axis=1)
    status = ik(other, above).status
    rows = np.arange(len(ix))
    assert (status[rows, b.upper_leg[ix, iy] - 1] == b.upper_binding[ix, iy]).all()
    assert (status[rows, a.upper_leg[ix, iy] - 1] != LegStatus.OK).all()
    assert (a.upper_leg[found] == b.upper_leg[found]).mean() > 0.9


# ---------------------------------------------------------------------------
# consumers: dynamics, the MuJoCo model, the repair NLP
# ---------------------------------------------------------------------------
def _rig():
    from rss_plan.dynamics import CrankBody, DynamicsModel, PayloadBody, RodBody

    payload = PayloadBody(
        1.5, [8.0, -5.0, 35.0], [[0.006, 0.0003, 0.0], [0.0003, 0.0055, -0.0002], [0.0, -0.0002, 0.01]]
    )
    return DynamicsModel(
        payload, CrankBody(0.03, 30.0, 4e-5, rotor_inertia=1e-8, gear_ratio=50), RodBody(0.012, 0.45, 3e-5)
    )


def test_rezeroed_cranks_need_the_same_holding_torques():
    from rss_plan.dynamics import holding_torques

    other = rezeroed(PAPER, np.radians([30.0, -25.0, 60.0, 90.0, -45.0, 10.0]))
    pos, rpy = feasible_poses(PAPER, np.random.default_rng(11), 20)
    a, b = holding_torques(PAPER, _rig(), pos, rpy), holding_torques(other, _rig(), pos, rpy)
    assert np.abs(a - b).max() < 1e-9 * np.abs(a).max()


def test_mujoco_statics_agree_on_tilted_shafts():
    pytest.importorskip("mujoco")
    from rss_plan.dynamics import holding_torques
    from rss_plan.dynamics.sim import build, configuration, simulated_model, static_drive_torques

    platform = dataclasses.replace(TILTED, home=[0.0, 0.0, 250.0, 0.0, 0.0, 0.0])
    pos, rpy = feasible_poses(platform, np.random.default_rng(12), 6)
    sim = build(platform, _rig())
    assert configuration(sim, pos, rpy).shape == (6, sim.model.nq)
    exact = holding_torques(platform, simulated_model(platform, _rig()), pos, rpy)
    np.testing.assert_allclose(static_drive_torques(sim, pos, rpy), exact, rtol=1e-6, atol=1e-9)


def test_repair_on_rezeroed_cranks_and_an_arc_matches_the_papers():
    pytest.importorskip("casadi")
    from rss_plan.planning.repair import RepairStatus, repair_poses
    from rss_plan.problem import RepairSpec

    delta = np.radians([200.0, -170.0, 185.0, 90.0, -45.0, 175.0])  # several ranges now cross 180 deg
    other = rezeroed(PAPER, delta)
    lo, hi = other.drive_limits[:, 0], other.drive_limits[:, 1]
    assert (((lo < math.pi) & (math.pi < hi)) | ((lo < -math.pi) & (-math.pi < hi))).sum() >= 3
    s = np.linspace(0.0, 1.0, 25)
    pos = np.column_stack(
        [30 * np.sin(3 * s), 30 * np.cos(3 * s), 270 + 25 * s]
    )  # leaves the zone at the top
    spec = RepairSpec(free=("x", "y", "z"), fixed_endpoints=False)
    a = repair_poses(PAPER, pos, spec=spec, interpolate=False)
    b = repair_poses(other, pos, spec=spec, interpolate=False)
    assert a.status is b.status is RepairStatus.REPAIRED, (a.message, b.message)
    assert np.abs(a.positions - b.positions).max() < 1e-5
    assert ik(other, b.positions, b.orientation).feasible.all()
    assert np.abs(b.theta + delta - a.theta).max() < 1e-6
