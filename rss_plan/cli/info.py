"""``rss-plan info``: what rss_plan understood of a platform, and a drawing to hold next to the hardware.

Prints the per-leg table (joints, crank plane, shaft axis, lengths, branch,
drive range in rad, deg and the drive's own units), the home pose, the drive
conventions and the margins at home (drive limits, crank-rod, platform
singularity against the ``[limits]`` guard); ``--json`` gives the same as one
object, ``--out rig.png`` draws the rig at home (:mod:`rss_plan.plots.rig_drawing`).
"""

from __future__ import annotations

import numpy as np

from ..kinematics.singularity import SingularityGuard
from ..platform.geometry import Platform
from ..problem import load_problem
from ..rigs.report import rig_drawing_data, rig_report
from ._common import dump_json, print_notes, writing

__all__ = ["register", "ORDER"]

ORDER = 15


def register(sub) -> None:
    p = sub.add_parser(
        "info",
        help="the platform as rss_plan reads it: leg table, home, conventions, margins, drawing",
        description=(
            "Print the platform of a problem file as rss_plan understood it: per leg the base joint A_i, the"
            " platform joint B~_i, the crank direction u_i, the shaft axis (positive rotation by the right"
            " hand), l1, l2, the branch and the drive range (rad, deg, drive units); the home pose; the drive"
            " conventions; and the margins at home. --out writes a PNG drawing of the rig at home (top and"
            " side view). Exit 0 when the home pose is feasible and within the singularity guard, 1 when not,"
            " 2 for input errors."
        ),
    )
    p.add_argument(
        "problem", nargs="?", metavar="PROBLEM", help="problem file (TOML); default the paper's platform"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    p.add_argument("--out", metavar="FILE.png", help="write the drawing of the rig at home")
    p.set_defaults(func=_info)


def _fmt(v, digits: int = 2) -> str:
    return "(" + ", ".join(f"{float(x) + 0.0:.{digits}f}" for x in np.round(v, digits)) + ")"


def _print_report(report: dict) -> None:
    unit = report["drive_unit"]
    print(f"platform {report['platform']}")
    print(
        f"{'leg':>3}  {'A_i [mm]':>24}  {'B~_i [mm] (platform frame)':>26}  {'u_i':>21} "
        f" {'shaft axis a_i':>21}  {'l1':>6}  {'l2':>6}  {'sigma':>5}"
    )
    for leg in report["legs"]:
        print(
            f"{leg['leg']:>3}  {_fmt(leg['base_joint_mm']):>24}  {_fmt(leg['platform_joint_mm']):>26}  "
            f"{_fmt(leg['crank_direction'], 3):>21}  {_fmt(leg['shaft_axis'], 3):>21}  {leg['l1_mm']:>6.2f}  "
            f"{leg['l2_mm']:>6.2f}  {leg['branch']:>+5d}"
        )
    head = f"{'leg':>3}"
    if unit is not None:  # the user's own units first
        head += f"  {'drive range [' + unit + ']':>22}  {'home [' + unit + ']':>12}"
    head += f"  {'theta range [rad]':>20}  {'theta range [deg]':>18}"
    head += f"  {'home theta [deg]':>16}  {'limit margin [deg]':>18}  {'crank-rod [deg]':>15}  status"
    print(head)
    for leg in report["legs"]:
        line = f"{leg['leg']:>3}"
        if unit is not None:
            line += f"  {_fmt(leg['range_drive'], 2):>22}  {leg['home_drive']:>12.3f}"
        line += f"  {_fmt(leg['range_rad'], 4):>20}  {_fmt(leg['range_deg'], 2):>18}"
        line += (
            f"  {leg['home_theta_deg']:>16.3f}  {leg['home_limit_margin_deg']:>18.3f}  "
            f"{leg['home_crank_rod_margin_deg']:>15.3f}  {leg['home_status']}"
        )
        print(line)
    home = report["home"]
    print(
        f"home pose ({home['source']}): x, y, z = {_fmt(home['position_mm'], 4)} mm, "
        f"roll, pitch, yaw = {_fmt(home['orientation_deg'], 4)} deg"
    )
    print("conventions:")
    for line in report["conventions"]:
        print(f"  {line}")
    m = report["margins"]
    if m["feasible"]:
        print(
            f"margins at home: drive limits {m['limit_margin_deg']:.3f} deg, crank-rod"
            f" {m['crank_rod_margin_deg']:.3f} deg (guard {m['min_crank_rod_deg']:.3g} deg), platform"
            f" singularity {m['platform_margin']:.4g} (guard {m['min_platform_margin']:.3g}):"
            f" {'within' if m['within_guard'] else 'BELOW'} the guard"
        )
    else:
        print("margins at home: the home pose is not feasible (see the status column)")
    device = report.get("device")
    if device is not None:
        print(f"device: {device['line']}")
        if "step_deg" in device:
            print(
                "  one wire step per leg: "
                + ", ".join(f"{d:.4g}" for d in device["step_deg"])
                + " deg of drive angle"
            )


def device_report(problem) -> dict | None:
    """The ``[device]`` of a problem and one wire step of it, in drive units and in drive angle; None without
    one.

    Raises
    ------
    DeviceError
        A device that does not fit the platform's drives (named).
    """
    spec, drives = problem.device, problem.platform.drives
    if spec is None:
        return None
    if drives is None:
        return {
            "kind": spec.kind.value,
            "port": spec.port,
            "line": f"{spec.kind.value} on {spec.port}: needs [drives]",
        }
    from ..devices import make_device

    device = make_device(spec, drives)
    step_deg = np.degrees(np.asarray(device.resolution, dtype=float) / drives.scale)
    return {
        "kind": spec.kind.value,
        "port": spec.port,
        "channels": list(spec.channels),
        "rate_hz": spec.rate_hz,
        "step": device.resolution_text,
        "step_drive": np.asarray(device.resolution, dtype=float),
        "step_deg": step_deg,
        "line": device.describe(),
    }


def _info(args) -> int:
    device = None
    if args.problem:
        problem = load_problem(args.problem)
        platform, guard = problem.platform, problem.guard
        notes = print_notes("info", problem)
        device = device_report(problem)
    else:
        platform, guard, notes = Platform.paper(), SingularityGuard(), []
    report = rig_report(platform, guard)
    report["device"] = device
    files = []
    if args.out:
        from ..plots import use_file_backend
        from ..plots.rig_drawing import rig_figure

        use_file_backend()
        drawing = rig_drawing_data(platform)
        with writing("--out", args.out):
            files.append(str(rig_figure(drawing, args.out)))
    if args.json:
        print(dump_json({**report, "files": files, "notes": notes}))
    else:
        _print_report(report)
        for f in files:
            print(f"wrote {f}")
    return 0 if report["margins"]["within_guard"] else 1
