"""The three-prismatic (3P) device: three bilateral prismatic joints on
orthogonal axes (the source's FIG. 5.3 repeated for x, y and z).

Rules of this module: the physics of the 3P device, exact. A Cartesian 3P
mechanism has a constant, diagonal inertia (each pointer and each stop
carrier moves along its own axis) and the hand here is an isotropic
spring-damper (one stiffness and damping on every axis), so the three axes
are independent linear systems: each is a :class:`~.joint.BilateralJoint`
stepped exactly between its own events, energy balanced piece by piece,
and the device's figures are their sums. The tip is ``(x_link)`` of the
three axes (m).

Per axis, as for one joint: the lower stop (B) resists motion toward lower
coordinates, the upper stop (A) toward higher; the owner sets each
carrier's target, each brake and each direct link force.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .bilateral import prismatic_params
from .joint import BilateralJoint, JointParams

__all__ = ["ThreePrismatic"]

Vec3 = tuple[float, float, float]


def _three(name: str, v: Sequence[float]) -> Vec3:
    vals = tuple(float(c) for c in v)
    if len(vals) != 3 or not all(math.isfinite(c) for c in vals):
        raise ValueError(f"{name} must be three finite numbers, got {v!r}")
    return vals  # type: ignore[return-value]


class ThreePrismatic:
    """Three independent bilateral prismatic axes advanced exactly to any time."""

    def __init__(
        self,
        params: JointParams | Sequence[JointParams] | None = None,
        tip_m: Sequence[float] = (0.0, 0.0, 0.0),
        max_step_s: float = 1e-3,
    ) -> None:
        if params is None:
            params = prismatic_params()
        per_axis = [params] * 3 if isinstance(params, JointParams) else list(params)
        if len(per_axis) != 3 or any(p.unit != "m" for p in per_axis):
            raise ValueError("ThreePrismatic needs one prismatic (unit 'm') JointParams per axis")
        tip = _three("tip_m", tip_m)
        self.axes = tuple(
            BilateralJoint(p, x_link=x, max_step_s=max_step_s)
            for p, x in zip(per_axis, tip, strict=True)
        )

    # ------------------------------------------------------------ inputs
    def set_hand(self, p_m: Sequence[float], v_m_s: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        p, v = _three("hand position", p_m), _three("hand velocity", v_m_s)
        for axis, x, xd in zip(self.axes, p, v, strict=True):
            axis.set_hand(x, xd)

    def set_targets(self, g_m: Sequence[float]) -> None:
        for axis, g in zip(self.axes, _three("carrier targets", g_m), strict=True):
            axis.set_target(g)

    def set_link_forces(self, f_n: Sequence[float]) -> None:
        for axis, f in zip(self.axes, _three("link forces", f_n), strict=True):
            axis.set_link_force(f)

    def set_brakes(self, engaged: Sequence[bool]) -> None:
        if len(engaged) != 3:
            raise ValueError(f"set_brakes needs three flags, got {engaged!r}")
        for axis, e in zip(self.axes, engaged, strict=True):
            axis.set_brake(bool(e))

    def advance(self, t_end_s: float) -> None:
        for axis in self.axes:
            axis.advance(t_end_s)

    # ------------------------------------------------------------ state
    @property
    def t_s(self) -> float:
        return self.axes[0].t_s

    def tip(self) -> Vec3:
        return (self.axes[0].x_link, self.axes[1].x_link, self.axes[2].x_link)

    def carriers(self) -> Vec3:
        return (self.axes[0].x_carrier, self.axes[1].x_carrier, self.axes[2].x_carrier)

    def energy(self) -> float:
        return sum(a.energy() for a in self.axes)

    @property
    def energy_injected(self) -> float:
        return sum(a.energy_injected for a in self.axes)

    @property
    def work_exchanged(self) -> float:
        return sum(a.work_exchanged for a in self.axes)

    @property
    def n_events(self) -> int:
        return sum(a.n_events for a in self.axes)

    @property
    def n_pieces(self) -> int:
        return sum(a.n_pieces for a in self.axes)

    @property
    def balance_magnitude_j(self) -> float:
        return max(a.balance_magnitude_j for a in self.axes)

    @property
    def sticks(self) -> int:
        return sum(a.sticks for a in self.axes)
