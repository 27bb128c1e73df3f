"""Typed messages: one frozen dataclass per kind of byte.

A message validates its own payload on construction, so a message that exists
is always encodable (except :class:`Invalid`, which records a byte the
decoder refused and is never sent).
"""

from __future__ import annotations

from dataclasses import dataclass

from ._table import ALPHA_MAX_DEG, BETA_MAX_DEG, FORCE_MAX_PERCENT, StatusCode


def _whole(name: str, value: object, lo: int, hi: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{name} must be a whole number, got {value!r}")
    if not lo <= value <= hi:
        raise ValueError(f"{name} must be in {lo}..{hi}, got {value}")


@dataclass(frozen=True, slots=True)
class FingerAngle:
    """haptic_pc -> vr_pc: finger bend angle, whole degrees 0..180."""

    beta_deg: int

    def __post_init__(self) -> None:
        _whole("beta_deg", self.beta_deg, 0, BETA_MAX_DEG)


@dataclass(frozen=True, slots=True)
class PreContact:
    """vr_pc -> haptic_pc: distance from finger to surface, whole degrees 0..50.

    50 (``ALPHA_MAX_DEG``) means nothing is within range.
    """

    alpha_deg: int

    def __post_init__(self) -> None:
        _whole("alpha_deg", self.alpha_deg, 0, ALPHA_MAX_DEG)


@dataclass(frozen=True, slots=True)
class Force:
    """vr_pc -> haptic_pc: force to display, percent of F_max, 0..100.

    100 % means a rigid contact.
    """

    percent: int

    def __post_init__(self) -> None:
        _whole("percent", self.percent, 0, FORCE_MAX_PERCENT)


@dataclass(frozen=True, slots=True)
class Status:
    """A reserved code (hello, acknowledge, stop, DECAFF-B zone, mode)."""

    code: StatusCode

    def __post_init__(self) -> None:
        if not isinstance(self.code, StatusCode):
            raise ValueError(f"code must be a StatusCode, got {self.code!r}")


@dataclass(frozen=True, slots=True)
class Invalid:
    """A byte that is not valid in the direction it arrived from.

    The receiver counts it and ignores it; it never moves the actuator.
    """

    byte: int


Report = FingerAngle | Status | Invalid
Command = PreContact | Force | Status | Invalid
