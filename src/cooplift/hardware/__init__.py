"""The aerial manipulator's low-level controller (thesis Ch. 7): protocol, host client,
pure-Python reference device and the emulated firmware.

The serial protocol is docs/hardware-protocol.md; the firmware firmware/arm_servo.
"""

from .client import ArmClient, ArmState
from .errors import (ArmCommandError, ArmConnectionError, ArmError, ArmProtocolError,
                     ArmTimeout)
from .protocol import PROTOCOL_VERSION, ErrorCode, Event, Reply
from .reference import ReferenceArm

__all__ = [
    "ArmClient", "ArmState", "ArmError", "ArmConnectionError", "ArmTimeout",
    "ArmProtocolError", "ArmCommandError", "PROTOCOL_VERSION", "ErrorCode", "Event",
    "Reply", "ReferenceArm", "EmulatedArm",
]


def __getattr__(name):
    # The emulator is imported on demand: most users of the client never need it.
    if name == "EmulatedArm":
        from .emulator import EmulatedArm
        return EmulatedArm
    raise AttributeError(name)
