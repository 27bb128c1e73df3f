"""The local impedance coding's announcements: a surface's K and B in a few reserved codes.

Rules of this module: pure arithmetic and one small state machine; no clock,
no port. The source's codings are untouched: only a controller that
announces ``CODING_LOCAL`` in the handshake gets these codes, and they are
announcements (no reply, no FIFO slot), sent by the display right after the
reply of an exchange, as the surface class is.

The display announces each surface's stiffness and damping as a mark
(``STIFFNESS`` or ``DAMPING``) and three octal digits (``IMPEDANCE_DIGIT_d``),
the level ``n = 64 d1 + 8 d2 + d3`` (0..511). Level 0 is exactly 0; level
``n >= 1`` is ``base * 10 ** ((n - 1) / 100)`` on a log grid of 100 steps a
decade (2.3 % apart, so any value in range is carried within 1.2 %):

======== ============== =============================
quantity base           range
======== ============== =============================
K        1 N/m          1 .. 1.29e5 N/m
B        0.01 N·s/m     0.01 .. 1288 N·s/m
======== ============== =============================

Both sides use the *coded* value (:func:`impedance_value` of the level), so
they agree exactly on what is rendered. A value above the grid is carried as
the top level (the stability guard then renders it as a stop); one below half
a step above 0 as 0. Eight bytes for a surface (8.3 ms at 9600 baud), sent
only with a class announcement: when the surface changes and once a second.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ._table import IMPEDANCE_DIGITS, StatusCode

__all__ = [
    "IMPEDANCE_BASE",
    "IMPEDANCE_LEVELS",
    "ImpedanceAnnounced",
    "ImpedanceAssembler",
    "impedance_codes",
    "impedance_level",
    "impedance_value",
    "is_impedance_code",
]

#: Levels one announcement carries (three octal digits).
IMPEDANCE_LEVELS = 512
#: Grid steps per decade.
_STEPS_PER_DECADE = 100
#: The grid's first nonzero value per quantity (SI: N/m, N·s/m).
IMPEDANCE_BASE = {"stiffness": 1.0, "damping": 0.01}
_MARKS = {"stiffness": StatusCode.STIFFNESS, "damping": StatusCode.DAMPING}
_MARK_NAMES = {code: name for name, code in _MARKS.items()}
_DIGIT_OF = {int(c): d for d, c in enumerate(IMPEDANCE_DIGITS)}


def _quantity(quantity: str) -> float:
    try:
        return IMPEDANCE_BASE[quantity]
    except KeyError:
        raise ValueError(f"quantity must be stiffness or damping, got {quantity!r}") from None


def impedance_level(value: float, quantity: str) -> int:
    """The level (0..511) that carries ``value`` (N/m or N·s/m, finite, >= 0)."""
    base = _quantity(quantity)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"the {quantity} must be a number, got {value!r}")
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"the {quantity} must be finite and >= 0, got {value!r}")
    if value < base * 10.0 ** (-0.5 / _STEPS_PER_DECADE):
        return 0
    n = 1 + math.floor(_STEPS_PER_DECADE * math.log10(value / base) + 0.5)
    return max(1, min(IMPEDANCE_LEVELS - 1, n))


def impedance_value(level: int, quantity: str) -> float:
    """The value level ``level`` (0..511) stands for, N/m or N·s/m."""
    base = _quantity(quantity)
    if isinstance(level, bool) or not isinstance(level, int) or not 0 <= level < IMPEDANCE_LEVELS:
        raise ValueError(f"an impedance level is a whole number 0..511, got {level!r}")
    if level == 0:
        return 0.0
    return base * 10.0 ** ((level - 1) / _STEPS_PER_DECADE)


def impedance_codes(stiffness_n_per_m: float, damping_n_s_per_m: float) -> bytes:
    """The eight bytes announcing a surface's K (N/m) and B (N·s/m): K first, then B."""
    out = bytearray()
    for quantity, value in (("stiffness", stiffness_n_per_m), ("damping", damping_n_s_per_m)):
        n = impedance_level(value, quantity)
        out.append(int(_MARKS[quantity]))
        out += bytes(int(IMPEDANCE_DIGITS[d]) for d in (n // 64, (n // 8) % 8, n % 8))
    return bytes(out)


@dataclass(frozen=True, slots=True)
class ImpedanceAnnounced:
    """A complete announcement: the surface's coded K (N/m) and B (N·s/m)."""

    stiffness_n_per_m: float
    damping_n_s_per_m: float


class ImpedanceAssembler:
    """haptic_pc's side: announcement codes in, :class:`ImpedanceAnnounced` out.

    A mark starts a quantity; its three digits complete it. A digit with no
    mark before it, or a mark cut short by another mark, is dropped and
    counted in :attr:`dropped` (a lost byte heals at the next announcement,
    at most a second later). Once K and B are both known, every completed
    quantity yields the pair (the newest of each).
    """

    def __init__(self) -> None:
        self._quantity: str | None = None
        self._digits: list[int] = []
        self.stiffness_n_per_m: float | None = None
        self.damping_n_s_per_m: float | None = None
        #: codes dropped (a digit without its mark, a mark cut short)
        self.dropped = 0

    def reset(self) -> None:
        """Forget a quantity half received (a STOP or a new session); K and B are kept."""
        if self._quantity is not None:
            self.dropped += 1 + len(self._digits)
        self._quantity, self._digits = None, []

    def feed(self, code: int) -> ImpedanceAnnounced | None:
        """Take one code (an int or :class:`StatusCode`); the pair when a quantity completes.

        Codes that are not the local coding's are not this object's: ``ValueError``.
        """
        code = int(code)
        if code in _DIGIT_OF:
            if self._quantity is None:
                self.dropped += 1
                return None
            self._digits.append(_DIGIT_OF[code])
            if len(self._digits) < 3:
                return None
            d1, d2, d3 = self._digits
            value = impedance_value(64 * d1 + 8 * d2 + d3, self._quantity)
            if self._quantity == "stiffness":
                self.stiffness_n_per_m = value
            else:
                self.damping_n_s_per_m = value
            self._quantity, self._digits = None, []
            if self.stiffness_n_per_m is None or self.damping_n_s_per_m is None:
                return None
            return ImpedanceAnnounced(self.stiffness_n_per_m, self.damping_n_s_per_m)
        try:
            name = _MARK_NAMES[StatusCode(code)]
        except (ValueError, KeyError):
            raise ValueError(f"byte {code} is not a local-coding announcement") from None
        self.reset()
        self._quantity = name
        return None


def is_impedance_code(code: int) -> bool:
    """Whether ``code`` belongs to the local coding's K / B announcements."""
    code = int(code)
    return code in _DIGIT_OF or code in (int(StatusCode.STIFFNESS), int(StatusCode.DAMPING))
