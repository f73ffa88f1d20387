"""``rss-plan demo``: the paper's cases end to end, no arguments needed.

Runs the paper's operating area zone (521 x 521 x 161 grid, zero
orientation) and plans its spiral (eq. 9) with the limits CONVENTIONS
assumes, time-optimal and jerk-limited; writes the figures, the trajectory
CSV files and a short summary into one folder and prints where.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

from ..io import write_trajectory_csv
from ..planning.timing import JerkOptions
from ..problem import operating_zone_from_problem, plan_problem, problem_from_dict
from ._common import to_jsonable
from .view import write_views

__all__ = ["register", "ORDER", "SPIRAL_PROBLEM", "run_demo"]

ORDER = 90

#: The problem of ``problems/paper_spiral.toml``, kept here so the demo runs from an installed package.
SPIRAL_PROBLEM = """
[platform]
preset = "paper"

[limits]
theta_deg = [-90, 90]
velocity = 2.0
acceleration = 20.0
jerk = 400.0

[path]
kind = "helix"
radius = 30.0
omega = 0.4
pitch = 1.5
z0 = 225.0
s = [1.0, 20.0]
orientation_deg = [0, 0, 0]

[output]
rate_hz = 1000
"""


def register(sub) -> None:
    p = sub.add_parser(
        "demo",
        help="the paper's workspace and spiral, end to end (figures, CSV, summary)",
        description=(
            "Compute the paper's operating area zone and plan its spiral (eq. 9) with 2 rad/s, 20 rad/s^2 "
            "and 400 rad/s^3 per drive; write figures, trajectory CSV files and a summary into a folder."
        ),
    )
    p.add_argument(
        "--out", metavar="DIR", default="rss_plan_demo", help="output folder (default ./rss_plan_demo)"
    )
    p.set_defaults(func=_demo)


def _torque_figure(out: Path):
    """Holding torque over the paper's zone for the example payload of ``problems/payload_spiral.toml``."""
    from ..dynamics import CrankBody, DynamicsModel, PayloadBody, RodBody, holding_torque_map, torque_limits
    from ..platform.geometry import Platform
    from ..plots.torque import torque_map_figure

    model = DynamicsModel(
        PayloadBody(2.0, [0.0, 0.0, 30.0], [0.010, 0.010, 0.018]),
        CrankBody(0.03, 30.0, 4e-5),
        RodBody(0.012, 0.5, 2.8e-5),
    )
    tmap = holding_torque_map(Platform.paper(), model, torque_limits(kgcm=4.5), step=2.0)
    title = (
        "Holding torque of the paper's rig over its zone: 2 kg payload 30 mm above O, 30 g cranks, 12 g"
        f" rods; limit 4.5 kg·cm (0.441 N·m); torque zone {100 * tmap.fraction_of_zone:.1f} % of the zone"
    )
    path = torque_map_figure(tmap, out / "paper_torque_zone.png", z=250.0, title=title)
    line = (
        f"holding torque, 2 kg payload: up to {tmap.summary()['max_holding_torque_nm']:.3f} N·m over the"
        f" zone; within 4.5 kg·cm at {100 * tmap.fraction_of_zone:.1f} % of its points (2 mm grid)"
    )
    return path, tmap.summary(), line


def run_demo(out: str | Path = "rss_plan_demo") -> dict:
    """Run the demo into folder ``out``; returns the summary (also written as ``summary.json``).

    Parameters
    ----------
    out : str or Path
        Output folder, created when missing.

    Returns
    -------
    dict
        ``workspace``, ``spiral``, ``spiral_jerk_limited`` and ``torque_zone`` summaries and ``files``.
    """
    from ..plots import use_file_backend
    from ..plots.trajectory import plot_drive_profiles, trajectory_figures
    from ..plots.workspace import workspace_figures

    use_file_backend()

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    problem = problem_from_dict(tomllib.loads(SPIRAL_PROBLEM), out / "paper_spiral.toml")
    files: list[Path] = []

    t0 = time.perf_counter()
    zone = operating_zone_from_problem(problem)
    zone_seconds = time.perf_counter() - t0
    files.extend(Path(f) for f in workspace_figures(zone, out))

    plan_problem(problem)  # the first call compiles the kinematics kernels; time the second
    t0 = time.perf_counter()
    spiral = plan_problem(problem)
    plan_seconds = time.perf_counter() - t0
    smooth = plan_problem(problem, jerk=JerkOptions())
    files.append(write_trajectory_csv(out / "paper_spiral.csv", spiral))
    files.append(write_trajectory_csv(out / "paper_spiral_jerk_limited.csv", smooth))
    files.extend(trajectory_figures(spiral, problem.platform, out, zone=zone, name="paper_spiral"))
    files.extend(
        write_views(problem, spiral, out, name="paper_spiral")
    )  # view.html (with the view extra) and the GIF
    jerk_figure = out / "paper_spiral_jerk_limited_profiles.png"
    title = f"paper_spiral: jerk-limited, {smooth.duration:.3f} s"
    files.append(
        plot_drive_profiles(
            smooth,
            smooth.limits,
            jerk_figure,
            drive_limits=problem.platform.drive_limits,
            jerk=True,
            title=title,
        )
    )

    torque_path, torque_summary, torque_line = _torque_figure(out)
    files.append(torque_path)

    summary = {
        "torque_zone": torque_summary,
        "workspace": {**zone.summary(), "seconds": zone_seconds},
        "spiral": {**spiral.summary(), "planning_seconds": plan_seconds},
        "spiral_jerk_limited": smooth.summary(),
    }
    lines = [
        "rss-plan demo: the paper's operating area zone and its spiral (eq. 9)",
        f"workspace: {zone.message} ({zone_seconds:.2f} s)",
        (
            f"spiral, time-optimal: {spiral.duration:.4f} s (toppra optimum {spiral.optimal_duration:.4f} s),"
            f" largest |omega|/limit {spiral.max_velocity_ratio:.4f}, |alpha|/limit"
            f" {spiral.max_acceleration_ratio:.4f}, planned in {plan_seconds:.3f} s"
        ),
        (
            f"spiral, jerk-limited: {smooth.duration:.4f} s (+{smooth.extra_duration:.4f} s), |jerk|/limit"
            f" {smooth.max_jerk_ratio:.4f}, largest path deviation {smooth.max_path_deviation_mm:.2g} mm"
        ),
        "limits: 2 rad/s, 20 rad/s^2, 400 rad/s^3 per drive; samples at 1000 Hz",
        torque_line,
    ]
    (out / "summary.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")
    files.append(out / "summary.txt")
    summary["files"] = [str(f) for f in files] + [str(out / "summary.json")]
    (out / "summary.json").write_text(json.dumps(to_jsonable(summary), indent=2) + "\n", encoding="utf-8")
    summary["lines"] = lines
    return summary


def _demo(args) -> int:
    summary = run_demo(args.out)
    for line in summary["lines"]:
        print(line)
    print(f"wrote {len(summary['files'])} files into {Path(args.out).resolve()}:")
    for f in summary["files"]:
        print(f"  {Path(f).name}")
    return 0
