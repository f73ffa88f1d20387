"""Inverse dynamics checked without MuJoCo: potential energy, energy balance, equivalent models."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rss_plan import Platform, crank_tips, drive_derivatives, fk, ik, platform_joints_world
from rss_plan.dynamics import (
    KGCM,
    CrankBody,
    DynamicsModel,
    PayloadBody,
    RodBody,
    TorqueMapStatus,
    drive_torques,
    drive_torques_from_drives,
    holding_torque_map,
    holding_torques,
    torque_limits,
)

PLATFORM = Platform.paper()
G = np.array([0.0, 0.0, -9.80665])


def full_model(**gravity) -> DynamicsModel:
    """Every body has mass and inertia; the payload's centre is off O."""
    return DynamicsModel(
        PayloadBody(
            1.8,
            [12.0, -7.0, 25.0],
            [[0.006, 0.0004, -0.0002], [0.0004, 0.0052, 0.0003], [-0.0002, 0.0003, 0.009]],
        ),
        CrankBody(
            mass=[0.03, 0.035, 0.03, 0.028, 0.032, 0.03],
            com_distance=30.0,
            inertia=4e-5,
            rotor_inertia=2e-8,
            gear_ratio=150,
        ),
        RodBody(mass=0.012, com_fraction=[0.45, 0.5, 0.55, 0.5, 0.4, 0.6], inertia=3.2e-5),
        **gravity,
    )


def random_poses(rng, n):
    pos = np.column_stack([rng.uniform(-40, 40, n), rng.uniform(-40, 40, n), rng.uniform(225, 270, n)])
    rpy = rng.uniform(-0.12, 0.12, (n, 3))
    ok = ik(PLATFORM, pos, rpy).feasible
    return pos[ok], rpy[ok]


def potential(model: DynamicsModel, theta: np.ndarray) -> np.ndarray:
    """Potential energy [J] of every body at drive angles, through forward kinematics."""
    pose = fk(PLATFORM, theta)
    assert pose.converged.all()
    m = 1e-3
    com = pose.position + np.einsum("...ab,b->...a", pose.matrix, model.payload.com)
    energy = -model.payload.mass * (com * m) @ model.gravity
    tips = crank_tips(PLATFORM, theta)
    radial = (tips - PLATFORM.base_joints) / PLATFORM.crank_lengths[:, None]
    crank_com = PLATFORM.base_joints + model.cranks.com_distance[:, None] * radial
    energy = energy - (model.cranks.mass * ((crank_com * m) @ model.gravity)).sum(-1)
    joints = platform_joints_world(PLATFORM, pose.position, pose.matrix)
    lam = model.rods.com_fraction[:, None]
    rod_com = (1 - lam) * tips + lam * joints
    return energy - (model.rods.mass * ((rod_com * m) @ model.gravity)).sum(-1)


@pytest.mark.parametrize("gravity", [None, (1.5, -2.0, -9.5)])
def test_holding_torques_are_the_gradient_of_potential_energy(gravity):
    rng = np.random.default_rng(11)
    model = full_model() if gravity is None else full_model(gravity=gravity)
    pos, rpy = random_poses(rng, 12)
    theta = ik(PLATFORM, pos, rpy).theta
    tau = holding_torques(PLATFORM, model, pos, rpy)
    h = 1e-6
    steps = h * np.eye(6)
    grad = (potential(model, theta[:, None, :] + steps) - potential(model, theta[:, None, :] - steps)) / (
        2 * h
    )
    scale = np.abs(tau).max()
    assert scale > 0.05
    assert np.abs(grad - tau).max() < 1e-6 * scale


def spin_trajectory(t):
    """A pose curve with analytic twist and twist rate: O on a Lissajous curve, turning about a fixed axis."""
    pos = np.column_stack([20 * np.sin(1.3 * t), 15 * np.cos(0.9 * t), 250 + 8 * np.sin(0.7 * t)])
    vel = np.column_stack(
        [20 * 1.3 * np.cos(1.3 * t), -15 * 0.9 * np.sin(0.9 * t), 8 * 0.7 * np.cos(0.7 * t)]
    )
    acc = np.column_stack(
        [-20 * 1.69 * np.sin(1.3 * t), -15 * 0.81 * np.cos(0.9 * t), -8 * 0.49 * np.sin(0.7 * t)]
    )
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    phi, dphi, ddphi = 0.1 * np.sin(1.1 * t), 0.1 * 1.1 * np.cos(1.1 * t), -0.1 * 1.21 * np.sin(1.1 * t)
    base = Rotation.from_euler("xyz", [0.04, -0.03, 0.1])
    rot = (Rotation.from_rotvec(phi[:, None] * axis) * base).as_matrix()
    return pos, rot, np.hstack([vel, dphi[:, None] * axis]), np.hstack([acc, ddphi[:, None] * axis])


