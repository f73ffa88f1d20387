"""Design studies over the paired hobby layout (rss_plan.rigs.layouts.paired_layout), against the layouts and
presets directly."""

from __future__ import annotations

import json
import math
import pickle

import numpy as np
import pytest
import tomllib

from rss_plan import ProblemFileError
from rss_plan.analysis.workspace import operating_zone
from rss_plan.cli import main
from rss_plan.design import ProcessExecutor, evaluate_design, run_study, study_designs, study_from_dict
from rss_plan.design.evaluate import columns
from rss_plan.design.families import PAIRED
from rss_plan.design.problem_files import problem_text
from rss_plan.problem import problem_from_dict
from rss_plan.rigs.layouts import paired_layout, stewartjs_hexagonal

GRID = {"x": [-60.0, 60.0], "y": [-60.0, 60.0], "z": [90.0, 190.0], "step": 5.0}
TILTS = [[0, 0, 0], [0, 6, 0]]


def paired_study(paired=None, **design):
    base = {
        "layout": "paired",
        "method": "lhs",
        "samples": 5,
        "seed": 8,
        "dexterity_points": 40,
        "orientations_deg": TILTS,
        "parameters": {
            "rod_length": [110.0, 150.0],
            "crank_length": [35.0, 60.0],
            "platform_half_angle_deg": [25.0, 50.0],
            "base_radius": {"values": [75.0, 85.0]},
        },
    }
    base.update(design)
    if paired is not None:
        base["paired"] = paired
    return study_from_dict({"design": base, "workspace": dict(GRID)}, "p.toml")


def zone_counts(platform):
    grid = dict(x=GRID["x"], y=GRID["y"], z=GRID["z"], step=GRID["step"])
    zones = [operating_zone(platform, **grid, orientation=np.radians(o), refine=False) for o in TILTS]
    return [z.count for z in zones], int(np.count_nonzero(zones[0].mask & zones[1].mask))


def test_rows_equal_the_zone_of_paired_layout():
    study = paired_study(paired={"horns": "inward", "servo_range_deg": [-80, 80]})
    designs = study_designs(study)
    assert len(designs) == 6 and study.space.free_names == (
        "base_radius",
        "platform_half_angle",
        "crank_length",
        "rod_length",
    )
    for design in designs[1:4]:
        row = evaluate_design(study, design)
        v = dict(zip(PAIRED.parameters, design.parameters))
        direct = paired_layout(
            v["base_radius"],
            v["base_half_angle"],
            v["platform_radius"],
            v["platform_half_angle"],
            crank_length=v["crank_length"],
            rod_length=v["rod_length"],
            rotation=v["rotation"],
            horns="inward",
            servo_range=np.radians([-80.0, 80.0]),
        )
        per_orientation, common = zone_counts(direct)
        assert row["status"] in ("ok", "empty"), row["reason"]
        assert [row["count_o0"], row["count_o1"]] == per_orientation
        assert row["count_all"] == common
        assert row["volume_all"] == common * 5.0**3
    assert {c.name: c.unit for c in columns(study)}["platform_half_angle"] == "rad"


def test_baseline_is_the_stewartjs_default_rig():
    study = paired_study()
    row = evaluate_design(study, study_designs(study)[0])
    rig = stewartjs_hexagonal()
    built = study.space.build([row[p] for p in PAIRED.parameters], study.drive_limits, "b")
    # the same joints (Stewart.js numbers its legs in another order), the same zone
    order = lambda a: a[np.lexsort(np.round(a, 9).T)]  # noqa: E731
    assert np.allclose(order(built.base_joints), order(rig.base_joints), atol=1e-9)
    assert np.allclose(order(built.platform_joints), order(rig.platform_joints), atol=1e-9)
    per_orientation, common = zone_counts(rig)
    assert [row["count_o0"], row["count_o1"]] == per_orientation and row["count_all"] == common > 0


def test_options_change_the_rig_and_the_fingerprint():
    outward, inward = paired_study(), paired_study(paired={"horns": "inward"})
    assert outward.fingerprint != inward.fingerprint
    design = study_designs(outward)[0]
    a, b = evaluate_design(outward, design), evaluate_design(inward, design)
    assert a["count_o0"] != b["count_o0"]


def test_best_design_file_is_the_same_rig(tmp_path, capsys):
    study = paired_study()
    row = evaluate_design(study, study_designs(study)[2])
    assert row["status"] == "ok"
    text = problem_text(study, row)
    problem = problem_from_dict(tomllib.loads(text))
    built = study.space.build([row[p] for p in PAIRED.parameters], study.drive_limits, "x")
    for field in (
        "base_joints",
        "platform_joints",
        "crank_directions",
        "crank_lengths",
        "rod_lengths",
        "branches",
        "drive_limits",
    ):
        assert np.array_equal(getattr(problem.platform, field), getattr(built, field)), field
    assert np.array_equal(problem.platform.home, built.home)
    path = tmp_path / "best.toml"
    path.write_text(text)
    assert main(["workspace", str(path), "--json", "--no-refine"]) == 0
    assert json.loads(capsys.readouterr().out)["feasible_points"] == row["count_o0"]


def test_processes_match_in_process():
    study = paired_study(samples=3)
    expected = run_study(study).rows
    with ProcessExecutor(2) as executor:  # the study (its family and options) goes to spawned processes
        got = run_study(study, executor=executor).rows
    assert len(got) == len(expected) == 4
    for x, y in zip(expected, got):
        assert x.keys() == y.keys()
        for k in x:
            same = x[k] == y[k] or (isinstance(x[k], float) and math.isnan(x[k]) and math.isnan(y[k]))
            assert k == "seconds" or same, (x["design_id"], k, x[k], y[k])
    assert pickle.loads(pickle.dumps(study)).space.options == study.space.options


@pytest.mark.parametrize(
    "design, extra, match",
    [
        ({"parameters": {"R": [150, 190]}}, {}, r"\[design.parameters\] R: unknown key"),
        ({"parameters": {"rotation": [0, 1]}}, {}, r"rotation: give the angle in degrees as rotation_deg"),
        ({"paired": {"horns": "up"}}, {}, r"\[design.paired\] horns: must be one of"),
        ({"paired": {"servo_range_deg": [90, -90]}}, {}, r"servo_range_deg"),
        ({"paired": {"servo": 1}}, {}, r"\[design.paired\] servo: unknown key"),
        (
            {},
            {"limits": {"theta_deg": [-80, 80]}},
            r"\[limits\] theta_deg: a paired layout's drive range is its servo range",
        ),
        ({"layout": "table1", "paired": {}}, {}, r'\[design\] paired: layout options need layout = "paired"'),
        ({"layout": "delta"}, {}, r"\[design\] layout: must be one of"),
    ],
)
def test_paired_study_errors(design, extra, match):
    data = {"design": {"layout": "paired", **design}, **extra}
    with pytest.raises(ProblemFileError, match=match) as info:
        study_from_dict(data, "p.toml")
    assert str(info.value).startswith("p.toml")
