"""The one home of the device's and the link's constants: frozen specs.

Rules of this module: plain frozen dataclasses and two instances,
:data:`DEVICE` and :data:`LINK`; no I/O, no numpy. Every default that
restates a property of the finger device or of the RS-232 link (the contact
model, the controllers, the simulated finger, the stability map, the
experiments, both command lines) reads it from here, so changing the
hardware is one edit. Values are SI (m, N, s) except angles, which are in
degrees as on the wire.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from protocol import ALPHA_MAX_DEG

__all__ = ["DEVICE", "LINK", "DeviceSpec", "LinkSpec"]


@dataclass(frozen=True, slots=True)
class DeviceSpec:
    """The finger force display as built in the source.

    Attributes:
        f_max_n: F_max, the drum motor's largest contact force, N; force codes
            are percent of it.
        fingertip_radius_m: r, knuckle to fingertip (the drum's contact
            point), m; an angle of ``theta`` rad at the knuckle is ``r theta``
            of travel at the fingertip.
        alpha_max_deg: the largest pre-contact distance the wire carries
            (code 50 = nothing in range), deg.
        alpha_star_a_deg: DECAFF-A's latch distance alpha*, deg (eq. 3.3).
        alpha_star_b_deg: DECAFF-B's zone depth alpha*, deg (eqs. 5.1-5.2);
            also the display's zone depth.
        drum_mass_kg: the drum's effective mass at the fingertip radius, kg
            (the simulated drum's; a real drum's is measured).
    """

    f_max_n: float = 10.0
    fingertip_radius_m: float = 0.08
    alpha_max_deg: int = ALPHA_MAX_DEG
    alpha_star_a_deg: float = 30.0
    alpha_star_b_deg: float = 10.0
    drum_mass_kg: float = 0.05
    #: haptic_pc's control loop period, s, and the cycles its beta' backward difference
    #: spans (``haptic_pc.core.CoreConfig``'s defaults): the local impedance loop's rate
    #: and velocity estimate, which the display's stability guard assumes.
    control_period_s: float = 1e-3
    velocity_window: int = 10

    @property
    def drum_brake_deg_s2(self) -> float:
        """The drum's braking deceleration, deg/s²: F_max on its mass at radius r
        (10 N / 0.05 kg / 0.08 m = 2500 rad/s², 143,239 deg/s²). Both machines
        use it in DECAFF-B's zone braking term ``a T**2``."""
        return math.degrees(self.f_max_n / self.drum_mass_kg / self.fingertip_radius_m)

    def zone_brake_deg(self, period_ms: int) -> float:
        """DECAFF-B's zone braking term ``a T**2`` (deg) for an exchange period in whole ms.

        The one formula both machines use: haptic_pc for the period it
        announces in the handshake, vr_pc for the period it received
        (``protocol.braking_gap_deg`` takes it as ``brake_deg``).
        """
        t = period_ms / 1000.0
        return self.drum_brake_deg_s2 * t * t


@dataclass(frozen=True, slots=True)
class LinkSpec:
    """The serial link between the two machines: RS-232, 8N1.

    Attributes:
        baud: the source's setting, bits/s.
        bits_per_byte: one start bit, 8 data bits, one stop bit.
    """

    baud: int = 9600
    bits_per_byte: int = 10

    @property
    def byte_time_s(self) -> float:
        """One byte on the wire, s (1.04 ms at 9600 baud)."""
        if self.baud <= 0:
            raise ValueError(f"baud rate must be positive, got {self.baud}")
        return self.bits_per_byte / self.baud

    @property
    def round_trip_s(self) -> float:
        """One byte each way, ``2 x bits_per_byte / baud``, s (2.08 ms at 9600 baud)."""
        return 2.0 * self.byte_time_s


#: The device as built.
DEVICE = DeviceSpec()
#: The link as the source set it up.
LINK = LinkSpec()