def kinetic_plus_potential(model: DynamicsModel, t: np.ndarray, dt: float = 1e-6) -> np.ndarray:
    """Total energy [J] at times t, velocities by central differences of positions only."""
    m = 1e-3
    samples = np.stack([t - dt, t, t + dt])
    pos, rot, _, _ = spin_trajectory(samples.ravel())
    pos, rot = pos.reshape(3, -1, 3), rot.reshape(3, -1, 3, 3)
    theta = ik(PLATFORM, pos, rot).theta
    com = (pos + np.einsum("knab,b->kna", rot, model.payload.com)) * m
    joints = platform_joints_world(PLATFORM, pos, rot) * m
    tips = crank_tips(PLATFORM, theta) * m
    lam = model.rods.com_fraction[:, None]
    rod_com = (1 - lam) * tips + lam * joints
    d = lambda x: (x[2] - x[0]) / (2 * dt)  # noqa: E731
    spin = np.einsum("nab,ncb->nac", d(rot), rot[1])  # skew(w) = R' R^T
    w = np.stack([spin[:, 2, 1], spin[:, 0, 2], spin[:, 1, 0]], axis=-1)
    inertia = np.einsum("nab,bc,ndc->nad", rot[1], model.payload.inertia, rot[1])
    body = model.payload
    ke = 0.5 * body.mass * (d(com) ** 2).sum(-1) + 0.5 * np.einsum("na,nab,nb->n", w, inertia, w)
    ke += 0.5 * (model.cranks.shaft_inertia * d(theta) ** 2).sum(-1)
    rods = joints[1] - tips[1]
    turn = np.cross(rods, d(joints - tips)) / (PLATFORM.rod_lengths * m)[:, None] ** 2
    it = model.rods.transverse_inertia(PLATFORM.rod_lengths)
    ke += (0.5 * model.rods.mass * (d(rod_com) ** 2).sum(-1) + 0.5 * it * (turn**2).sum(-1)).sum(-1)
    pe = -body.mass * com[1] @ model.gravity
    radial = (tips[1] - PLATFORM.base_joints * m) / (PLATFORM.crank_lengths * m)[:, None]
    crank_com = PLATFORM.base_joints * m + model.cranks.com_distance[:, None] * m * radial
    pe -= (model.cranks.mass * (crank_com @ model.gravity)).sum(-1)
    pe -= (model.rods.mass * (rod_com[1] @ model.gravity)).sum(-1)
    return ke + pe


@pytest.mark.parametrize(
    "rods", [RodBody(0.012, [0.45, 0.5, 0.55, 0.5, 0.4, 0.6], 3.2e-5), RodBody.split(0.004, 0.009)]
)
def test_energy_balance_along_a_trajectory(rods):
    """Power of the drives, sum tau . omega, equals dE/dt of the whole rig."""
    model = DynamicsModel(full_model().payload, full_model().cranks, rods)
    t = np.linspace(0.0, 4.0, 41)
    pos, rot, twist, rate = spin_trajectory(t)
    tau = drive_torques(PLATFORM, model, pos, rot, twist, rate)
    _, omega, _ = drive_derivatives(PLATFORM, pos, rot, twist[:, :3], twist[:, 3:], rate[:, :3], rate[:, 3:])
    power = (tau * omega).sum(-1)
    h = 1e-4
    de = (kinetic_plus_potential(model, t + h) - kinetic_plus_potential(model, t - h)) / (2 * h)
    assert np.abs(power).max() > 0.05
    assert np.abs(de - power).max() < 1e-4 * np.abs(power).max()


