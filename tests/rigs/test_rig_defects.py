"""Defects found typing published rigs into the horn form (issue 21).

The counts range, the legs-alike check, the home label and problems/README.md's examples.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from rss_plan import Platform, ik, load_problem
from rss_plan.cli.info import _print_report, rig_report
from rss_plan.platform.drive_map import DriveMap
from rss_plan.rigs.horns import platform_from_horns

from _repo import PROBLEMS_DIR

PROBLEMS = PROBLEMS_DIR
HOBBY = (PROBLEMS / "hobby_horns.toml").read_text()


def _counts_file(tmp_path: Path, scale: float, offset: float = 0.0) -> Path:
    text = HOBBY.replace('unit = "us"', f'unit = "counts"\nscale = {scale}\noffset = {offset}')
    path = tmp_path / "counts.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("scale, offset", [(1000.0, 0.0), (651.8986469044033, 2048.0), (333.3, 17.25)])
def test_counts_horn_form_loads_and_converts_every_feasible_angle(tmp_path, scale, offset):
    problem = load_problem(_counts_file(tmp_path, scale, offset))
    p = problem.platform
    d = p.drives
    assert d.integer
    np.testing.assert_array_equal(d.lower, np.round(d.lower))
    np.testing.assert_array_equal(d.upper, np.round(d.upper))
    # the command range is the servo range rounded inward to whole counts
    end = offset + scale * math.pi / 2
    assert (d.upper <= end + 1e-9).all() and (d.upper > end - 1).all()
    rng = np.random.default_rng(1)
    lo, hi = p.drive_limits[:, 0], p.drive_limits[:, 1]
    theta = lo + rng.uniform(0, 1, (2000, 6)) * (hi - lo)
    theta = np.vstack([theta, lo, hi, lo + 1e-12, hi - 1e-12])
    counts = d.to_command(theta)
    assert ((counts >= d.lower) & (counts <= d.upper)).all()
    # within half a count of the exact affine map
    exact = d.offset + d.sign * d.scale * theta
    assert np.abs(counts - exact).max() <= 0.5 + 1e-9
    # feasible poses on the path convert
    home = p.home_pose
    r = ik(p, home[:3] + [5.0, -3.0, 2.0], home[3:])
    assert bool(r.feasible)
    d.to_command(r.theta)


def test_counts_api_theta_just_inside_the_drive_limit_converts():
    angles = np.radians([0, 60, 120, 180, 240, 300])
    base = np.array([[100.0 * math.cos(a), 100.0 * math.sin(a), 0.0] for a in angles])
    top = base * 0.6 + [0, 0, 0]
    axes = np.cross([0.0, 0.0, 1.0], base / 100.0)
    horns = -base / 100.0
    p = platform_from_horns(
        base, top, axes, horns, crank_lengths=25.0, rod_lengths=110.0, unit="counts", command_scale=1000.0
    )
    hi = p.drive_limits[:, 1]
    p.drives.to_command(hi - 1e-4)
    p.drives.to_command(hi)
    assert (p.drives.to_command(hi) <= p.drives.upper).all()


def test_drive_map_integer_range_is_rounded_inward():
    d = DriveMap(1000.0, 0.0, 1.0, -1570.8, 1570.8, "counts", True)
    assert d.lower.tolist() == [-1570.0] * 6 and d.upper.tolist() == [1570.0] * 6
    # exact integers (up to float noise) stay
    d = DriveMap(1000.0, 0.0, 1.0, 999.9999999999, 2000.0000000001, "counts", True)
    assert d.lower.tolist() == [1000.0] * 6 and d.upper.tolist() == [2000.0] * 6
    with pytest.raises(ValueError, match="no whole count"):
        DriveMap(1000.0, 0.0, 1.0, 0.2, 0.8, "counts", True)


# --------------------------------------------------------------------------- legs alike, six digits
def _radial_rig(digits: int | None, jitter=None):
    """A rig whose rods have no tangential lean: platform joints in the shafts' radial planes.

    Rounded to ``digits``, as a user types it.
    """
    angles = np.radians([-10.0, 10.0, 110.0, 130.0, 230.0, 250.0]) + 0.3
    radial = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(6)])
    base = 90.0 * radial + [0, 0, 10.0]
    top = 60.0 * radial + [0, 0, -5.0]
    axes = radial  # radial shafts, horns tangential: the rod ends in the shaft's radial plane, no lean
    tangent = np.column_stack([-np.sin(angles), np.cos(angles), np.zeros(6)])
    horns = tangent * [[-1], [1], [-1], [1], [-1], [1]]
    if digits is not None:
        base, top, axes, horns = (np.round(a, digits) for a in (base, top, axes, horns))
    if jitter is not None:
        top = top + jitter
    return platform_from_horns(base, top, axes, horns, crank_lengths=30.0, rod_lengths=100.0)


@pytest.mark.parametrize("digits", [12, 6, 5, 3])
def test_legs_alike_check_ignores_rounding_noise(digits):
    p = _radial_rig(digits)
    ref = _radial_rig(None)
    home = ref.home_pose
    np.testing.assert_allclose(p.home_pose[:3], home[:3], atol=10.0**-digits * 1e3)


def test_legs_alike_check_ignores_a_micrometre_move():
    jitter = np.zeros((6, 3))
    jitter[[2, 3], 0] = [1e-6, -1e-6]
    jitter[[0, 5], 1] = [-1e-6, 1e-6]
    _radial_rig(6, jitter)


# --------------------------------------------------------------------------- home label
def _info(path, capsys) -> str:
    report = rig_report(load_problem(path).platform)
    _print_report(report)
    return capsys.readouterr().out


def test_info_labels_the_home_pose(tmp_path, capsys):
    assert "home pose (derived from servo zero)" in _info(PROBLEMS / "hobby_horns.toml", capsys)
    given = tmp_path / "given.toml"
    home = 'name = "hobby-horns"\nhome = [0, 0, 146, 0, 0, 0]'
    given.write_text(HOBBY.replace('name = "hobby-horns"', home))
    assert "home pose (given)" in _info(given, capsys)
    paper = tmp_path / "paper.toml"
    paper.write_text('[platform]\npreset = "paper"\n')
    assert "home pose (derived from mid-range)" in _info(paper, capsys)


# --------------------------------------------------------------------------- problems/README.md examples
def test_problems_readme_toml_examples_load(tmp_path):
    import tomllib

    from rss_plan.design.study import load_study

    text = (PROBLEMS / "README.md").read_text()
    blocks = re.findall(r"```toml\n(.*?)```", text, re.S)
    assert len(blocks) >= 6
    hobby = tomllib.loads(HOBBY)
    for k, body in enumerate(blocks):
        data = tomllib.loads(body)
        path = tmp_path / f"block{k}.toml"
        path.write_text(body)
        if "design" in data:
            load_study(path)
        elif len(data.get("platform", {}).get("legs", [1] * 6)) == 1:
            # the worked example: leg 1 of hobby_horns.toml
            assert data["platform"]["legs"][0] == hobby["platform"]["legs"][0]
            shared = {k: v for k, v in data["platform"].items() if k != "legs"}
            assert shared.items() <= hobby["platform"].items()
        else:
            load_problem(path)


def test_problems_readme_claims_tilted_shafts_and_ranges_across_180(tmp_path):
    text = (PROBLEMS / "README.md").read_text()
    assert "level, tilted or vertical" in text and "servo_range_deg = [100, 280]" in text
    base = load_problem(PROBLEMS / "hobby_horns.toml").platform
    across = tmp_path / "across.toml"
    shifted = "servo_range_deg = [100, 280]\nservo_zero_deg = 190"
    across.write_text(HOBBY.replace("servo_range_deg = [-90, 90]", shifted))
    p = load_problem(across).platform
    np.testing.assert_allclose(p.home_pose, base.home_pose, atol=1e-9)
    pose = base.home_pose[:3] + [4.0, -2.0, 3.0]
    np.testing.assert_allclose(ik(p, pose).theta, ik(base, pose).theta, atol=1e-12)
    # the same servo, its zero now read as 190 deg: every command 190 deg worth of us higher
    moved = p.drives.to_command(ik(p, pose).theta) - base.drives.to_command(ik(base, pose).theta)
    np.testing.assert_allclose(moved, 1000.0 / math.pi * math.radians(190.0), atol=1e-9)
    tilted = tmp_path / "tilted.toml"
    tilted.write_text(
        HOBBY.replace(
            "shaft_axis = [1.0, 0.0, 0.0]\nhorn_direction = [0.0, -1.0, 0.0]",
            "shaft_axis = [1.0, 0.0, 0.3]\nhorn_direction = [0.0, -1.0, 0.0]",
            1,
        )
    )
    t = load_problem(tilted).platform
    assert abs(t.home_pose[2] - base.home_pose[2]) < 5.0


# --------------------------------------------------------------------------- info: user units first, servo
# zero drawn
def test_info_prints_drive_units_first_and_draws_the_servo_zero(capsys):
    from rss_plan.cli.info import rig_drawing_data
    from rss_plan.kinematics import crank_tips

    p = load_problem(PROBLEMS / "hobby_horns.toml").platform
    out = _info(PROBLEMS / "hobby_horns.toml", capsys)
    head = next(line for line in out.splitlines() if "theta range [rad]" in line)
    assert head.index("drive range [us]") < head.index("home [us]") < head.index("theta range [rad]")
    row = out.splitlines()[out.splitlines().index(head) + 1]
    assert row.split()[3] == "1500.000"  # leg 1 at home reads its servo centre
    d = rig_drawing_data(p)
    np.testing.assert_allclose(d.servo_zero_tips, crank_tips(p, p.drives.zero_theta))
    np.testing.assert_allclose(
        d.servo_zero_tips, d.crank_tips, atol=1e-6
    )  # the derived home: every servo at zero
    assert not np.allclose(d.servo_zero_tips, d.zero_tips)  # theta = 0 (straight up) differs, drawn apart
    assert rig_drawing_data(Platform.paper()).servo_zero_tips is None
