"""The joint code: a mechanism's joints on the framed exchange, two slots a joint.

Rules of this module: pure data and arithmetic, no I/O, no clock. SI inside
(m for a prismatic joint, rad for a revolute one); the steps below are
stated in mm and deg because that is how a reader checks them.

A mechanism (haptic_pc's ``OFFER_MECHANISM_*``, accepted with
``MECHANISM_ACCEPTED``) has J joints; every exchange frame then has 2 J slots,
joint j in slots 2j and 2j+1 (the frames themselves are
:mod:`protocol._frames`, unchanged). Each slot holds one byte of the finger's
code, so nothing on the wire is new but the handshake:

* **report** (haptic_pc -> vr_pc): the joint's position as two base-181
  digits, each a beta byte 0..180: ``p = 181 high + low`` (0..32760), and
  ``q = (p - 16380) step``. The step is 0.01 mm for a prismatic joint
  (+-163.8 mm) and 0.01 deg for a revolute one (+-163.8 deg): the display
  knows the pose to 10 um at the tip, far finer than any reply needs.
  A position beyond the range is sent as the nearest end (and
  :func:`JointCode.in_range` says so: the device's safety acts on it).
* **reply** (vr_pc -> haptic_pc): slot 2j is the joint's *upper* stop (A:
  resists motion toward higher q), slot 2j+1 its *lower* stop (B):

  * ``PreContact(c)``, 0..50: the free distance to the nearest surface in
    that direction, ``c`` gap steps (0.5 mm prismatic, 0.2 deg revolute,
    rounded to the nearest step); 50 means 50 steps or more (nothing in
    range);
  * ``ZONE_EMPTY`` / ``ZONE_OCCUPIED`` (DECAFF-B): the bounding zone in that
    direction;
  * ``Force(p)``, 0..100 %: contact; ``p`` % of the joint's motor limit,
    pushing against motion in that direction (the upper stop's force pushes
    toward lower q). A rigid surface is 100 %.

What accuracy costs here: the gap step is the resolution of the stop
DECAFF-A places (half a step at worst, rounded), against 50 steps of reach;
0.5 mm / 25 mm for a prismatic joint, 0.2 deg (0.28 mm at an 80 mm lever) /
10 deg for a revolute one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ._table import ALPHA_MAX_DEG, BETA_MAX_DEG, MAX_SLOTS, MECHANISM_CODES

__all__ = [
    "DIGIT_BASE",
    "MECHANISM_JOINTS",
    "JointCode",
    "decode_positions",
    "encode_positions",
    "joint_codes",
    "mechanism_slots",
]

#: Each position digit is a beta byte 0..180: base 181.
DIGIT_BASE = BETA_MAX_DEG + 1
#: Largest position code (two digits) and the code of q = 0.
_P_MAX = DIGIT_BASE * DIGIT_BASE - 1  # 32760
_P_ZERO = _P_MAX // 2  # 16380
#: Gap codes: 0..GAP_MAX steps, GAP_MAX = "that far or farther".
GAP_MAX = ALPHA_MAX_DEG

#: Each mechanism's joints: (name, unit) base to tip; unit "m" or "rad".
MECHANISM_JOINTS: dict[str, tuple[tuple[str, str], ...]] = {
    "prismatic": (("x", "m"),),
    "revolute": (("theta", "rad"),),
    "3p": (("x", "m"), ("y", "m"), ("z", "m")),
    "rrr": (("beta1", "rad"), ("beta2", "rad"), ("beta3", "rad")),
}
assert set(MECHANISM_JOINTS) == set(MECHANISM_CODES)


@dataclass(frozen=True, slots=True)
class JointCode:
    """One joint's code: its unit (``"m"`` or ``"rad"``), position step and gap step (SI)."""

    name: str
    unit: str
    position_step: float
    gap_step: float

    @property
    def position_limit(self) -> float:
        """The largest |q| the report carries (SI)."""
        return _P_ZERO * self.position_step

    def in_range(self, q: float) -> bool:
        """True when ``q`` is finite and within the report's range."""
        return math.isfinite(q) and abs(q) <= self.position_limit

    def position_code(self, q: float) -> int:
        """``q`` (SI) as the position code 0..32760 (nearest step; beyond the range, its end)."""
        if not math.isfinite(q):
            raise ValueError(f"joint {self.name}: position must be finite, got {q!r}")
        p = round(q / self.position_step) + _P_ZERO
        return min(max(p, 0), _P_MAX)

    def digits(self, q: float) -> tuple[int, int]:
        """``q`` (SI) as its two report bytes (high, low), each 0..180."""
        return divmod(self.position_code(q), DIGIT_BASE)

    def position(self, high: int, low: int) -> float:
        """The position (SI) two report bytes carry."""
        for which, d in (("high", high), ("low", low)):
            if isinstance(d, bool) or not isinstance(d, int) or not 0 <= d < DIGIT_BASE:
                raise ValueError(
                    f"joint {self.name}: the {which} digit must be 0..{DIGIT_BASE - 1}, got {d!r}"
                )
        return (DIGIT_BASE * high + low - _P_ZERO) * self.position_step

    def gap_code(self, distance: float) -> int:
        """A free distance (SI, >= 0; inf: nothing) as the reply's 0..50 (nearest step)."""
        if math.isnan(distance):
            raise ValueError(f"joint {self.name}: the gap must be a number, got nan")
        if distance <= 0.0:
            return 0
        steps = distance / self.gap_step
        return GAP_MAX if steps >= GAP_MAX - 0.5 else int(round(steps))

    def gap(self, code: int) -> float:
        """The free distance (SI) a reply's 0..50 carries (50: inf, nothing in range)."""
        if isinstance(code, bool) or not isinstance(code, int) or not 0 <= code <= GAP_MAX:
            raise ValueError(f"joint {self.name}: a gap code is 0..{GAP_MAX}, got {code!r}")
        return math.inf if code == GAP_MAX else code * self.gap_step

    def show(self, value: float) -> str:
        """``value`` (SI) for a person: mm or deg."""
        if self.unit == "m":
            return f"{value * 1e3:.2f} mm"
        return f"{math.degrees(value):.2f} deg"


