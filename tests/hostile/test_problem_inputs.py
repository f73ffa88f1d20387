"""Hostile problem files, options and API calls: each refused with one clear message, no traceback or hang.

The horn form and presets, ``[drives]``, ``[dynamics]``, ``plan --jerk`` limits, ``design`` options and
journals, torque-guarded streams and the Python API with wrong types, shapes and NaN.
"""

from __future__ import annotations

import json
import math
import socket
from pathlib import Path

import numpy as np
import pytest

from rss_plan import MotionLimits, Platform, fk, ik, jacobian, load_problem
from rss_plan.cli import main
from rss_plan.errors import GeometryError, ProblemFileError, RSSPlanError
from rss_plan.platform.drive_map import DriveMap
from rss_plan.rigs.horns import platform_from_horns

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
HOBBY = (PROBLEMS / "hobby_horns.toml").read_text()
PAYLOAD = (PROBLEMS / "payload_spiral.toml").read_text()
LEG2 = "base_joint = [-30.0, 70.0, 20.0]\nplatform_joint = [-45.053, 31.547, -8.0]"
LEG1 = "base_joint = [30.0, 70.0, 20.0]\nplatform_joint = [45.053, 31.547, -8.0]"


def _load(tmp_path, text):
    path = tmp_path / "p.toml"
    path.write_text(text)
    return load_problem(path)


def _refused(tmp_path, text, match):
    with pytest.raises(ProblemFileError, match=match):
        _load(tmp_path, text)


# --------------------------------------------------------------------------- the horn form
@pytest.mark.parametrize(
    "old, new, match",
    [
        ("l1 = 25.0 ", "l1 = 0.0 ", r"\[platform\] l1: crank length must be positive, got 0.0"),
        ("l1 = 25.0 ", "l1 = -25.0 ", r"l1: crank length must be positive"),
        ("l1 = 25.0 ", "l1 = nan ", r"l1: crank length must be finite"),
        ("l1 = 25.0 ", "l1 = 1e300 ", r"l1: must be at most 100000 mm"),
        ("l2 = 120.0 ", "l2 = inf ", r"l2: rod length must be finite"),
        ("l1 = 25.0 ", "l1 = 200.0 ", r"no home pose: .* rods cannot all close"),
        (LEG2, LEG1, r"base_joints of legs 1 and 2 coincide"),
        (
            "base_joint = [30.0, 70.0, 20.0]",
            "base_joint = [30.0, 70.0]",
            r"leg 1, base_joint: must be a list of 3",
        ),
        (
            "shaft_axis = [1.0, 0.0, 0.0]",
            "shaft_axis = [0.0, 0.0, 0.0]",
            r"shaft_axis of leg 1 must be a non-zero",
        ),
        (
            "shaft_axis = [1.0, 0.0, 0.0]",
            "shaft_axis = [nan, 0.0, 0.0]",
            r"leg 1, shaft_axis: must not hold NaN",
        ),
        (
            "servo_range_deg = [-90, 90]",
            "servo_range_deg = [90, -90]",
            r"servo_range_deg: must be \[lo, hi\] with lo < hi",
        ),
        (
            "servo_range_deg = [-90, 90]",
            "servo_range_deg = [-90, 0, 90]",
            r"servo_range_deg: must be a list of 2",
        ),
        ("servo_sign = 1 ", "servo_sign = 0 ", r"servo_sign: must be \+1 or -1"),
    ],
)
def test_horn_form_values(tmp_path, old, new, match):
    assert old in HOBBY
    _refused(tmp_path, HOBBY.replace(old, new, 1), match)


def test_horn_form_leg_counts(tmp_path):
    five = HOBBY[: HOBBY.rindex("[[platform.legs]]")] + HOBBY[HOBBY.index("[drives]") :]
    _refused(tmp_path, five, r"\[platform\] legs: must be a list of 6 tables")
    extra = (
        "[[platform.legs]]\n"
        + LEG1.replace("30.0, 70.0", "1.0, 2.0")
        + "\nshaft_axis = [1, 0, 0]\nhorn_direction = [0, 1, 0]\n"
    )
    _refused(tmp_path, HOBBY.replace("[drives]", extra + "\n[drives]"), r"must be a list of 6 tables")


