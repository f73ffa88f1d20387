"""Hostile input to ``rss-plan plan`` and ``rss-plan repair`` (issue 15), through the real CLI.

Each case runs ``python -m rss_plan`` in a subprocess with a 2 GiB address-space
limit and a time limit, and asserts the exit code, a fragment of the one-line
message and that no traceback appears.
"""

from pathlib import Path

import pytest

import _cli
from _repo import PROBLEMS_DIR

PROBLEMS = PROBLEMS_DIR
SPIRAL = (PROBLEMS / "paper_spiral.toml").read_text()
CIRCLE = (PROBLEMS / "repair_tilted_circle.toml").read_text()
LINE = '[path]\nkind = "line"\nstart = [0, 0, 240]\nend = [10, 0, 240]\n'


def run_cli(*args, cwd=None, timeout=240):
    done = _cli.run_cli(*args, text=True, timeout=timeout, cwd=cwd)
    assert "Traceback" not in done.stderr, done.stderr[-3000:]
    return done


def expect(done, code: int, fragment: str, stream: str = "stderr"):
    text = getattr(done, stream)
    assert done.returncode == code, (done.returncode, done.stdout[-1500:], done.stderr[-1500:])
    assert fragment in text, text[-1500:]
    if code == 2:
        assert done.stderr.count("\n") == 1, done.stderr  # one line


def write(tmp_path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_huge_grid_is_refused_before_allocation():
    expect(
        run_cli("plan", PROBLEMS / "paper_spiral.toml", "--gridpoints", 100_000_000),
        2,
        "gridpoints must be at most 524288",
    )


@pytest.mark.parametrize("rate", ["0.001", "1e9"])
def test_sample_rates_out_of_range_are_refused(tmp_path, rate):
    problem = write(tmp_path, "rate.toml", SPIRAL.replace("rate_hz = 1000", f"rate_hz = {rate}"))
    expect(run_cli("plan", problem, timeout=120), 2, "rate_hz")


def test_infinite_limits_are_not_time_optimal(tmp_path):
    problem = write(tmp_path, "inf.toml", "[limits]\nvelocity = inf\nacceleration = inf\n" + LINE)
    done = run_cli("plan", problem)
    expect(done, 2, "velocity")
    assert "time-optimal trajectory" not in done.stdout


def test_a_repair_of_100000_samples_is_refused_before_allocation(tmp_path):
    problem = write(tmp_path, "big.toml", CIRCLE.replace("samples = 120", "samples = 100000"))
    expect(run_cli("repair", problem), 2, "samples")


def test_samples_too_coarse_for_the_task_are_not_nothing_to_repair(tmp_path):
    problem = write(tmp_path, "coarse.toml", CIRCLE.replace("samples = 120", "samples = 2"))
    out = tmp_path / "never.csv"
    done = run_cli("repair", problem, "--out", out)
    expect(done, 1, "too coarse to represent the task", stream="stdout")
    assert "nothing to repair" not in done.stdout and not out.exists()
    expect(run_cli("check", problem), 1, "violated stretch", stream="stdout")  # the check agrees


def test_a_margin_of_90_degrees(tmp_path):
    problem = write(tmp_path, "margin.toml", CIRCLE.replace("margin_deg = 2.0", "margin_deg = 90"))
    expect(run_cli("repair", problem), 2, "margin")


@pytest.mark.parametrize("option", ["--out", "--plots"])
def test_unwritable_output_paths_are_named(tmp_path, option):
    blocker = write(tmp_path, "a_file", "not a folder\n")
    target = blocker / "sub" / ("t.csv" if option == "--out" else "figs")
    problem = write(tmp_path, "line.toml", LINE)
    expect(run_cli("plan", problem, option, target), 2, f"cannot write {option} {target}")
    repair = write(tmp_path, "repair.toml", LINE)
    expect(run_cli("repair", repair, option, target), 2, f"cannot write {option} {target}")


def waypoint_problem(tmp_path, csv_name: str) -> Path:
    return write(tmp_path, "w.toml", f'[path]\nkind = "waypoints"\nfile = "{csv_name}"\n')


def test_a_waypoint_cell_over_128_kib(tmp_path):
    write(tmp_path, "big.csv", "x,y,z,roll,pitch,yaw\n" + "1" * 200_000 + ",0,240,0,0,0\n0,0,240,0,0,0\n")
    expect(run_cli("plan", waypoint_problem(tmp_path, "big.csv")), 2, "big.csv: line 2: not a CSV row")


def test_a_duplicate_waypoint_column(tmp_path):
    write(tmp_path, "dup.csv", "x,y,z,roll,pitch,yaw,z\n0,0,240,0,0,0,1\n10,0,240,0,0,0,1\n")
    expect(run_cli("plan", waypoint_problem(tmp_path, "dup.csv")), 2, "duplicate column 'z'")


def test_an_unrelated_file_as_waypoints_is_not_echoed(tmp_path):
    secret = "password=" + "hunter2" * 300
    write(tmp_path, "notes.csv", secret + "\nsecond line\n")
    done = run_cli("plan", waypoint_problem(tmp_path, "notes.csv"))
    expect(done, 2, "missing column 'x'")
    assert secret not in done.stderr and len(done.stderr) < 800


def test_a_device_as_waypoints_is_never_read(tmp_path):
    expect(run_cli("plan", waypoint_problem(tmp_path, "/dev/zero"), timeout=60), 2, "not a regular file")


def test_a_problem_file_that_is_not_utf8(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b'[path]\nkind = "line"\n# \xff\xfe\n')
    expect(run_cli("plan", bad), 2, "bad.toml")


def test_a_motion_too_slow_at_any_rate_is_not_told_to_lower_the_rate(tmp_path):
    """A speed limit of 1e-6 mm/s makes the spiral take 2e8 s: no rate holds it, and 'lower the rate'
    could not help."""
    done = run_cli("plan", PROBLEMS_DIR / "paper_spiral.toml", "--max-speed", "1e-6", timeout=120)
    assert done.returncode == 2
    assert "even at the lowest rate (1 Hz)" in done.stderr and "lower the rate" not in done.stderr
