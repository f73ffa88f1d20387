"""Dynamixel X series over Protocol 2.0, through ``dynamixel_sdk`` (the one module that imports it).

Control table (X series e-Manuals): Torque Enable 64 (1 byte), Profile Acceleration 108
and Profile Velocity 112 (4 bytes; units 214.577 rev/min^2 and 0.229 rev/min), Goal
Position 116 (4 bytes), Present Position 132 (4 bytes, signed). One Group Sync Write
of the six Goal Positions per frame; the present positions are read at the start.
With ``profile = true`` (default) the profile velocity and acceleration are set from
``[limits]`` (rounded up), so the servos themselves never move faster than the limits.
Goals are in position control mode (0 .. 4095, 4096 counts per turn): the ``[drives]``
unit is counts.
"""

from __future__ import annotations

import numpy as np

from ._bus import BusServo, profile_units

__all__ = ["DynamixelDevice"]

_COUNTS_PER_REV = 4096
_VELOCITY_UNIT = 0.229  # rev/min
_ACCELERATION_UNIT = 214.577  # rev/min^2


class DynamixelDevice(BusServo):
    """Dynamixel Protocol 2.0: ids are ``[device] channels``."""

    name = "Dynamixel"
    TORQUE_ENABLE = 64
    GOAL = 116
    GOAL_BYTES = 4
    PRESENT = 132
    PRESENT_BYTES = 4

    def _sdk(self):
        import dynamixel_sdk

        return dynamixel_sdk

    def _handler(self, sdk):
        return sdk.PacketHandler(2.0)

    def _goal_bytes(self, value: int) -> list[int]:
        return list(int(value).to_bytes(4, "little", signed=True))

    def _present(self, value: int) -> int:
        return value - (1 << 32) if value >= 1 << 31 else value

    def _setup(self) -> None:
        if not self.spec.option("profile", True) or self.limits is None:
            return
        velocity = profile_units(
            np.asarray(self.limits.velocity), self.drive_map, _COUNTS_PER_REV, _VELOCITY_UNIT, 1
        )
        acceleration = profile_units(
            np.asarray(self.limits.acceleration), self.drive_map, _COUNTS_PER_REV, _ACCELERATION_UNIT, 2
        )
        for ident, v, a in zip(self.spec.channels, velocity, acceleration):
            result, error = self.ph.write4ByteTxRx(self.port, ident, 108, a)
            self._check(result, error, "profile acceleration", ident)
            result, error = self.ph.write4ByteTxRx(self.port, ident, 112, v)
            self._check(result, error, "profile velocity", ident)
