"""Servos stated as builders state them: servo_positive, per-servo offsets, a command clamp, full turns."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest

from rss_plan import ik, load_problem
from rss_plan.errors import GeometryError, ProblemFileError
from rss_plan.rigs.horns import servo_signs_from_lift

from _repo import PROBLEMS_DIR

PROBLEMS = PROBLEMS_DIR
HOBBY = (PROBLEMS / "hobby_horns.toml").read_text()
BASE = load_problem(PROBLEMS / "hobby_horns.toml").platform


def _load(tmp_path, text):
    path = tmp_path / "p.toml"
    path.write_text(text)
    return load_problem(path).platform


def test_servo_positive_derives_the_right_hand_sign(tmp_path):
    # hobby_horns: servo_sign = 1 everywhere; a larger reading lowers the horns of legs 1, 3, 5, lifts 2, 4, 6
    text = HOBBY.replace("servo_sign = 1 ", "# sign from servo_positive\n")
    legs = text.split("\n[[platform.legs]]")
    word = ["down", "up"] * 3
    text = legs[0] + "".join(
        f'[[platform.legs]]\nservo_positive = "{w}"' + leg for w, leg in zip(word, legs[1:])
    )
    p = _load(tmp_path, text)
    pose = BASE.home_pose[:3] + [3.0, -2.0, 1.5]
    np.testing.assert_allclose(
        p.drives.to_command(ik(p, pose).theta), BASE.drives.to_command(ik(BASE, pose).theta), atol=1e-9
    )
    # the shaft may be typed either way along its line
    flipped = _load(
        tmp_path, text.replace("shaft_axis = [1.0, 0.0, 0.0]", "shaft_axis = [-1.0, 0.0, 0.0]", 1)
    )
    np.testing.assert_allclose(
        flipped.drives.to_command(ik(flipped, pose).theta),
        BASE.drives.to_command(ik(BASE, pose).theta),
        atol=1e-9,
    )
    signs = servo_signs_from_lift(np.tile([1.0, 0.0, 0.0], (6, 1)), [0.0, -1.0, 0.0], word)
    assert signs.tolist() == [1.0, -1.0, 1.0, -1.0, 1.0, -1.0]


def test_servo_positive_refusals(tmp_path):
    with pytest.raises(ProblemFileError, match="give servo_sign or servo_positive, not both"):
        _load(tmp_path, HOBBY.replace("servo_sign = 1 ", 'servo_sign = 1\nservo_positive = "up" '))
    with pytest.raises(ProblemFileError, match=r"servo_positive: must be one of \['up', 'down'\]"):
        _load(tmp_path, HOBBY.replace("servo_sign = 1 ", 'servo_positive = "left" '))
    with pytest.raises(GeometryError, match="horn tip moves level"):
        servo_signs_from_lift([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], "up")


def test_drives_offset_per_servo_and_a_pulse_clamp(tmp_path):
    offsets = [1500, 1512, 1490, 1503, 1497, 1508]
    text = HOBBY.replace("servo_range_deg = [-90, 90]    # every servo: its reading range, centre 0\n", "")
    text = text.replace('unit = "us"', f'unit = "us"\noffset = {offsets}\nrange = [800, 2200]')
    p = _load(tmp_path, text)
    np.testing.assert_allclose(p.drives.lower, 800.0, atol=1e-9)
    np.testing.assert_allclose(p.drives.upper, 2200.0, atol=1e-9)
    scale = 1000.0 / math.pi
    readings = np.array([[(800 - o) / scale, (2200 - o) / scale] for o in offsets])
    width = np.diff(p.drive_limits, axis=1)[:, 0]
    np.testing.assert_allclose(width, readings[:, 1] - readings[:, 0], atol=1e-12)
    # every angle of the drive range converts within the clamp, and the servo zero reads its own offset
    lo, hi = p.drive_limits[:, 0], p.drive_limits[:, 1]
    commands = p.drives.to_command(lo + np.linspace(0, 1, 50)[:, None] * (hi - lo))
    assert (commands >= 800 - 1e-9).all() and (commands <= 2200 + 1e-9).all()
    np.testing.assert_allclose(p.drives.to_command(p.drives.zero_theta), offsets, atol=1e-9)
    with pytest.raises(
        ProblemFileError, match=r"servo_range: given \(\[platform\]\) and \[drives\] range too"
    ):
        _load(tmp_path, HOBBY.replace('unit = "us"', 'unit = "us"\nrange = [800, 2200]'))


def test_a_full_turn_range_warns_which_assembly(tmp_path, caplog):
    home = 'name = "full"\nhome = [0, -0.00025, 146.2895, 0, 0, 0]'
    text = HOBBY.replace("servo_range_deg = [-90, 90]", "servo_range_deg = [-180, 180]")
    with caplog.at_level(logging.WARNING, logger="rss_plan.rigs.horns"):
        p = _load(tmp_path, text.replace('name = "hobby-horns"', home))
    assert p.branches.tolist() == BASE.branches.tolist()
    msg = [r.getMessage() for r in caplog.records if "full turn" in r.getMessage()]
    assert len(msg) == 6 and "chose the one with the servo at" in msg[0] and "narrow servo_range" in msg[0]
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="rss_plan.rigs.horns"):
        _load(tmp_path, HOBBY.replace('name = "hobby-horns"', home))
    assert not [r for r in caplog.records if "full turn" in r.getMessage()]
