"""Miswiring detection by ``calibrate`` on the hobby rig: 1000 random miswirings, correct rigs among them.

Each simulated rig (``problems/hobby_horns.toml``) has random zero errors of
+-3 deg, 24 random poses near home, and is measured the hobby way: z with a
ruler (0.2 mm noise) and roll, pitch with an IMU (0.1 deg noise). A
miswiring is drawn uniformly from the 111 candidates (a flipped servo, a
swapped pair, or one of each); 100 correctly wired rigs are mixed in.
Figures: the share of miswirings named exactly (target >= 99 %), the share of
correctly wired rigs called correct (target 100 %: no false alarms), and the
CPU time of one calibration (112 wirings compared) against one fit of the
described wiring alone. A rig that cannot reach its poses (its true drive
angles out of range, or no assembly) is drawn again, and counted.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from _bench import Row

from rss_plan import load_problem
from rss_plan.calibration import (
    MeasurementNoise,
    RigDoesNotAssemble,
    Wiring,
    calibrate,
    candidate_wirings,
    near_home_poses,
    pose_commands,
    simulate_measurements,
)

HOBBY = Path(__file__).resolve().parents[1] / "problems" / "hobby_horns.toml"
MEASURED = ("z", "roll", "pitch")


def _rig(platform, wiring, rng):
    """Measurements of one rig that reaches all its poses, and the number of redraws."""
    redraws = 0
    while True:
        commands = pose_commands(platform, near_home_poses(platform, 24, rng))
        truth = rng.uniform(-3, 3, 6)
        try:
            meas = simulate_measurements(
                platform,
                commands,
                MEASURED,
                wiring=wiring,
                offsets=np.radians(truth),
                rng=rng,
                noise=MeasurementNoise(sigma_mm=0.2, sigma_deg=0.1),
            )
            return meas, redraws
        except RigDoesNotAssemble:
            redraws += 1


def run(quick: bool = False) -> list[Row]:
    platform = load_problem(HOBBY).platform
    rng = np.random.default_rng(2024)
    faulty = candidate_wirings()[1:]
    n_miswired = 60 if quick else 1000
    n_correct = 15 if quick else 100
    plan = [faulty[k] for k in rng.integers(len(faulty), size=n_miswired)] + [Wiring()] * n_correct
    order = rng.permutation(len(plan))
    named = clean = redraws = 0
    cpu = []
    misses = []
    for k in order:
        wiring = plan[k]
        meas, again = _rig(platform, wiring, rng)
        redraws += again
        t0 = time.process_time()
        found = calibrate(platform, meas, sigma_mm=0.2, sigma_deg=0.1).wiring
        cpu.append(time.process_time() - t0)
        if wiring.faults:
            named += found == wiring
            if found != wiring:
                misses.append((wiring.describe(), found.describe()))
        else:
            clean += found == wiring
    meas, _ = _rig(platform, Wiring(), rng)
    t0 = time.process_time()
    for _ in range(5):
        calibrate(platform, meas, wirings=[Wiring()])
    single = (time.process_time() - t0) / 5
    for truth, found in misses[:5]:
        print(f"  missed: {truth} -> found {found}")
    print(
        f"  {n_miswired} miswirings, {n_correct} correct rigs, {redraws} rigs redrawn (could not reach "
        "their poses)"
    )
    return [
        Row(
            f"miswirings named exactly ({n_miswired} random, z/roll/pitch, 24 poses)",
            100 * named / n_miswired,
            99.0,
            "%",
            ">= 99 %",
            higher_is_better=True,
        ),
        Row(
            f"correct rigs called correct ({n_correct}, no false alarm)",
            100 * clean / n_correct,
            100.0,
            "%",
            "100 %",
            higher_is_better=True,
        ),
        Row(
            "calibration CPU time, 112 wirings, against the described wiring alone",
            float(np.median(cpu)),
            single,
            "s",
            "median; well under 1 s",
        ),
    ]