def test_drive_trajectory_gives_the_pose_trajectory_torques():
    model = full_model()
    t = np.linspace(0.0, 3.0, 25)
    pos, rot, twist, rate = spin_trajectory(t)
    theta, omega, alpha = drive_derivatives(
        PLATFORM, pos, rot, twist[:, :3], twist[:, 3:], rate[:, :3], rate[:, 3:]
    )
    expected = drive_torques(PLATFORM, model, pos, rot, twist, rate)
    got = drive_torques_from_drives(PLATFORM, model, theta, omega, alpha, guess=(pos, rot))
    assert np.abs(got - expected).max() < 1e-8 * np.abs(expected).max()
    # batch shape follows the input
    grid = [x.reshape(5, 5, 6) for x in (theta, omega, alpha)]
    assert drive_torques_from_drives(PLATFORM, model, *grid).shape == (5, 5, 6)


def test_point_masses_on_the_rods_equal_the_same_masses_on_cranks_and_platform():
    """A mass at B_i moves with the platform and one at C_i with the crank: the rod model must agree."""
    rng = np.random.default_rng(5)
    m_c, m_b = 0.02, 0.015
    payload = PayloadBody(1.0, [5.0, 3.0, 20.0], [0.004, 0.005, 0.006])
    rod_model = DynamicsModel(payload, rods=RodBody.split(m_c, m_b))
    arms = PLATFORM.platform_joints
    mass = payload.mass + 6 * m_b
    com = (payload.mass * payload.com + m_b * arms.sum(0)) / mass
    rel = np.vstack([payload.com - com, arms - com]) * 1e-3
    weights = np.array([payload.mass] + [m_b] * 6)
    inertia = payload.inertia + sum(w * (r @ r * np.eye(3) - np.outer(r, r)) for w, r in zip(weights, rel))
    l1 = float(PLATFORM.crank_lengths[0])
    lumped = DynamicsModel(PayloadBody(mass, com, inertia), CrankBody(m_c, l1, m_c * (l1 * 1e-3) ** 2))
    t = rng.uniform(0, 5, 15)
    pos, rot, twist, rate = spin_trajectory(t)
    a = drive_torques(PLATFORM, rod_model, pos, rot, twist, rate)
    b = drive_torques(PLATFORM, lumped, pos, rot, twist, rate)
    assert np.abs(a - b).max() < 1e-10 * np.abs(b).max()


def test_rotor_inertia_adds_its_reflected_inertia_times_alpha():
    t = np.linspace(0, 2, 9)
    pos, rot, twist, rate = spin_trajectory(t)
    _, _, alpha = drive_derivatives(PLATFORM, pos, rot, twist[:, :3], twist[:, 3:], rate[:, :3], rate[:, 3:])
    base = full_model()
    c = base.cranks
    geared = DynamicsModel(
        base.payload,
        CrankBody(c.mass, c.com_distance, c.inertia, rotor_inertia=3e-7, gear_ratio=120),
        base.rods,
    )
    plain = DynamicsModel(base.payload, CrankBody(c.mass, c.com_distance, c.inertia), base.rods)
    diff = drive_torques(PLATFORM, geared, pos, rot, twist, rate) - drive_torques(
        PLATFORM, plain, pos, rot, twist, rate
    )
    np.testing.assert_allclose(diff, 3e-7 * 120**2 * alpha, rtol=1e-9, atol=1e-12)


def test_symmetric_payload_at_home_loads_every_drive_alike_and_scales_with_mass():
    one = holding_torques(PLATFORM, DynamicsModel(PayloadBody(1.0)), [0, 0, 250])
    two = holding_torques(PLATFORM, DynamicsModel(PayloadBody(2.0)), [0, 0, 250])
    assert np.ptp(one) < 1e-12
    np.testing.assert_allclose(two, 2 * one, rtol=1e-12)
    assert holding_torques(PLATFORM, DynamicsModel(), [0, 0, 250]).tolist() == [0.0] * 6


def test_torque_limits_in_kgcm():
    np.testing.assert_allclose(torque_limits(kgcm=[10, 20, 30, 40, 50, 60]), np.arange(1, 7) * 10 * KGCM)
    assert torque_limits(1.2).tolist() == [1.2] * 6
    with pytest.raises(ValueError, match="exactly one"):
        torque_limits(1.0, kgcm=10)
    with pytest.raises(ValueError, match="exactly one"):
        torque_limits()
    with pytest.raises(ValueError, match=r"torque limit \[kg·cm\] must be > 0"):
        torque_limits(kgcm=[10, 10, 0, 10, 10, 10])


