"""Potentiometer transfer functions: true angle (deg) <-> volts.

Rules of this module: pure functions of the physical angle; the ADC's
quantization and noise are effects (:mod:`simulation.effects`), not here.
The defaults are deliberately not ideal — an offset, a span short of the
0–5 V range and a slight bow — so that haptic_pc's calibration (source
eq. 3.1 and the 20-degree drum table) has something to correct.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["DRUM_POT", "FINGER_POT", "PotTransfer"]


@dataclass(frozen=True, slots=True)
class PotTransfer:
    """``v = v_at_0 + span * a + bow * span * a * (1 - a)``, ``a = angle/180``,
    clipped to ``[0, v_supply]``. ``bow`` (dimensionless, |bow| < 1) is the
    largest deviation from the chord as a fraction of the span (at 90 deg it
    is ``bow / 4`` of the span)."""

    v_at_0: float
    v_at_180: float
    bow: float = 0.0
    v_supply: float = 5.0

    def volts(self, angle_deg: float) -> float:
        a = angle_deg / 180.0
        span = self.v_at_180 - self.v_at_0
        v = self.v_at_0 + span * a + self.bow * span * a * (1.0 - a)
        return min(max(v, 0.0), self.v_supply)

    def polynomial(self, deg_per_unit: float) -> tuple[float, float, float, float]:
        """``(c0, c1, c2, v_supply)``: ``volts = c0 + c1 y + c2 y^2`` (then clipped)
        for ``y`` in units with ``angle_deg = deg_per_unit * y``."""
        span = self.v_at_180 - self.v_at_0
        k = deg_per_unit / 180.0
        return (self.v_at_0, span * (1.0 + self.bow) * k, -self.bow * span * k * k, self.v_supply)

    def angle_deg(self, v: float) -> float:
        """Inverse of :meth:`volts` (no clipping of the result)."""
        span = self.v_at_180 - self.v_at_0
        y = (v - self.v_at_0) / span  # = a + bow a (1 - a)
        c = self.bow
        if abs(c) < 1e-12:
            a = y
        else:
            # -c a^2 + (1 + c) a - y = 0, the root near y
            disc = (1.0 + c) ** 2 - 4.0 * c * y
            a = ((1.0 + c) - math.sqrt(max(disc, 0.0))) / (2.0 * c)
        return 180.0 * a


#: finger bend pot: 0.42 V extended, 4.61 V fully retracted, 2 % bow.
FINGER_POT = PotTransfer(0.42, 4.61, 0.02)
#: contact-drum pot: 0.25 V at 0 deg to 4.80 V at 180 deg, -3 % bow.
DRUM_POT = PotTransfer(0.25, 4.80, -0.03)
