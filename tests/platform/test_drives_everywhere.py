"""Drive angles in the user's units everywhere: Platform.drives in ik, fk, plan, check, stream and the API."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rss_plan import fk, ik
from rss_plan.cli import main as cli_main
from rss_plan.io import TRAJECTORY_COLUMNS, drive_columns, read_trajectory_csv
from rss_plan.problem import load_problem

from _repo import PROBLEMS_DIR

PROBLEMS = PROBLEMS_DIR
HOBBY = PROBLEMS / "hobby_horns.toml"


@pytest.fixture(scope="module")
def hobby():
    return load_problem(HOBBY)


def test_api_drives_round_trip_and_home(hobby):
    p = hobby.platform
    assert p.drives.unit == "us" and p.drives.column_prefix == "command"
    home = p.home_pose
    theta = ik(p, home[:3], home[3:]).theta
    np.testing.assert_allclose(p.drives.to_command(theta), 1500.0, atol=1e-9)  # every servo at its centre
    rng = np.random.default_rng(20)
    pos = home[:3] + rng.uniform(-15, 15, (200, 3))
    result = ik(p, pos, rng.uniform(-0.1, 0.1, (200, 3)))
    theta = result.theta[result.feasible]
    assert len(theta) > 100
    command = p.drives.to_command(theta)
    assert ((command >= 1000) & (command <= 2000)).all()
    np.testing.assert_allclose(p.drives.to_theta(command), theta, atol=1e-12)


def test_ik_prints_drive_values_beside_theta(hobby, capsys):
    assert cli_main(["ik", "--platform", str(HOBBY), "5", "-3", "150", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    theta = np.array(out["theta"])
    np.testing.assert_allclose(ik(hobby.platform, [5, -3, 150]).theta, theta, atol=0)
    assert out["drives"]["unit"] == "us" and out["drives"]["column"] == "command"
    np.testing.assert_allclose(out["drives"]["values"], hobby.platform.drives.to_command(theta), atol=1e-9)
    assert cli_main(["ik", "--platform", str(HOBBY), "5", "-3", "150"]) == 0
    text = capsys.readouterr().out
    assert "command [us]" in text.splitlines()[1]
    first = text.splitlines()[2].split()
    assert float(first[2]) == pytest.approx(out["drives"]["values"][0], abs=1e-6)
    # the paper has no drives: no column
    assert cli_main(["ik", "0", "0", "250"]) == 0
    assert "command" not in capsys.readouterr().out


def test_fk_takes_servo_values(hobby, capsys):
    p = hobby.platform
    pose = [4.0, -6.0, 152.0]
    rpy = [0.03, -0.02, 0.05]
    values = p.drives.to_command(ik(p, pose, rpy).theta)
    assert cli_main(["fk", "--platform", str(HOBBY), "--servo", "--json", *map(str, values)]) == 0
    out = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(out["pose"], [*pose, *rpy], atol=1e-8)
    np.testing.assert_allclose(out["drives"]["values"], values, atol=1e-9)
    ref = fk(p, p.drives.to_theta(values))
    np.testing.assert_allclose(out["theta"], p.drives.to_theta(values), atol=0)
    np.testing.assert_allclose(out["pose"][:3], ref.position, atol=1e-9)
    assert cli_main(["fk", "--platform", str(HOBBY), "--servo", *map(str, values)]) == 0
    assert "theta = " in capsys.readouterr().out
    bad = values.copy()
    bad[3] = 2100.0
    assert cli_main(["fk", "--platform", str(HOBBY), "--servo", *map(str, bad)]) == 2
    assert "drive 4: command 2100 us is outside the valid range [1000, 2000] us" in capsys.readouterr().err
    assert cli_main(["fk", "--servo", *(["1500"] * 6)]) == 2
    assert "--servo needs a platform with drives" in capsys.readouterr().err


def test_plan_writes_drive_columns_after_the_contract_columns(hobby, tmp_path, capsys):
    out = tmp_path / "t.csv"
    assert cli_main(["plan", str(HOBBY), "--out", str(out)]) == 0
    header = out.read_text().splitlines()[0].split(",")
    assert tuple(header) == TRAJECTORY_COLUMNS + drive_columns("command")
    table = read_trajectory_csv(out)
    assert table.drive_prefix == "command"
    np.testing.assert_allclose(table.drive_values, hobby.platform.drives.to_command(table.theta), atol=1e-9)
    # the same rig in degrees: servo_1..6, the reading = (us - 1500) * 180 / 1000
    text = HOBBY.read_text().replace('unit = "us"', 'unit = "deg"')
    deg = tmp_path / "deg.toml"
    deg.write_text(text)
    out2 = tmp_path / "d.csv"
    assert cli_main(["plan", str(deg), "--out", str(out2)]) == 0
    table2 = read_trajectory_csv(out2)
    assert table2.drive_prefix == "servo"
    np.testing.assert_allclose(table2.drive_values, (table.drive_values - 1500.0) * 180.0 / 1000.0, atol=1e-7)


def test_check_reports_the_violating_drive_in_its_unit(hobby, tmp_path, capsys):
    text = HOBBY.read_text().replace("radius = 15.0", "radius = 30.0").replace("[-90, 90]", "[-8, 8]")
    problem = tmp_path / "wide.toml"
    problem.write_text(text)
    assert cli_main(["check", str(problem), "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    limit_stretches = [v for v in out["violations"] if v["condition"].startswith("C2")]
    assert limit_stretches and len(out["drive_values"]) == len(limit_stretches)
    prob = load_problem(problem)
    for note, v in zip(out["drive_values"], limit_stretches):
        assert note["leg"] == v["leg"] and note["s"] == v["worst_s"] and note["unit"] == "us"
        sample = prob.path.evaluate(np.array([v["worst_s"]]))
        theta = ik(prob.platform, sample.position, sample.orientation).theta[0]
        assert note["theta"] == pytest.approx(theta[v["leg"] - 1], abs=1e-12)
        value = (
            1500 + 1000 / math.pi * (note["theta"] - math.pi / 2) * prob.platform.drives.sign[v["leg"] - 1]
        )
        assert note["value"] == pytest.approx(value, abs=1e-6)
        lo, hi = note["range"]
        assert lo == pytest.approx(1500 - 8 * 1000 / 180) and hi == pytest.approx(1500 + 8 * 1000 / 180)
        assert not lo <= note["value"] <= hi  # beyond the servo's range, as the stretch says
    assert cli_main(["check", str(problem)]) == 1
    text = capsys.readouterr().out
    assert f"leg {limit_stretches[0]['leg']} at s=" in text and "us (range [1455.56, 1544.44] us)" in text


def test_stream_commands_use_the_platform_drives(hobby, tmp_path):
    home = hobby.platform.home_pose
    (tmp_path / "in.jsonl").write_text(
        json.dumps({"t": 0, "pose": [5.0, 0.0, float(home[2]), 0, 0, 0]}) + "\n"
    )
    assert (
        cli_main(
            [
                "stream",
                str(HOBBY),
                "--in",
                str(tmp_path / "in.jsonl"),
                "--out",
                str(tmp_path / "o.jsonl"),
                "--commands",
            ]
        )
        == 0
    )
    cycles = [json.loads(line) for line in (tmp_path / "o.jsonl").read_text().splitlines()]
    cycles = [c for c in cycles if "theta" in c]
    assert len(cycles) > 10
    theta = np.array([c["theta"] for c in cycles])
    command = np.array([c["command"] for c in cycles])
    np.testing.assert_allclose(command, hobby.platform.drives.to_command(theta), atol=1e-6)
    np.testing.assert_allclose(command[0], 1500.0, atol=1e-6)  # at rest at home: every servo at its centre
