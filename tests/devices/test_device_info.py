"""``rss-plan info`` prints the device of a problem file and one wire step of it."""

from __future__ import annotations

import json

from rss_plan.cli import main

RIG = """[platform]
preset = "paper"

[drives]
preset = "servo_us"
sign = [1, -1, 1, -1, 1, -1]

[device]
kind = "{kind}"
port = "/dev/ttyACM0"
"""


def test_info_prints_the_quantisation(tmp_path, capsys):
    path = tmp_path / "rig.toml"
    path.write_text(RIG.format(kind="maestro"))
    main(["info", str(path)])
    out = capsys.readouterr().out
    assert "device: maestro on /dev/ttyACM0, channels [0, 1, 2, 3, 4, 5] (legs 1..6), 50 frames/s" in out
    assert "one step = 0.25 us" in out and "0.045, 0.045" in out  # 0.25 us at 1000/pi us per rad
    main(["info", str(path), "--json"])
    device = json.loads(capsys.readouterr().out)["device"]
    assert device["step_drive"] == [0.25] * 6


def test_info_names_a_device_that_does_not_fit(tmp_path, capsys):
    path = tmp_path / "rig.toml"
    path.write_text(RIG.format(kind="dynamixel"))
    assert main(["info", str(path)]) == 2
    assert "a dynamixel device takes commands in counts" in capsys.readouterr().err
