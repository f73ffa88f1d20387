"""Drive command maps: both directions, ranges refused, presets, problem tables."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rss_plan import Platform
from rss_plan.platform.drive_map import CommandRangeError, DriveMap
from rss_plan.problem.stream import drive_map_from_table

SIGNS = np.array([1, -1, 1, -1, 1, -1], dtype=float)


@pytest.mark.parametrize(
    "dm",
    [
        DriveMap.degrees(sign=SIGNS, offset_deg=[0, 5, -5, 0, 10, 0]),
        DriveMap.servo_us(sign=SIGNS),
        DriveMap(scale=[100, 200, 300, 400, 500, 600], offset=7.5, sign=SIGNS, unit="mm"),
    ],
    ids=["degrees", "servo", "custom"],
)
def test_round_trip_both_ways(dm):
    rng = np.random.default_rng(0)
    theta = rng.uniform(-math.pi / 2, math.pi / 2, (200, 6))
    command = dm.to_command(theta)
    assert command.shape == (200, 6)
    assert np.allclose(dm.to_theta(command), theta, atol=1e-12)
    # the map is affine with the given sign: command(theta) - command(0) flips with sign
    zero = dm.to_command(np.zeros(6))
    assert np.allclose(zero, dm.offset)
    assert np.all(np.sign(dm.to_command(np.full(6, 0.1)) - zero) == dm.sign)


def test_degrees_and_servo_values():
    assert np.allclose(
        DriveMap.degrees().to_command(np.radians([10, -20, 30, 0, 45, 90])), [10, -20, 30, 0, 45, 90]
    )
    servo = DriveMap.servo_us()
    assert np.allclose(
        servo.to_command(np.radians([0, 90, -90, 45, -45, 9])), [1500, 2000, 1000, 1750, 1250, 1550]
    )
    assert np.allclose(np.degrees(servo.drive_limits()), [[-90, 90]] * 6)
    with pytest.warns(DeprecationWarning, match=r"use DriveMap.drive_limits\(\)"):
        assert np.array_equal(servo.theta_range(), servo.drive_limits())


def test_encoder_rounds_to_whole_counts_within_half_a_count():
    dm = DriveMap.encoder(4096, offset_counts=2048, sign=-1)
    rng = np.random.default_rng(1)
    theta = rng.uniform(-1.5, 1.5, (500, 6))
    counts = dm.to_command(theta)
    assert np.array_equal(counts, np.round(counts))
    assert np.abs(dm.to_theta(counts) - theta).max() <= 0.5 * 2 * math.pi / 4096 + 1e-15
    assert dm.to_command(np.zeros(6)).tolist() == [2048.0] * 6
    assert dm.to_command(np.full(6, math.pi / 2)).tolist() == [1024.0] * 6  # sign -1


def test_out_of_range_is_refused_both_ways():
    servo = DriveMap.servo_us()
    with pytest.raises(
        CommandRangeError,
        match=r"drive 3: theta = 1.6 rad gives 2009.3 us, outside the valid range \[1000, 2000\] us",
    ):
        servo.to_command([0, 0, 1.6, 0, 0, 0])
    with pytest.raises(
        CommandRangeError, match=r"drive 2: command 999 us is outside the valid range \[1000, 2000\] us"
    ):
        servo.to_theta([1500, 999, 1500, 1500, 1500, 1500])
    with pytest.raises(CommandRangeError, match="drive 6: theta = nan rad is not finite"):
        servo.to_command([0, 0, 0, 0, 0, math.nan])
    with pytest.raises(CommandRangeError, match="drive 1: command = inf us is not finite"):
        servo.to_theta([math.inf, 1500, 1500, 1500, 1500, 1500])
    # the ends are valid
    assert servo.to_theta([1000, 2000, 1000, 2000, 1500, 1500])[1] == pytest.approx(math.pi / 2)
    # a batch: the error names the drive of the first bad value
    theta = np.zeros((3, 6))
    theta[2, 4] = -2.0
    with pytest.raises(CommandRangeError, match="drive 5"):
        servo.to_command(theta)


def test_check_covers_the_drive_range():
    platform = Platform.paper()
    DriveMap.servo_us(sign=SIGNS).check_covers(platform.drive_limits)
    with pytest.raises(
        CommandRangeError,
        match=r"drive 1: drive range \[-1.5708, 1.5708\] rad needs commands \[1000, 2000\] us",
    ):
        DriveMap.servo_us(lower_us=1100).check_covers(platform.drive_limits)
    DriveMap.servo_us(lower_us=1100).check_covers(platform.with_drive_limits((-1.0, 1.0)).drive_limits)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"scale": 0.0}, "scale of drive 1 must be a positive"),
        ({"scale": [1, 1, 1, 1, 1, -1]}, "scale of drive 6"),
        ({"scale": 1.0, "sign": [1, 1, 0, 1, 1, 1]}, r"sign of drive 3 must be \+1 or -1"),
        ({"scale": 1.0, "offset": math.nan}, "offset of drive 1 must be finite"),
        ({"scale": 1.0, "lower": 5.0, "upper": 1.0}, "lower <= upper"),
        ({"scale": [1, 2]}, "expected one number or 6"),
        ({"scale": 1.0, "unit": ""}, "unit must be a non-empty string"),
    ],
)
def test_invalid_maps(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DriveMap(**kwargs)


def test_wrong_shapes():
    with pytest.raises(ValueError, match=r"shape \(..., 6\)"):
        DriveMap.degrees().to_command([0.0, 1.0])
    with pytest.raises(ValueError, match="as numbers"):
        DriveMap.degrees().to_theta(["a"] * 6)


def test_from_table():
    table = {
        "unit": "counts",
        "scale": 1000.0,
        "offset": [1, 2, 3, 4, 5, 6],
        "range": [[-2000, 2000]] * 6,
        "integer": True,
    }
    dm = drive_map_from_table(table)
    assert dm.unit == "counts" and dm.integer and dm.offset.tolist() == [1, 2, 3, 4, 5, 6]
    assert dm.to_command(np.full(6, 0.0012)).tolist() == [2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
    servo = drive_map_from_table({"preset": "servo_us", "sign": SIGNS.tolist(), "range": [900, 2100]})
    assert servo.lower.tolist() == [900.0] * 6
    assert np.allclose(servo.to_command(np.full(6, math.pi / 2)), 1500 + 500 * SIGNS)
    deg = drive_map_from_table({"preset": "degrees"})
    assert deg.to_command(np.full(6, math.pi)).tolist() == pytest.approx([180.0] * 6)


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ({"scale": 1.0, "colour": 1}, "unknown key 'colour'"),
        ({"offset": 3.0}, "scale .* is required"),
        ({"preset": "stepper"}, "unknown preset 'stepper'"),
        ({"scale": "big"}, "scale must be one number or a list of six"),
        ({"scale": 1.0, "range": [1, 2, 3]}, "range must be"),
        ({"scale": 1.0, "integer": "yes"}, "integer must be true or false"),
        ({"scale": 1.0, "sign": [1, 1, 1, 1, 1, 2]}, r"sign of drive 6 must be \+1 or -1"),
    ],
)
def test_from_table_errors(table, match):
    with pytest.raises(ValueError, match=match):
        drive_map_from_table(table)


def test_command_range_error_is_part_of_the_exception_tree():
    from rss_plan import errors

    assert CommandRangeError is errors.CommandRangeError
    assert issubclass(CommandRangeError, errors.RSSPlanError) and issubclass(CommandRangeError, ValueError)
