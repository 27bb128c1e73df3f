"""The source's two bilateral joint designs as :class:`JointParams`.

Rules of this module: geometry and default values only (SI; our choices
where the source gives none, said so). The stop faces follow from the
control equations, which put the chosen stop exactly the pre-contact
distance away from the link:

* **prismatic** (FIG. 5.3, eqs. 5.10, 5.11): stop carrier position ``G_x``;
  the left stop B's face at ``G_x + d``, the right stop A's at
  ``G_x + D_x - d`` (``G_x = B_x - dx_B - d`` puts B at ``B_x - dx_B``;
  ``G_x = B_x + dx_A + d - D_x`` puts A at ``B_x + dx_A``);
* **revolute** (FIG. 5.4, eqs. 5.12, 5.13): contact disc angle ``gamma``;
  drum B (clockwise, lower angles) at ``gamma + delta``, drum A
  (counter-clockwise) at ``gamma + theta - delta``.

Defaults: the finger's values (hand 100 N/m and 2 N s/m; stop carrier
0.05 kg, servo 7142 N/m and 26.7 N s/m, 10 N, bearing 0.5 N s/m; contact
1e5 N/m and 20 N s/m), pointer 0.025 kg (bone and thimble lumped);
prismatic ``d = 5 mm``, ``D_x = 40 mm``; the revolute joint is the same
hardware on a 0.08 m lever (each value times r^2: kg m^2, N m/rad,
N m s/rad; forces times r: N m), ``delta = 5 deg``, ``theta = 40 deg``.

**The brake** (a device parameter, our choice; the source names the idea,
not a part): a holding force of 50 N at the stop, five times the motor's
10 N. That is a small spring-applied electromagnetic brake of 0.5 N m on
the drive's 10 mm pulley (the motor's 10 N is 0.1 N m there): the source's
point, very high rigid forces without a bigger motor, and a brake fails
safe (it can only hold, never push). Its spring 2e5 N/m (the cable and
brake pad in series: twice the contact's 1e5 N/m, 28 times the servo's
7142 N/m) and 20 N s/m; on the revolute lever, times r^2 (and r for the
force), as the rest.
"""

from __future__ import annotations

import math

from .joint import JointParams

__all__ = ["LEVER_M", "prismatic_params", "revolute_params"]

#: the revolute joint's lever (m): tip values to joint values.
LEVER_M = 0.08

_TIP = {
    "link_mass": 0.025,
    "hand_stiffness": 100.0,
    "hand_damping": 2.0,
    "carrier_mass": 0.05,
    "servo_stiffness": 7142.0,
    "servo_damping": 26.7,
    "force_max": 10.0,
    "friction_damping": 0.5,
    "contact_stiffness": 1e5,
    "contact_damping": 20.0,
    "brake_stiffness": 2e5,
    "brake_damping": 20.0,
    "brake_hold_force": 50.0,
}


def prismatic_params(d_m: float = 0.005, span_m: float = 0.04, **tip: float) -> JointParams:
    """A prismatic joint (m, kg, N/m, N s/m, N): ``d_m`` and ``span_m`` are the
    source's ``d`` and ``D_x``; keyword overrides of the defaults by field."""
    if not (math.isfinite(d_m) and math.isfinite(span_m) and span_m > 2.0 * d_m):
        raise ValueError(f"prismatic joint needs D_x > 2 d, got d={d_m!r}, D_x={span_m!r}")
    values = {**_TIP, **tip}
    return JointParams(unit="m", lower_face=d_m, upper_face=span_m - d_m, **values)


def revolute_params(
    delta_rad: float = math.radians(5.0),
    theta_rad: float = math.radians(40.0),
    lever_m: float = LEVER_M,
    **joint: float,
) -> JointParams:
    """A revolute joint (rad, kg m^2, N m/rad, N m s/rad, N m): ``delta_rad``
    and ``theta_rad`` are the source's ``delta`` and ``theta``; the defaults
    are the tip values on a ``lever_m`` lever; keyword overrides by field in
    joint units."""
    if not (math.isfinite(delta_rad) and math.isfinite(theta_rad) and theta_rad > 2 * delta_rad):
        raise ValueError(
            f"revolute joint needs theta > 2 delta, got delta={delta_rad!r}, theta={theta_rad!r}"
        )
    r2 = lever_m * lever_m
    forces = ("force_max", "brake_hold_force")
    values = {k: v * (lever_m if k in forces else r2) for k, v in _TIP.items()}
    values.update(joint)
    return JointParams(unit="rad", lower_face=delta_rad, upper_face=theta_rad - delta_rad, **values)