def test_bad_model_input_is_rejected_with_names():
    with pytest.raises(ValueError, match="payload mass must be >= 0"):
        PayloadBody(-1.0)
    with pytest.raises(ValueError, match="payload inertia must be symmetric"):
        PayloadBody(1.0, inertia=[[1, 0.1, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(ValueError, match="not that of a rigid body"):
        PayloadBody(1.0, inertia=[0.001, 0.001, 0.01])
    with pytest.raises(ValueError, match="crank inertia of leg 1 .* below"):
        CrankBody(0.1, 50.0, 1e-5)
    with pytest.raises(ValueError, match=r"expected crank mass of shape \(6,\) or one number, got \(5,\)"):
        CrankBody(mass=[0.1] * 5)
    with pytest.raises(ValueError, match="rod com_fraction must lie within"):
        RodBody(0.1, 1.2)
    with pytest.raises(ValueError, match="gravity must be finite"):
        DynamicsModel(gravity=[0, 0, np.nan])
    with pytest.raises(TypeError, match="expected payload as a PayloadBody"):
        DynamicsModel(payload=1.0)


def test_bad_trajectory_input_is_rejected():
    model = full_model()
    with pytest.raises(ValueError, match=r"expected twist of shape \(\.\.\., 6\)"):
        drive_torques(PLATFORM, model, [0, 0, 250], None, np.zeros(3), np.zeros(6))
    with pytest.raises(ValueError, match="legs .* do not close"):
        holding_torques(PLATFORM, model, [[0, 0, 250], [0, 0, 400]])
    with pytest.raises(ValueError, match="omega must be finite"):
        drive_torques_from_drives(PLATFORM, model, np.zeros(6), np.full(6, np.nan), np.zeros(6))
    with pytest.raises(TypeError, match="expected a DynamicsModel"):
        holding_torques(PLATFORM, "model", [0, 0, 250])


def test_torque_map_matches_pointwise_holding_torques_and_masks_the_zone():
    model = full_model()
    limit = torque_limits(kgcm=4.0)
    tm = holding_torque_map(
        PLATFORM, model, limit, x=(-60, 60), y=(-60, 60), z=(215, 285), step=10, orientation=[0.05, 0, 0]
    )
    zone = tm.zone
    assert zone.count > 0 and tm.status in (TorqueMapStatus.FOUND, TorqueMapStatus.NONE_WITHIN_LIMIT)
    ix, iy, iz = np.nonzero(zone.mask)
    pts = np.column_stack([zone.x[ix], zone.y[iy], zone.z[iz]])
    tau = holding_torques(PLATFORM, model, pts, [0.05, 0, 0])
    np.testing.assert_allclose(tm.peak[ix, iy, iz], np.abs(tau).max(1), rtol=1e-12)
    np.testing.assert_array_equal(tm.mask[ix, iy, iz], (np.abs(tau) <= limit).all(1))
    assert not tm.mask[~zone.mask].any() and np.isnan(tm.ratio[~zone.mask]).all()
    assert 0 < tm.count < zone.count  # this limit cuts the zone
    worst = np.nanmax(np.where(zone.mask, tm.ratio, np.nan), axis=2)
    np.testing.assert_array_equal(np.isnan(worst), np.isnan(tm.column_ratio))
    np.testing.assert_allclose(tm.column_ratio[~np.isnan(worst)], worst[~np.isnan(worst)])


def test_torque_figures_are_written(tmp_path):
    from rss_plan.plots.torque import torque_map_figure, torque_series_figure

    tm = holding_torque_map(
        PLATFORM, full_model(), torque_limits(kgcm=4.0), x=(-40, 40), y=(-40, 40), z=(230, 270), step=10
    )
    path = torque_map_figure(tm, tmp_path / "map.png", z=250)
    t = np.linspace(0, 1, 11)
    pos, rot, twist, rate = spin_trajectory(t)
    tau = drive_torques(PLATFORM, full_model(), pos, rot, twist, rate)
    series = torque_series_figure(t, tau, tmp_path / "series.png", reference=1.01 * tau, limit=tm.limit)
    for p in (path, series):
        assert p.stat().st_size > 10_000 and p.read_bytes()[:4] == b"\x89PNG"
