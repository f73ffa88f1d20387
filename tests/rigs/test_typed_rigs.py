"""Published rigs typed into the horn form as their projects print them (six digits), against their own IK.

The Stewart.js default rig (``initHexagonal()``): base and platform joints and
each horn's direction at servo zero (``motorRotation``) printed to six
significant digits, ``servo_positive = "up"`` (its servo angle is the horn's
angle up from level), the home ``T0`` as printed. Its IK, re-derived in
``tests/rigs/test_presets.py`` from Stewart.js' own code, is fed the same
six-digit numbers.
"""

from __future__ import annotations

import math

import numpy as np

from rss_plan import ik, load_problem

from test_presets import N_POSES, quat_matrix, random_quats, sj_hexagonal, sj_servo_angles, sj_t0, wrap

ROD, HORN = 130.0, 50.0


def _g(v) -> str:
    return "[" + ", ".join(f"{float(x):.6g}" for x in v) + "]"


def typed_stewartjs(tmp_path):
    base, plat, beta = sj_hexagonal()
    t0 = float(f"{sj_t0(base, plat, ROD, HORN):.6g}")
    horns = np.column_stack([np.cos(beta), np.sin(beta), np.zeros(6)])
    shafts = np.column_stack(
        [-np.sin(beta), np.cos(beta), np.zeros(6)]
    )  # either way along the line: servo_positive
    lines = [
        "[platform]",
        'name = "stewartjs typed"',
        f"l1 = {HORN}",
        f"l2 = {ROD}",
        'servo_positive = "up"',
        "servo_range_deg = [-90, 90]",
        f"home = [0, 0, {t0}, 0, 0, 0]",
        "",
    ]
    for i in range(6):
        lines += [
            "[[platform.legs]]",
            f"base_joint = {_g(base[i])}",
            f"platform_joint = {_g(plat[i])}",
            f"shaft_axis = {_g(shafts[i] * (-1) ** i)}",
            f"horn_direction = {_g(horns[i])}",
            "",
        ]
    lines += ["[drives]", 'unit = "rad"']
    path = tmp_path / "stewartjs_typed.toml"
    path.write_text("\n".join(lines) + "\n")
    typed = [np.array([[float(f"{x:.6g}") for x in row] for row in a]) for a in (base, plat, horns)]
    return path, typed, t0


def test_stewartjs_typed_with_six_digits_gives_its_own_ik(tmp_path):
    path, (base, plat, horns), t0 = typed_stewartjs(tmp_path)
    platform = load_problem(path).platform
    assert platform.home_pose[2] == t0
    beta = np.arctan2(horns[:, 1], horns[:, 0])
    rng = np.random.default_rng(21)
    translation = rng.uniform([-40, -40, -30], [40, 40, 30], size=(N_POSES, 3))
    quat = random_quats(rng, N_POSES, math.radians(20))
    article, peer_ok, _ = sj_servo_angles(
        base, plat, beta, t0, ROD, HORN, (-math.pi / 2, math.pi / 2), translation, quat
    )
    result = ik(platform, platform.home_pose[:3] + translation, quat_matrix(quat))
    feasible = result.feasible
    # the same reachable poses, except within 1e-9 rad of a range end (a tie decided by rounding)
    edge = (np.isfinite(article) & (np.abs(np.abs(article) - math.pi / 2) < 1e-9)).any(axis=1)
    assert not ((feasible != peer_ok) & ~edge).any()
    both = feasible & peer_ok
    assert 0.2 <= both.mean() <= 0.99
    command = platform.drives.to_command(result.theta[both])
    assert np.abs(wrap(command - article[both])).max() <= 1e-9
    # and against the exact rig (unrounded): six digits cost at most a few 1e-5 rad
    exact_base, exact_plat, exact_beta = sj_hexagonal()
    exact, exact_ok, _ = sj_servo_angles(
        exact_base,
        exact_plat,
        exact_beta,
        sj_t0(exact_base, exact_plat, ROD, HORN),
        ROD,
        HORN,
        (-math.pi / 2, math.pi / 2),
        translation,
        quat,
    )
    common = both & exact_ok
    assert np.abs(wrap(platform.drives.to_command(result.theta[common]) - exact[common])).max() < 1e-4