def test_presets_take_no_geometry(tmp_path):
    _refused(
        tmp_path,
        '[platform]\npreset = "stewartjs-hexagonal"\nl1 = 20.0\n',
        r"l1: cannot be combined with preset",
    )
    _refused(tmp_path, '[platform]\npreset = "flypt-nonsense"\n', r"unknown platform preset")


# --------------------------------------------------------------------------- [drives]
@pytest.mark.parametrize(
    "drives, match",
    [
        ('unit = "deg"\nscale = 0', r"\[drives\]: scale of drive 1 must be a positive number"),
        ('unit = "deg"\noffset = nan', r"\[drives\]: offset of drive 1 must be finite"),
        (
            'unit = "us"\nrange = [2000, 1000]',
            r"command range of drive 1 must be \[lower, upper\] with lower <= upper",
        ),
        ('unit = "counts"\nscale = 1000\nrange = [0.2, 0.8]', r"holds no whole count"),
        ('unit = "counts"\nscale = 1000\noffset = 99999999999999999999999', r"offset must be at most 1e\+15"),
        ('unit = "counts"\nscale = 1e10', r"scale must be at most 1e\+09"),
    ],
)
def test_drives_table_values(tmp_path, drives, match):
    _refused(tmp_path, f'[platform]\npreset = "paper"\n[drives]\n{drives}\n', match)


@pytest.mark.parametrize(
    "drives, match",
    [
        ('unit = "us"\nscale = 0', r"\[drives\]: scale must be > 0"),
        ('unit = "us"\noffset = nan', r"\[drives\]: offset must be finite"),
        ('unit = "us"\nsign = -1', r"sign: with the horn form .* servo_sign"),
    ],
)
def test_drives_with_the_horn_form(tmp_path, drives, match):
    _refused(tmp_path, HOBBY.replace('unit = "us"', drives), match)


def test_counts_at_the_largest_offset_stay_whole_and_exact(tmp_path):
    p = _load(tmp_path, HOBBY.replace('unit = "us"', 'unit = "counts"\nscale = 1e9\noffset = 1e15')).platform
    lo, hi = p.drive_limits[:, 0], p.drive_limits[:, 1]
    theta = lo + np.linspace(0, 1, 101)[:, None] * (hi - lo)
    counts = p.drives.to_command(theta)
    assert (
        (counts == np.round(counts)).all()
        and (counts >= p.drives.lower).all()
        and (counts <= p.drives.upper).all()
    )
    # half a count, plus the float spacing of numbers near 1e15 (1/8 count)
    assert np.abs(p.drives.to_theta(counts) - theta).max() <= (0.5 + 0.125) / 1e9


# --------------------------------------------------------------------------- [dynamics] and torque limits
@pytest.mark.parametrize(
    "old, new, match",
    [
        ("mass = 2.0", "mass = -2.0", r"\[dynamics.payload\] mass: must be >= 0"),
        ("mass = 2.0", "mass = nan", r"\[dynamics.payload\] mass: must be finite"),
        ("mass = 0.03", "mass = -0.03", r"\[dynamics.crank\] mass"),
        (
            "inertia = [0.010, 0.010, 0.018]",
            "inertia = [0.01, 0.01, 0.018, 0.5, 0, 0]",
            r"not that of a rigid body",
        ),
        ("inertia = [0.010, 0.010, 0.018]", "inertia = [-0.01, 0.01, 0.018]", r"moments .* must be >= 0"),
        ("inertia = [0.010, 0.010, 0.018]", "inertia = [0.01, 0.01, nan]", r"\[dynamics.payload\] inertia"),
        ("com = [0.0, 0.0, 30.0]", "com = [5000.0, 0.0, 30.0]", r"com: .* a payload outside the platform"),
        ("torque_kgcm = 4.5", "torque_kgcm = 0", r"torque_kgcm: must be positive and finite"),
        ("torque_kgcm = 4.5", "torque_kgcm = inf", r"torque_kgcm: must be positive and finite"),
    ],
)
def test_dynamics_values(tmp_path, old, new, match):
    assert old in PAYLOAD
    _refused(tmp_path, PAYLOAD.replace(old, new, 1), match)


