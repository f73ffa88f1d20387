"""Feetech STS / SCS bus servos, through ``scservo_sdk`` (feetech-servo-sdk; the one module importing it).

Memory table (STS3215 and kin): Torque Enable 40 (1 byte), Goal Position 42 (2 bytes),
Present Position 56 (2 bytes); 4096 counts per turn. STS words are little-endian, SCS
words big-endian (``model = "sts"`` or ``"scs"``, the SDK's protocol end 0 or 1). One
Group Sync Write of the six Goal Positions per frame; the present positions are read at
the start. The ``[drives]`` unit is counts.
"""

from __future__ import annotations

from ._bus import BusServo

__all__ = ["FeetechDevice"]


class FeetechDevice(BusServo):
    """Feetech STS/SCS: ids are ``[device] channels``."""

    name = "Feetech"
    TORQUE_ENABLE = 40
    GOAL = 42
    GOAL_BYTES = 2
    PRESENT = 56
    PRESENT_BYTES = 2

    def _sdk(self):
        import scservo_sdk

        return scservo_sdk

    def _handler(self, sdk):
        return sdk.PacketHandler(1 if self.spec.option("model", "sts") == "scs" else 0)

    def _goal_bytes(self, value: int) -> list[int]:
        order = "big" if self.spec.option("model", "sts") == "scs" else "little"
        return list(int(value).to_bytes(2, order))