_STEPS = {
    "m": (1e-5, 5e-4),  # 0.01 mm position, 0.5 mm gap
    "rad": (math.radians(0.01), math.radians(0.2)),  # 0.01 deg position, 0.2 deg gap
}


def joint_codes(mechanism: str) -> tuple[JointCode, ...]:
    """The joint codes of ``mechanism`` (prismatic, revolute, 3p or rrr), base to tip."""
    try:
        joints = MECHANISM_JOINTS[mechanism]
    except KeyError:
        raise ValueError(
            f"mechanism must be one of {', '.join(MECHANISM_JOINTS)}, got {mechanism!r}"
        ) from None
    return tuple(JointCode(name, unit, *_STEPS[unit]) for name, unit in joints)


def mechanism_slots(mechanism: str) -> int:
    """Slots of every frame ``mechanism`` exchanges: two a joint."""
    n = 2 * len(joint_codes(mechanism))
    assert n <= MAX_SLOTS
    return n


def encode_positions(mechanism: str, q: Sequence[float]) -> tuple[int, ...]:
    """The report frame's slots (beta bytes) for joint positions ``q`` (SI)."""
    codes = joint_codes(mechanism)
    q = tuple(q)
    if len(q) != len(codes):
        raise ValueError(f"{mechanism} has {len(codes)} joint(s), got {len(q)} position(s)")
    out: list[int] = []
    for code, x in zip(codes, q, strict=True):
        out.extend(code.digits(float(x)))
    return tuple(out)


def decode_positions(mechanism: str, slots: Sequence[object]) -> tuple[float, ...]:
    """Joint positions (SI) from a report frame's slots (beta bytes, or
    :class:`~protocol.FingerAngle`, whose ``beta_deg`` is the byte)."""
    codes = joint_codes(mechanism)
    vals = [int(getattr(s, "beta_deg", s)) for s in slots]  # type: ignore[call-overload]
    if len(vals) != 2 * len(codes):
        raise ValueError(f"{mechanism} reports {2 * len(codes)} slots, got {len(vals)}")
    return tuple(c.position(vals[2 * i], vals[2 * i + 1]) for i, c in enumerate(codes))