# --------------------------------------------------------------------------- plan --jerk with extreme limits
@pytest.mark.parametrize("jerk", ["0", "-5", "nan", "inf", "1e12"])
def test_jerk_limits_out_of_range(tmp_path, jerk):
    _refused(tmp_path, HOBBY.replace("jerk = 2000.0", f"jerk = {jerk}"), r"\[limits\] jerk")


# --------------------------------------------------------------------------- design
STUDY = """[design]
method = "grid"
levels = 2
dexterity_points = 10
baseline = false
[design.parameters]
l1 = [60.0, 70.0]
[workspace]
x = [-20.0, 20.0]
y = [-20.0, 20.0]
z = [240.0, 260.0]
step = 10.0
"""


def _design(tmp_path, capsys, *options, study=STUDY):
    path = tmp_path / "s.toml"
    path.write_text(study)
    code = main(
        ["design", str(path), "--out", str(tmp_path / "d.parquet"), "--no-progress", *map(str, options)]
    )
    return code, capsys.readouterr().err


@pytest.mark.parametrize(
    "option",
    [["--processes", "0"], ["--processes", "-3"], ["--processes", "100000"], ["--local-cluster", "100000"]],
)
def test_design_silly_worker_counts(tmp_path, capsys, option):
    code, err = _design(tmp_path, capsys, *option)
    assert code == 2 and option[0] in err and "workers" in err


@pytest.mark.parametrize(
    "extra, match",
    [
        ('method = "nsga2"\n[design.nsga2]\npopulation = 2\n', r"population: must be an integer from 4"),
        (
            'method = "nsga2"\n[design.nsga2]\npopulation = 100000\ngenerations = 100000\n',
            r"more than the 1000000",
        ),
        ('method = "nsga2"\n[design.nsga2]\ngenerations = -1\n', r"generations: must be an integer from 1"),
        ('method = "nsga2"\n[design.nsga2]\nmutation = 0.5\n', r"mutation: unknown key"),
    ],
)
def test_design_nsga2_options_out_of_range(tmp_path, capsys, extra, match):
    study = STUDY.replace('method = "grid"\n', "").replace("[workspace]", "") + "\n"
    study = study.replace("[design.parameters]", extra.split("\n[design.nsga2]")[0] + "\n[design.parameters]")
    study = (
        study.replace("step = 10.0", "step = 10.0\n") + "[design.nsga2]" + extra.split("[design.nsga2]")[1]
    )
    study = study.replace("x = [-20.0", "[workspace]\nx = [-20.0") if "[workspace]" not in study else study
    code, err = _design(tmp_path, capsys, study=study)
    assert code == 2 and __import__("re").search(match, err), err


def test_design_sweep_sizes(tmp_path, capsys):
    code, err = _design(
        tmp_path,
        capsys,
        study=STUDY.replace('method = "grid"\nlevels = 2', 'method = "lhs"\nsamples = 10000000000'),
    )
    assert code == 2 and "samples: must be an integer from 1 to 1000000" in err
    code, err = _design(tmp_path, capsys, study=STUDY.replace("levels = 2", "levels = 2000000"))
    assert code == 2 and "levels" in err


