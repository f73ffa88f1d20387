"""Draw one leg of a horn-form platform in its crank plane: docs/horn_leg.png.

The plane is seen along the shaft axis (the shaft points into the page, so
the servo's positive direction, right-handed about the shaft, is clockwise
here when servo_sign = +1). Drawn: the shaft, the horn at the servo's zero
(dashed), the servo's positive rotation (arrow), the crank at theta for a
pose, the rod to the platform joint (projected into the plane), u_i, w_i,
theta and the servo reading.

Run: ``python examples/draw_horn_leg.py [PROBLEM.toml] [LEG] [OUT.png]``
(default: problems/hobby_horns.toml, leg 1, docs/horn_leg.png).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from rss_plan import ik
from rss_plan.kinematics.core import crank_tips, platform_joints_world
from rss_plan.plots import plt, save, use_file_backend
from rss_plan.problem import load_problem, read_toml_file

ROOT = Path(__file__).resolve().parent.parent


def draw(problem_file: Path, leg: int, out: Path, target_deg: float = 30.0) -> Path:
    """Draw ``leg`` (1..6) of the problem's platform, raised from home until its servo turned ``target_deg``
    from zero."""
    platform = load_problem(problem_file).platform
    table = read_toml_file(problem_file)["platform"]
    spec = table["legs"][leg - 1]
    i = leg - 1
    shaft = np.array(spec["shaft_axis"], dtype=float)
    shaft /= np.linalg.norm(shaft)
    horn = np.array(spec["horn_direction"], dtype=float)
    horn /= np.linalg.norm(horn)
    sign = spec.get("servo_sign", table.get("servo_sign", 1))
    u = platform.crank_directions[i]
    w = np.array([0.0, 0.0, 1.0])
    # page coordinates: y along w, z (toward the reader) along -shaft, so x = y x z
    right = np.cross(w, -shaft)
    home = platform.home_pose
    rises = np.linspace(0.0, 0.5 * float(platform.rod_lengths[i]), 200)
    thetas = ik(platform, home[:3] + rises[:, None] * w, home[3:]).theta
    moved = np.abs(
        np.degrees(thetas[:, i] - thetas[0, i])
    )  # the servo turns as theta does (|d reading| = |d theta|)
    rise = rises[int(np.nanargmin(np.abs(moved - target_deg)))]
    pose = home[:3] + rise * w
    theta = ik(platform, pose, home[3:]).theta
    a = platform.base_joints[i]
    c = crank_tips(platform, theta)[i]
    b = platform_joints_world(platform, pose, home[3:])[i]

    def page(p):
        d = np.asarray(p) - a
        return np.array([d @ right, d @ w])

    l1 = float(platform.crank_lengths[i])
    reading = float(platform.drives.to_command(theta)[i])
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    ax.add_patch(plt.Circle((0, 0), 0.12 * l1, fill=False, lw=1.5))
    ax.plot([-0.085 * l1, 0.085 * l1], [-0.085 * l1, 0.085 * l1], "k-", lw=1.2)
    ax.plot([-0.085 * l1, 0.085 * l1], [0.085 * l1, -0.085 * l1], "k-", lw=1.2)
    ax.annotate("shaft_axis\n(into the page)", (-0.15 * l1, -0.15 * l1), fontsize=8, ha="right", va="top")
    zero = page(a + l1 * horn)
    ax.plot(
        [0, zero[0]],
        [0, zero[1]],
        "--",
        color="tab:gray",
        lw=3,
        label="horn at the servo's zero (horn_direction)",
    )
    ax.plot(*zero, "o", color="tab:gray")
    ax.annotate("servo zero", zero, xytext=(4, -10), textcoords="offset points", color="tab:gray", fontsize=8)
    tip = page(c)
    ax.plot(
        [0, tip[0]],
        [0, tip[1]],
        "-",
        color="tab:blue",
        lw=4,
        solid_capstyle="round",
        label=f"crank at theta = {math.degrees(theta[i]):.1f} deg",
    )
    rod = page(b)
    ax.plot(
        [tip[0], rod[0]],
        [tip[1], rod[1]],
        "-",
        color="tab:orange",
        lw=2,
        label="rod to the platform joint (projected)",
    )
    ax.plot(*rod, "o", color="tab:orange")
    # the servo's positive direction: right-handed about the shaft (into the page) is clockwise on the page
    start = math.atan2(zero[1], zero[0])
    turn = -sign * math.radians(50)
    arc = np.linspace(start, start + turn, 30)
    r = 0.7 * l1
    ax.plot(r * np.cos(arc), r * np.sin(arc), color="tab:green", lw=1.5)
    ax.annotate(
        "",
        xy=(r * math.cos(arc[-1]), r * math.sin(arc[-1])),
        xytext=(r * math.cos(arc[-3]), r * math.sin(arc[-3])),
        arrowprops=dict(arrowstyle="-|>", color="tab:green", lw=1.5),
    )
    ax.annotate(
        f"+ servo\n(servo_sign = {sign:+d})",
        (r * math.cos(arc[15]) * 1.3, r * math.sin(arc[15]) * 1.3),
        color="tab:green",
        fontsize=8,
        ha="center",
        va="center",
    )
    # u, w and theta (from w toward u)
    for vec, name in ((u, "u"), (w, "w")):
        end = page(a + 0.55 * l1 * vec)
        ax.annotate("", xy=end, xytext=(0, 0), arrowprops=dict(arrowstyle="->", color="k", lw=1))
        ax.annotate(f"{name}{leg}", end, xytext=(3, 5), textcoords="offset points", fontsize=10)
    w_angle = math.pi / 2
    th = np.linspace(w_angle, math.atan2(tip[1], tip[0]), 30)
    ax.plot(0.35 * l1 * np.cos(th), 0.35 * l1 * np.sin(th), color="tab:blue", lw=1)
    ax.annotate(
        "theta", (0.45 * l1 * math.cos(th[15]), 0.45 * l1 * math.sin(th[15])), color="tab:blue", fontsize=9
    )
    unit = platform.drives.unit
    ax.set_title(
        f"{platform.name}, leg {leg} in its crank plane\nservo reading {reading:.1f} {unit} "
        f"(theta = {math.degrees(theta[i]):.1f} deg, sigma = {platform.branches[i]:+.0f})",
        fontsize=10,
    )
    ax.set_aspect("equal")
    ax.set_xlabel("mm in the crank plane")
    ax.set_ylabel("mm along w (up)")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    ax.annotate(
        "to the platform joint",
        (
            (tip + rod) / 2
            if np.linalg.norm(rod - tip) < 1.5 * l1
            else tip + 1.2 * l1 * (rod - tip) / np.linalg.norm(rod - tip)
        ),
        color="tab:orange",
        fontsize=8,
        ha="left",
        va="center",
        xytext=(6, 0),
        textcoords="offset points",
    )
    ax.set_xlim(-1.9 * l1, 1.9 * l1)
    ax.set_ylim(-1.5 * l1, 1.9 * l1)
    return save(fig, out)


def main() -> None:
    use_file_backend()
    problem_file = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "problems" / "hobby_horns.toml"
    leg = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    out = Path(sys.argv[3]) if len(sys.argv) > 3 else ROOT / "docs" / "horn_leg.png"
    print(f"wrote {draw(problem_file, leg, out)}")


if __name__ == "__main__":
    main()
