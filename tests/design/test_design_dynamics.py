"""The holding-torque metric of design studies, against rss_plan.dynamics computed directly."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
import tomllib

from rss_plan import Platform, ProblemFileError
from rss_plan.design import Design, evaluate_design, pareto_front, run_study, study_from_dict
from rss_plan.design.evaluate import columns
from rss_plan.design.problem_files import problem_text
from rss_plan.design.space import PARAMETERS, paper_design
from rss_plan.dynamics import CrankBody, DynamicsModel, PayloadBody, RodBody, holding_torque_map
from rss_plan.problem import problem_from_dict

COARSE = {"x": [-130.0, 130.0], "y": [-130.0, 130.0], "z": [210.0, 290.0], "step": 5.0}
TILTS = [[0, 0, 0], [4, 0, 0], [0, -3, 0]]
DYNAMICS = {
    "payload": {"mass": 2.0, "com": [0.0, 0.0, 20.0], "inertia": [0.006, 0.006, 0.01]},
    "crank": {"mass": 0.03, "com_distance": 30.0, "inertia": 4e-5},
    "rod": {"crank_end_mass": 0.006, "platform_end_mass": 0.006},
}
MODEL = DynamicsModel(
    PayloadBody(2.0, [0.0, 0.0, 20.0], [0.006, 0.006, 0.01]),
    CrankBody(mass=0.03, com_distance=30.0, inertia=4e-5),
    RodBody.split(0.006, 0.006),
)


def study(dynamics=DYNAMICS, stride=2, **design):
    base = {
        "method": "lhs",
        "samples": 6,
        "seed": 3,
        "dexterity_points": 30,
        "orientations_deg": TILTS,
        "torque_stride": stride,
        "parameters": {"l1": [58.0, 78.0], "l2": [150.0, 186.0], "R": [150.0, 190.0]},
    }
    base.update(design)
    data = {"design": base, "workspace": dict(COARSE)}
    if dynamics is not None:
        data["dynamics"] = dynamics
    return study_from_dict(data, "s.toml")


def test_paper_row_equals_torque_maps_on_the_sub_grid():
    """Stride 2 on the 5 mm grid is the 10 mm grid: the row is the largest peak of holding_torque_map
    there."""
    row = evaluate_design(study(), Design(0, tuple(paper_design())))
    assert row["status"] == "ok"
    maps = [
        holding_torque_map(Platform.paper(), MODEL, 1.0, step=10.0, orientation=np.radians(o)) for o in TILTS
    ]
    common = np.logical_and.reduce([m.zone.mask for m in maps])
    assert common.any()
    peaks = np.stack([m.peak[common] for m in maps])  # (orientations, points): largest |tau_i| at each pose
    drives = np.stack(
        [m.drive[common] for m in maps]
    )  # limit 1 N·m for all: the drive of the largest |tau_i|
    assert row["holding_torque_points"] == peaks.size
    assert row["holding_torque_max"] == pytest.approx(peaks.max(), rel=1e-12)
    assert row["holding_torque_drive"] == drives.flat[np.argmax(peaks)]
    # and the sub-grid is a sub-grid: the whole grid holds a torque at least as large
    fine = evaluate_design(study(stride=1), Design(0, tuple(paper_design())))
    assert fine["holding_torque_points"] > 7 * row["holding_torque_points"]
    assert fine["holding_torque_max"] >= row["holding_torque_max"]
    assert fine["count_all"] == row["count_all"]


def test_heavier_payload_needs_more_torque():
    design = Design(0, tuple(paper_design()))
    light = evaluate_design(study(), design)["holding_torque_max"]
    heavy = evaluate_design(study({**DYNAMICS, "payload": {**DYNAMICS["payload"], "mass": 3.0}}), design)[
        "holding_torque_max"
    ]
    assert heavy > light > 0
    # with massless cranks and rods the holding torques are linear in the payload's weight
    alone = [evaluate_design(study({"payload": {"mass": m, "com": [0, 0, 20]}}), design) for m in (1.0, 2.5)]
    assert alone[1]["holding_torque_max"] == pytest.approx(2.5 * alone[0]["holding_torque_max"], rel=1e-9)
    assert alone[1]["holding_torque_drive"] == alone[0]["holding_torque_drive"]
    moon = evaluate_design(
        study({"payload": {"mass": 2.5, "com": [0, 0, 20]}, "gravity": [0, 0, -1.62]}), design
    )
    assert moon["holding_torque_max"] == pytest.approx(
        alone[1]["holding_torque_max"] * 1.62 / 9.80665, rel=1e-9
    )


def test_without_dynamics_the_columns_are_absent():
    plain = study(dynamics=None)
    assert not any(c.name.startswith("holding_") for c in columns(plain))
    row = evaluate_design(plain, Design(0, tuple(paper_design())))
    assert not any(k.startswith("holding_") for k in row)
    from rss_plan.design.table import study_frame

    assert "holding_torque_max" not in study_frame(plain, [row]).columns
    assert "holding_torque_max" in study_frame(
        study(), [evaluate_design(study(), Design(0, tuple(paper_design())))]
    )
    with pytest.raises(
        ProblemFileError, match=r"s.toml: \[design\] objectives: holding_torque_max needs a \[dynamics\]"
    ):
        study(dynamics=None, objectives={"volume_all": "max", "holding_torque_max": "min"})
    # the torque stride decides rows only with dynamics: without, the fingerprint ignores it
    assert study(dynamics=None, stride=2).fingerprint == study(dynamics=None, stride=3).fingerprint
    assert study(stride=2).fingerprint != study(stride=3).fingerprint


def test_holding_torque_as_an_objective():
    objectives = {"volume_all": "max", "holding_torque_max": "min"}
    result = run_study(study(objectives=objectives, samples=10))
    ok = [r for r in result.rows if r["status"] == "ok" and math.isfinite(r["holding_torque_max"])]
    assert len(ok) >= 3
    F = np.array([[-r["volume_all"], r["holding_torque_max"]] for r in ok])
    expected = {r["design_id"] for r, keep in zip(ok, pareto_front(F)) if keep}
    assert set(result.front.tolist()) == expected
    for i in expected:  # no row beats a front row in both objectives
        a = next(r for r in ok if r["design_id"] == i)
        assert not any(
            r["volume_all"] >= a["volume_all"] and r["holding_torque_max"] < a["holding_torque_max"]
            for r in ok
        )
    nsga = run_study(study(objectives=objectives, method="nsga2", nsga2={"population": 4, "generations": 2}))
    assert len(nsga.rows) == 9 and len(nsga.front) >= 1


def test_study_dynamics_is_read_as_a_problem_file_reads_it():
    with pytest.raises(ProblemFileError, match=r"s.toml: \[dynamics.payload\] mas: unknown key"):
        study({"payload": {"mas": 2.0}})
    with pytest.raises(ProblemFileError, match=r"s.toml: \[dynamics.crank\] mass: must be from 0 to 1000 kg"):
        study({"crank": {"mass": -1.0}})
    with pytest.raises(ProblemFileError, match=r"\[design\] torque_stride: must be an integer >= 1"):
        study(stride=0)
    with pytest.raises(
        ProblemFileError, match=r"s.toml: \[limits\] torque: a study measures the largest holding torque"
    ):
        study_from_dict({"design": {}, "dynamics": DYNAMICS, "limits": {"torque": 0.5}}, "s.toml")
    s = study()
    model = problem_from_dict({"dynamics": DYNAMICS}).dynamics
    assert s.dynamics.payload.mass == model.payload.mass == 2.0
    assert np.array_equal(s.dynamics.rods.mass, model.rods.mass)


def test_best_design_file_carries_the_payload_and_the_study_pickles():
    s = study()
    row = evaluate_design(s, Design(4, tuple(paper_design())))
    problem = problem_from_dict(tomllib.loads(problem_text(s, row)))
    assert problem.dynamics.payload.mass == 2.0
    assert np.array_equal(problem.dynamics.cranks.mass, s.dynamics.cranks.mass)
    assert (
        problem.platform.legs.tolist()
        == Platform.from_parameters(**{p: row[p] for p in PARAMETERS}).legs.tolist()
    )
    again = evaluate_design(pickle.loads(pickle.dumps(s)), Design(4, tuple(paper_design())))
    assert again["holding_torque_max"] == row["holding_torque_max"]
    assert again["holding_torque_drive"] == row["holding_torque_drive"]