@pytest.mark.parametrize(
    "orientations, match",
    [
        ("[[nan, 0, 0]]", r"\[design\] orientation 1, orientations_deg: must not hold NaN"),
        (
            "[[0, 0, 0], [0, inf, 0]]",
            r"orientation 2, orientations_deg: must be from -360 to 360 deg, got inf",
        ),
        ("[[0, 0, 1e9]]", r"orientation 1, orientations_deg: must be from -360 to 360 deg"),
        ("[[0, 0, 0, 0]]", r"orientation 1, orientations_deg: must be a list of 3 numbers"),
        ("[]", r"orientations_deg: must be a list of 1 to 100 \[roll, pitch, yaw\]"),
        (
            "[" + ", ".join(["[0, 0, 0]"] * 101) + "]",
            r"orientations_deg: must be a list of 1 to 100 .* got 101",
        ),
    ],
)
def test_design_orientations_out_of_range(tmp_path, capsys, orientations, match):
    study = STUDY.replace("baseline = false", f"baseline = false\norientations_deg = {orientations}")
    code, err = _design(tmp_path, capsys, study=study)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "s.toml" in err
    assert __import__("re").search(match, err), err


def test_design_parameter_bounds_name_the_key(tmp_path, capsys):
    for bounds, match in (
        ("[60.0, inf]", r"\[design.parameters\] l1: must be finite, got \[60.0, inf\]"),
        ("[nan, 70.0]", r"l1: must not hold NaN"),
        ("[70.0, 60.0]", r"l1: lower 70.0 > upper 60.0"),
        ("[60.0, 65.0, 70.0]", r"l1: must be a list of 2 numbers"),
    ):
        code, err = _design(tmp_path, capsys, study=STUDY.replace("[60.0, 70.0]", bounds))
        assert code == 2 and __import__("re").search(match, err), err


def _journal(tmp_path, capsys, text: bytes):
    (tmp_path / "d.rows.jsonl").write_bytes(text)
    return _design(tmp_path, capsys, "--resume")


def test_design_resume_corrupted_truncated_or_foreign(tmp_path, capsys):
    from rss_plan.design.run import Journal
    from rss_plan.design.study import load_study

    code, err = _journal(tmp_path, capsys, b"\x00\xff\xfe garbage\n")
    assert code == 2 and "d.rows.jsonl" in err and "not a design study journal" in err
    code, err = _journal(tmp_path, capsys, b'{"format": "rss_plan-design-journal-1", "fingerprint": "abc"}\n')
    assert code == 2 and ("another study" in err or "not a design study journal" in err)
    # this study's own header, then lines that are not its rows
    study = load_study(tmp_path / "s.toml")
    fresh = tmp_path / "fresh.rows.jsonl"
    Journal(fresh, study).close()
    header = fresh.read_text().splitlines()[0]
    for bad, match in (
        ("[1, 2, 3]", "a list, not an object"),
        ('{"design_id": "x"}', "design_id must be a whole"),
        ('{"design_id": 0, "evil": 1}', "unknown column 'evil'"),
        ('{"design_id": 0, "volume_all": "big"}', "column 'volume_all' must be float"),
        ("{not json", "line 2 is not JSON"),
    ):
        fresh.write_text(header + "\n" + bad + "\n")
        with pytest.raises(RSSPlanError, match=match):
            Journal(fresh, study, resume=True)
    # a last line cut by an interruption is dropped
    fresh.write_text(header + '\n{"design_id": 0, "volu')
    Journal(fresh, study, resume=True).close()
    assert fresh.read_text() == header + "\n"


def test_design_scheduler_refused_or_not_an_address():
    pytest.importorskip("distributed")
    from rss_plan.design.executors import make_executor

    with socket.socket() as closed:
        closed.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{closed.getsockname()[1]}"  # bound, not listening: refused
    with pytest.raises(RSSPlanError, match=rf"Dask scheduler {address}: cannot connect .* after 2 s"):
        make_executor(scheduler=address, connect_timeout=2.0)
    for bad in ("nonsense", "tcp://127.0.0.1", "tcp://127.0.0.1:99999", "foo://host:1"):
        with pytest.raises(RSSPlanError, match="not a scheduler address"):
            make_executor(scheduler=bad, connect_timeout=0.5)
    for timeout in (0, -1.0, math.nan, math.inf, 1e9, "10", True):
        with pytest.raises(ValueError, match="connect_timeout must be more than 0"):
            make_executor(scheduler=address, connect_timeout=timeout)


