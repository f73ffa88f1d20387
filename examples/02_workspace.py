"""The operating area zone of the paper's platform (section III.B, Figs. 4-6).

Classifies the paper's 43.7-million-point grid exactly as the per-point IK
would, prints the zone's size and bounds, which leg and condition ends it at
its top and bottom, checks a few grid points against ``ik``, shows how the
zone shrinks when the platform is tilted, and writes the figures.
"""

import sys
from pathlib import Path

import numpy as np

from rss_plan import ik
from rss_plan.analysis.workspace import Binding, operating_zone
from rss_plan.plots.workspace import workspace_figures
from rss_plan.problem import load_problem, operating_zone_from_problem

PROBLEM = Path(__file__).resolve().parent.parent / "problems" / "paper_workspace.toml"


def main(out_dir: str | Path = "workspace_figures") -> None:
    problem = load_problem(PROBLEM)
    zone = operating_zone_from_problem(problem)
    nx, ny, nz = zone.shape
    print(
        f"grid {nx} x {ny} x {nz} = {zone.total_points:,} points, step {zone.step} mm, computed in"
        f" {zone.seconds:.2f} s"
    )
    print(
        f"feasible: {zone.count:,} points = {100 * zone.fraction:.2f} % of the grid, volume"
        f" {zone.volume / 1e3:,.1f} cm^3"
    )
    print(
        f"top of the zone: z_max = {np.nanmax(zone.z_max):.6f} mm (refined), {np.nanmax(zone.z_max_grid):.1f}"
        " mm on the grid"
    )

    # the top and the bottom of the zone above the centre of the base
    i, j = nx // 2, ny // 2
    top, bottom = Binding(int(zone.upper_binding[i, j])), Binding(int(zone.lower_binding[i, j]))
    print(
        f"above (x, y) = ({zone.x[i]:g}, {zone.y[j]:g}) mm: z from {zone.z_min[i, j]:.6f} mm "
        f"({bottom.reason}) to {zone.z_max[i, j]:.6f} mm (leg {zone.upper_leg[i, j]}: {top.reason})"
    )
    for name, counts in zone.binding_counts().items():
        total = sum(counts.values())
        shares = ", ".join(f"{Binding[k.upper()].reason} {100 * v / total:.1f} %" for k, v in counts.items())
        print(f"  {name} bound set by: {shares}")

    # a few grid points, the per-point IK agrees
    rng = np.random.default_rng(2)
    idx = rng.integers(0, (nx, ny, nz), size=(2000, 3))
    points = np.stack([zone.x[idx[:, 0]], zone.y[idx[:, 1]], zone.z[idx[:, 2]]], axis=-1)
    agree = np.array_equal(ik(problem.platform, points).feasible, zone.mask[idx[:, 0], idx[:, 1], idx[:, 2]])
    print(f"2000 random grid points: mask agrees with ik point for point: {agree}")

    # the same grid with the platform tilted by 5 degrees of roll
    tilted = operating_zone(problem.platform, step=1.0, orientation=np.radians([5.0, 0.0, 0.0]))
    print(
        f"tilted 5 deg in roll (step 1 mm): {100 * tilted.fraction:.2f} % of the grid, volume"
        f" {tilted.volume / 1e3:,.1f} cm^3"
    )

    for path in workspace_figures(zone, out_dir):
        print(f"wrote {path}")


if __name__ == "__main__":
    main(*sys.argv[1:])
