"""Typed errors of the arm's serial link; every one is an :class:`ArmError`."""

from __future__ import annotations


class ArmError(Exception):
    """Base class of every error raised while talking to the arm's controller."""


class ArmConnectionError(ArmError):
    """The serial port could not be opened, or failed while in use."""


class ArmTimeout(ArmError):
    """The device did not answer in time, after every retry."""


class ArmProtocolError(ArmError):
    """The device said something the protocol does not allow (or a reply went missing)."""


class ArmCommandError(ArmError):
    """The device rejected a command with ``ERR <code> <NAME>``.

    ``code`` is the protocol's :class:`~cooplift.hardware.protocol.ErrorCode`; ``reply``
    the parsed reply line.
    """

    def __init__(self, command: str, reply):
        self.command = command
        self.reply = reply
        self.code = reply.error
        super().__init__(f"device rejected {command!r}: ERR {int(reply.error)} {reply.error.name}")