class _Server:
    """A TCP server on 127.0.0.1 that accepts every connection and then never answers, or answers
    with bytes that are not Dask's protocol."""

    def __init__(self, answer: bytes = b""):
        import threading

        self._socket = socket.socket()
        self._socket.bind(("127.0.0.1", 0))
        self._socket.listen(8)
        self.address = f"tcp://127.0.0.1:{self._socket.getsockname()[1]}"
        self.accepted = []
        self._answer = answer
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                conn, _ = self._socket.accept()
            except OSError:  # closed
                return
            self.accepted.append(conn)  # held open, never read
            if self._answer:
                conn.sendall(self._answer)

    def close(self):
        self._socket.close()
        for conn in self.accepted:
            conn.close()


def _design_in_thread(tmp_path, capsys, *options, study=STUDY):
    """``_design`` in a thread, so that a hang fails the test instead of holding it."""
    import threading

    outcome = {}
    thread = threading.Thread(
        target=lambda: outcome.update(code=_design(tmp_path, capsys, *options, study=study))
    )
    thread.start()
    thread.join(60.0)
    assert not thread.is_alive(), f"rss-plan design {' '.join(options)} still running after 60 s"
    return outcome["code"]


@pytest.mark.parametrize("answer", [b"", b"HTTP/1.1 400 Bad Request\r\n\r\n", b"\xff" * 4096])
def test_design_scheduler_that_accepts_and_never_answers(tmp_path, capsys, answer):
    pytest.importorskip("distributed")
    server = _Server(answer)
    try:
        code, err = _design_in_thread(tmp_path, capsys, "--scheduler", server.address, "--connect-timeout", 1)
    finally:
        server.close()
    assert server.accepted, "the test server was never connected to"
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"rss-plan design: error: --scheduler: Dask scheduler {server.address}: ")
    assert ("took no handshake within 1.5 s" if not answer else "answers, but not as a Dask scheduler") in err
    assert not (tmp_path / "d.parquet").exists()


def test_design_scheduler_where_nothing_listens(tmp_path, capsys):
    pytest.importorskip("distributed")
    with socket.socket() as closed:
        closed.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{closed.getsockname()[1]}"
    code, err = _design_in_thread(tmp_path, capsys, "--scheduler", address, "--connect-timeout", 1)
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert f"--scheduler: Dask scheduler {address}: cannot connect" in err


def test_design_scheduler_from_the_study_file_names_the_key(tmp_path, capsys):
    pytest.importorskip("distributed")
    server = _Server()
    study = STUDY.replace("[design]\n", f'[design]\nscheduler = "{server.address}"\n')
    try:
        code, err = _design_in_thread(tmp_path, capsys, "--connect-timeout", 0.5, study=study)
    finally:
        server.close()
    assert code == 2 and "[design] scheduler: Dask scheduler" in err and "took no handshake" in err


@pytest.mark.parametrize("timeout", ["0", "-1", "nan", "inf", "1e9"])
def test_design_connect_timeout_out_of_range(tmp_path, capsys, timeout):
    code, err = _design(tmp_path, capsys, "--scheduler", "tcp://127.0.0.1:1", "--connect-timeout", timeout)
    assert code == 2 and "--connect-timeout must be more than 0 and at most 3600 s" in err


