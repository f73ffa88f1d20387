"""Write examples/drive.csv: a recorded-style 20 s drive at 100 Hz for ``rss-plan cue``.

Vehicle frame x forward, y left, z up; acceleration without gravity [m/s^2], rates [rad/s]:
rest, hard braking (2-4 s), a slalom at 15 m/s (6-12 s), a bump (13 s), a yaw pulse (15 s), rest.
Run ``python examples/drive_telemetry.py`` to make it again (the file is committed).
"""

from pathlib import Path

import numpy as np


def ramp(t, start, end, rise=0.2):
    """1 inside [start, end], raised-cosine edges of length ``rise`` [s]."""
    up = np.clip((t - start) / rise, 0, 1)
    down = np.clip((end - t) / rise, 0, 1)
    return 0.5 * (1 - np.cos(np.pi * np.minimum(up, down)))


def drive(rate_hz: float = 100.0, duration: float = 20.0):
    t = np.arange(int(duration * rate_hz) + 1) / rate_hz
    a = np.zeros((t.size, 3))
    w = np.zeros((t.size, 3))
    a[:, 0] = -7.0 * ramp(t, 2.0, 4.0)  # braking
    slalom = ramp(t, 6.0, 12.0, 0.5) * np.sin(2 * np.pi * 0.5 * (t - 6.0))
    a[:, 1] = 4.0 * slalom  # lateral, left positive
    w[:, 2] = 4.0 * slalom / 15.0  # yaw rate of the same turns at 15 m/s
    w[:, 0] = -0.05 * slalom  # body roll out of the turn
    bump = (t >= 13.0) & (t < 13.3)
    a[bump, 2] = 8.0 * np.sin(2 * np.pi * (t[bump] - 13.0) / 0.3)
    w[bump, 1] = -0.3 * np.sin(2 * np.pi * (t[bump] - 13.0) / 0.3)
    pulse = (t >= 15.0) & (t < 15.5)
    w[pulse, 2] += 0.8 * 0.5 * (1 - np.cos(2 * np.pi * (t[pulse] - 15.0) / 0.5))
    return t, a, w


def main() -> None:
    t, a, w = drive()
    path = Path(__file__).resolve().parent / "drive.csv"
    np.savetxt(
        path, np.column_stack([t, a, w]), delimiter=",", header="t,ax,ay,az,wx,wy,wz", comments="", fmt="%.6g"
    )
    print(f"wrote {path}: {t.size} samples at 100 Hz, {t[-1]:g} s")


if __name__ == "__main__":
    main()
