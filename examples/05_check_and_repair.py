"""Check a task path along its whole length, repair it, and plan the repaired path.

A helix that rises from z = 235 to 285 mm at 30 mm radius leaves the operating
area zone near z = 278 mm. The check finds where (s range, leg, condition);
the repair (a CasADi NLP solved by IPOPT) moves z only, to the nearest
feasible path; the repaired waypoints pass the check of the path through
them, are written as a waypoint CSV (with the drive angles) into the current
folder, and that file plans with toppra like any other waypoint path.
"""

from pathlib import Path

import numpy as np

from rss_plan import (
    HelixPath,
    MotionLimits,
    Platform,
    RepairSpec,
    WaypointPath,
    check_path,
    plan_trajectory,
    repair_path,
)
from rss_plan.io import write_repair_csv
from rss_plan.kinematics.singularity import SingularityGuard


def main() -> None:
    platform = Platform.paper()
    helix = HelixPath(radius=30.0, omega=0.4, pitch=2.5, z0=235.0, s_start=0.0, s_end=20.0)

    check = check_path(platform, helix, resolution=1e-3)
    print(f"task: {check.message}")
    for v in check.violations:
        print(f"  {v.describe()}")

    # keep the crank-rod margin that plan_trajectory's default singularity guard asks (0.1 deg)
    spec = RepairSpec(
        free=("z",),
        fixed_endpoints=False,
        samples=120,
        singularity_margin=SingularityGuard().min_crank_rod_margin,
    )
    result = repair_path(platform, helix, spec)
    print(
        f"repair: {result.message}; IPOPT {result.solver_status}, {result.iterations} iterations,"
        f" {result.seconds:.2f} s"
    )
    moved = result.deviation_mm > 0
    print(
        f"  {moved.sum()} of {len(moved)} samples moved (only z), largest {result.max_deviation_mm:.3f} mm, "
        f"mean {result.mean_deviation_mm:.3f} mm"
    )
    print(
        f"  check of the path through the repaired samples: {result.check.message}, "
        f"smallest closure margin {result.check.closure.value:.2g} mm"
    )

    out = write_repair_csv(Path("helix_repaired.csv"), result)
    limits = MotionLimits(velocity=2.0, acceleration=20.0, jerk=400.0)
    planned = plan_trajectory(platform, WaypointPath(result.positions, result.orientation), limits)
    print(
        f"wrote {out}; planned with toppra: {planned.duration:.3f} s, largest |omega| / limit"
        f" {planned.max_velocity_ratio:.3f}, highest z {np.max(planned.position[:, 2]):.2f} mm"
    )


if __name__ == "__main__":
    main()