# --------------------------------------------------------------------------- torque-guarded streams
def test_a_torque_guarded_stream_fed_refused_targets_stays_within_the_limit():
    from rss_plan.dynamics import drive_torques_from_drives
    from rss_plan.planning.streaming import RejectReason, Streamer

    p = load_problem(PROBLEMS / "payload_spiral.toml")
    s = Streamer(
        p.platform,
        p.limits,
        initial_pose=[0, 0, 250, 0, 0, 0],
        dynamics=p.dynamics,
        torque_limit=p.torque_limit,
    )
    far = [0.0, 30.0, 260.0]
    verdicts = []
    rows = []
    for k in range(6):
        verdicts.append(s.submit_pose(far if k % 2 == 0 else [0.0, -30.0, 240.0]))
        for _ in range(5):
            sp = s.step()
            rows.append((sp.theta, sp.omega, sp.alpha, np.r_[sp.position, sp.orientation]))
    verdicts.append(s.submit_pose([2.0, 1.0, 251.0]))
    for _ in range(4000):
        sp = s.step()
        rows.append((sp.theta, sp.omega, sp.alpha, np.r_[sp.position, sp.orientation]))
        if sp.status.name == "IDLE":
            break
    assert sp.status.name == "IDLE"
    assert sum(v.cause == RejectReason.TORQUE_LIMIT for v in verdicts) >= 3
    theta, omega, alpha, poses = (np.array(x) for x in zip(*rows))
    tau = drive_torques_from_drives(
        p.platform, p.dynamics, theta, omega, alpha, guess=(poses[:, :3], poses[:, 3:])
    )
    assert (np.abs(tau) / p.torque_limit).max() <= 1 + 1e-3
    assert (
        s.submit_pose([np.nan, 0.0, 250.0]).status.name == "REJECTED"
    )  # a bad target is refused, not raised


# --------------------------------------------------------------------------- the Python API
PAPER = Platform.paper()


@pytest.mark.parametrize(
    "call, error, match",
    [
        (lambda: ik("paper", [0, 0, 250]), TypeError, "expected a Platform"),
        (lambda: jacobian(None, [0, 0, 250]), TypeError, "expected a Platform"),
        (lambda: ik(PAPER, "abc"), ValueError, "expected positions as numbers"),
        (lambda: ik(PAPER, [0, 0]), ValueError, r"shape \(\.\.\., 3\)"),
        (lambda: ik(PAPER, [0, 0, 250], [0, 0]), ValueError, "expected orientation of shape"),
        (lambda: ik(PAPER, [0, 0, 250], np.ones((3, 3))), ValueError, "not a proper rotation"),
        (lambda: ik(PAPER, np.array([0, 0, 250j])), ValueError, "as numbers"),
        (lambda: fk(PAPER, "abcdef"), ValueError, "expected drive angles as numbers"),
        (lambda: fk(PAPER, [0.0] * 5), ValueError, r"shape \(\.\.\., 6\)"),
        (
            lambda: fk(PAPER, [-0.6] * 6, ([0, 0, np.nan], None)),
            ValueError,
            "guess: the start pose must be finite",
        ),
        (lambda: fk(PAPER, [-0.6] * 6, tol=math.nan), ValueError, "tol must be"),
        (lambda: fk(PAPER, [-0.6] * 6, max_iterations=10**9), ValueError, "max_iterations"),
        (
            lambda: Platform.from_parameters("170", 160, 0.5, 0.2, 45, 15, 68, 168),
            GeometryError,
            "expected R as numbers",
        ),
        (
            lambda: Platform.from_parameters(170, 160, [0.5, 1], 0.2, 45, 15, 68, 168),
            GeometryError,
            "phi_b must be one",
        ),
        (lambda: Platform.from_parameters(170, 160, 0.5, 0.2, 45, 15, math.nan, 168), GeometryError, "l1"),
        (
            lambda: platform_from_horns(
                "x", np.zeros((6, 3)), [1, 0, 0], [0, 1, 0], crank_lengths=1, rod_lengths=9
            ),
            GeometryError,
            "base_joint as numbers",
        ),
        (lambda: DriveMap(math.nan), ValueError, "scale of drive 1"),
        (lambda: DriveMap.servo_us().to_command([None] * 6), ValueError, "as numbers"),
        (lambda: MotionLimits(math.nan, 1.0), GeometryError, "velocity"),
        (lambda: MotionLimits("a", 1.0), GeometryError, "as numbers"),
    ],
)
def test_python_api_refuses_clearly(call, error, match):
    with pytest.raises(error, match=match):
        call()


def test_non_finite_poses_are_a_status_not_an_exception():
    r = ik(PAPER, [[0, 0, np.nan], [0, 0, 250]])
    assert r.feasible.tolist() == [False, True] and r.reasons()[0][0].startswith("non-finite")
    assert json.dumps(int(r.status[0, 0]))


def test_a_named_pipe_as_the_problem_file_is_refused_not_waited_on(tmp_path, capsys):
    """Opening a FIFO waits for a writer: ``rss-plan plan FIFO`` hung until killed."""
    import os

    fifo = tmp_path / "p.toml"
    os.mkfifo(fifo)
    with pytest.raises(ProblemFileError, match="a pipe, not a regular file"):
        load_problem(fifo)
    assert main(["ik", "0", "0", "250", "--platform", str(fifo)]) == 2
    assert "a pipe, not a regular file" in capsys.readouterr().err


def test_the_planners_name_an_argument_of_the_wrong_kind():
    """plan_trajectory, check_path and repair_path raised AttributeErrors from deep inside."""
    from rss_plan.analysis.feasibility import check_path
    from rss_plan.paths import HelixPath, LinePath
    from rss_plan.planning.repair import repair_path
    from rss_plan.planning.timing import plan_trajectory

    p, limits = Platform.paper(), MotionLimits(2.0, 20.0, 400.0)
    helix, line = HelixPath(30, 0.4, 1.5, 225, 1, 20), LinePath([0, 0, 270], [0, 0, 295])
    for call, match in [
        (lambda: plan_trajectory(p, None, limits), "expected a task path .* got NoneType"),
        (lambda: plan_trajectory(p, "x", limits), "expected a task path .* got str"),
        (lambda: plan_trajectory(p, helix, (2.0, 20.0)), "expected limits as MotionLimits"),
        (lambda: plan_trajectory(p, helix, limits, guard="x"), "expected guard as SingularityGuard"),
        (lambda: plan_trajectory("paper", helix, limits), "expected a Platform"),
        (lambda: check_path(p, [[0, 0, 250], [0, 0, 260]]), "expected a task path .* got list"),
        (lambda: check_path(None, helix), "expected a Platform"),
        (lambda: repair_path(p, None), "expected a task path .* got NoneType"),
        (lambda: repair_path(None, line), "expected a Platform"),
        (lambda: repair_path(p, line, {"free": ("z",)}), "expected spec as RepairSpec"),
    ]:
        with pytest.raises(TypeError, match=match):
            call()
    for rate in (True, "1000"):
        with pytest.raises(ValueError, match="rate_hz must be a positive number"):
            plan_trajectory(p, helix, limits, rate_hz=rate)


def test_options_and_tables_of_the_wrong_kind_are_named():
    """ZoneOptions(max_memory="1") and repair_poses(max_rounds="x") failed in a comparison inside;
    problem_from_dict(None) with "'NoneType' object is not iterable"."""
    from rss_plan.analysis.workspace import ZoneOptions
    from rss_plan.planning.repair import repair_poses
    from rss_plan.problem import problem_from_dict

    for bad in ("1", -1, float("nan"), 0, True):
        with pytest.raises(ValueError, match=r"max_memory \[bytes\] must be"):
            ZoneOptions(max_memory=bad)
    assert ZoneOptions(max_memory=2**30).max_memory == 2.0**30
    for bad in ("x", 0, 2.5):
        with pytest.raises(ValueError, match="max_rounds must be an integer"):
            repair_poses(Platform.paper(), np.array([[0, 0, 250.0], [0, 0, 251.0]]), max_rounds=bad)
    for bad in (None, [1], "x"):
        with pytest.raises(ProblemFileError, match="expected the problem as a table"):
            problem_from_dict(bad)
