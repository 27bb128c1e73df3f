"""A bilateral DECAFF joint: a link between two motor-driven contact stops.

Rules of this module: the physics of one joint, generic in its coordinate
(metres for a prismatic joint, radians for a revolute one; every mass,
stiffness and damping is in that coordinate's units, named in the fields),
stepped exactly between events with :mod:`simulation.linear` and
:mod:`simulation.events`, energy balanced piece by piece. No controller, no
clock: the owner sets the hand's intent and the stop carrier's servo target
and advances the joint to a time.

Bodies (state ``(x_link, v_link, x_carrier, v_carrier)``):

* the **link** (the replicated pointer of the source's FIG. 5.3, or the
  active link of FIG. 5.4), mass ``link_mass``, held by the operator's hand:
  a spring-damper ``hand_stiffness``, ``hand_damping`` toward the intended
  position and velocity (held between operator ticks);
* the **stop carrier** (the motor drive cable with its two contact stops, or
  the contact disc with drums A and B), mass ``carrier_mass``, bearing
  friction, position servo ``servo_stiffness``, ``servo_damping`` toward the
  target ``G`` (the source's ``G_x`` or ``gamma``), its force limited to
  ``+-force_max`` (the servo saturates: a hard press pushes the stops back);
* two one-sided contacts ``contact_stiffness``, ``contact_damping``: the
  **lower stop** (B: stops motion toward lower coordinates) has its face at
  ``x_carrier + lower_face``; the **upper stop** (A) at ``x_carrier +
  upper_face`` (``upper_face > lower_face``: the link sits between them).
  Contact begins when the link reaches a face and ends when it leaves it
  (the finger's contact law: the damper may pull for the instant before
  separation).

* the **brake** (the source's motor brake, engaged by the owner): while
  engaged the servo is off and the carrier is held by the brake's spring
  ``brake_stiffness``, ``brake_damping`` toward where it was when the brake
  closed; when the brake's force exceeds ``brake_hold_force`` the brake
  slips (located on the exact solution: it opens, the servo takes over, and
  ``brake_slips`` counts it);
* a **link force** (``set_link_force``, held): a motor acting on the link
  directly, the traditional baseline's actuator.

Modes: contact none / lower / upper, times servo linear / saturated high /
low or braked; each mode is linear with held inputs, so each piece is exact (matrix
exponential) and its end is located on the exact solution. Energy: stored
(kinetic + contact spring + hand and servo springs about the origin) change
minus the work of the held inputs plus the exact dissipation integral; the
remainder (``energy_injected``) is what the integrator added.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..events import SwitchFn, SwitchShape, find_first_event, make_shape
from ..linear import LinearMode, mass_spring_damper

__all__ = ["BilateralJoint", "JointParams"]

XL, VL, XC, VC = 0, 1, 2, 3
#: zero-length switches in a row before one is held for the rest of the
#: segment (the finger world's sticking rule).
MAX_ZERO_LENGTH_SWITCHES = 4
#: the servo state while the brake holds the carrier (servo off).
BRAKED = 2


@dataclass(frozen=True, slots=True)
class JointParams:
    """One bilateral joint in its own coordinate (``unit``: ``"m"`` or ``"rad"``).

    Units: masses kg (m) or kg m^2 (rad); stiffnesses N/m or N m/rad;
    dampings N s/m or N m s/rad; forces N or N m; faces m or rad.
    """

    unit: str
    link_mass: float
    hand_stiffness: float
    hand_damping: float
    carrier_mass: float
    servo_stiffness: float
    servo_damping: float
    force_max: float
    friction_damping: float
    contact_stiffness: float
    contact_damping: float
    lower_face: float
    upper_face: float
    #: the brake's spring and damper (N/m, N s/m or N m/rad, N m s/rad) and
    #: its holding force (N or N m): see :mod:`.bilateral` for the values.
    brake_stiffness: float = 2e5
    brake_damping: float = 20.0
    brake_hold_force: float = 50.0

    def __post_init__(self) -> None:
        if self.unit not in ("m", "rad"):
            raise ValueError(f"JointParams.unit must be 'm' or 'rad', got {self.unit!r}")
        for name in (
            "link_mass",
            "carrier_mass",
            "hand_stiffness",
            "servo_stiffness",
            "force_max",
            "contact_stiffness",
            "brake_stiffness",
            "brake_hold_force",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"JointParams.{name} must be positive and finite, got {v!r}")
        for name in (
            "hand_damping",
            "servo_damping",
            "friction_damping",
            "contact_damping",
            "brake_damping",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"JointParams.{name} must be >= 0 and finite, got {v!r}")
        if not (math.isfinite(self.lower_face) and math.isfinite(self.upper_face)):
            raise ValueError("JointParams.lower_face and upper_face must be finite")
        if not self.upper_face > self.lower_face:
            raise ValueError(
                f"JointParams.upper_face ({self.upper_face}) must exceed lower_face "
                f"({self.lower_face}): the link sits between the stops"
            )


def _build_mode(p: JointParams, contact: int, sigma: int) -> LinearMode:
    """The linear mode for contact (0 none, -1 lower, +1 upper) and servo
    state ``sigma`` (0 linear, +-1 saturated, :data:`BRAKED`: the brake holds)."""
    m = (p.link_mass, p.carrier_mass)
    k = np.zeros((2, 2))
    c = np.zeros((2, 2))
    k[0, 0] += p.hand_stiffness
    c[0, 0] += p.hand_damping
    c[1, 1] += p.friction_damping
    if sigma == 0:
        k[1, 1] += p.servo_stiffness
        c[1, 1] += p.servo_damping
    elif sigma == BRAKED:
        k[1, 1] += p.brake_stiffness
        c[1, 1] += p.brake_damping
    if contact:
        for mat, val in ((k, p.contact_stiffness), (c, p.contact_damping)):
            mat[0, 0] += val
            mat[1, 1] += val
            mat[0, 1] -= val
            mat[1, 0] -= val
    a, b, pe, q = mass_spring_damper(m, k, c)
    mode = LinearMode(a, b, pe, q, f"contact{contact:+d}/sigma{sigma:+d}")
    mode.stiffness = k  # type: ignore[attr-defined]
    return mode


class BilateralJoint:
    """One bilateral joint advanced exactly to any time.

    ``set_hand(x, v)`` and ``set_target(G)`` hold until changed;
    ``advance(t_end)`` steps in pieces of at most ``max_step`` seconds
    (exact stepping: the results do not depend on it beyond rounding).
    Counters: ``n_events``, ``n_pieces`` (exact pieces whose energy is
    balanced), ``contacts_lower``, ``contacts_upper``, ``sticks``;
    ``balance_magnitude_j``, the largest term any piece's balance was computed
    from (its held forces times its coordinates, its stored energies): rounding
    alone leaves up to a few ``eps`` of it in each piece's ``energy_injected``;
    energy (J): ``energy_injected``, ``energy_worst_piece``,
    ``work_external``, ``work_exchanged`` (sum of |work| per piece),
    ``dissipated``; ``brake_slips`` (the brake's holding force exceeded).
    ``first_contact`` is ``(time_s, x_link, "lower"|"upper")``
    of the first contact, or None.
    """

    def __init__(
        self,
        params: JointParams,
        x_link: float = 0.0,
        x_carrier: float | None = None,
        max_step_s: float = 1e-3,
    ) -> None:
        if not (math.isfinite(max_step_s) and max_step_s > 0.0):
            raise ValueError(f"max_step_s must be positive and finite, got {max_step_s!r}")
        self.params = params
        self.max_step_s = max_step_s
        self._modes: dict[tuple[int, int], LinearMode] = {}
        #: each mode's compiled switching shapes (they depend on the mode only)
        self._shapes: dict[tuple, SwitchShape] = {}
        self.t_s = 0.0
        mid = -(params.lower_face + params.upper_face) / 2.0
        xc = x_link + mid if x_carrier is None else x_carrier
        self.s: tuple[float, ...] = (float(x_link), 0.0, float(xc), 0.0)
        self.hand = (float(x_link), 0.0)
        self.target = float(xc)
        self.link_force = 0.0
        self.brake_anchor: float | None = None
        self.brake_slips = 0
        self.n_events = 0
        self.n_pieces = 0
        self.balance_magnitude_j = 0.0
        self.contacts_lower = 0
        self.contacts_upper = 0
        self.sticks = 0
        self.energy_injected = 0.0
        self.energy_worst_piece = 0.0
        self.work_external = 0.0
        self.work_exchanged = 0.0
        self.dissipated = 0.0
        self.first_contact: tuple[float, float, str] | None = None
        self.contact = self._contact_from_state()
        self.sigma = 0
        self._refresh()
        self.sigma = self._sigma_from_state()
        self._refresh()

    # ------------------------------------------------------------ inputs
    def set_hand(self, x: float, v: float = 0.0) -> None:
        """The hand's intended position and velocity (held)."""
        if not (math.isfinite(x) and math.isfinite(v)):
            raise ValueError(f"hand intent must be finite, got {(x, v)!r}")
        self.hand = (float(x), float(v))
        self._refresh()

    def set_target(self, g: float) -> None:
        """The stop carrier's servo target ``G`` (held)."""
        if not math.isfinite(g):
            raise ValueError(f"carrier target must be finite, got {g!r}")
        self.target = float(g)
        if self.sigma != BRAKED:
            self.sigma = self._sigma_from_state()
        self._refresh()

    def set_link_force(self, f: float) -> None:
        """A force (or torque) on the link from a motor acting on it directly
        (held; + toward higher coordinates): the traditional baseline."""
        if not math.isfinite(f):
            raise ValueError(f"link force must be finite, got {f!r}")
        self.link_force = float(f)
        self._refresh()

    @property
    def braked(self) -> bool:
        return self.sigma == BRAKED

    def set_brake(self, engaged: bool) -> None:
        """Close the brake (the carrier held where it is now, servo off) or open
        it (the servo resumes toward its target)."""
        if engaged and self.sigma != BRAKED:
            self.brake_anchor = self.s[XC]
            self.sigma = BRAKED
        elif not engaged and self.sigma == BRAKED:
            self.brake_anchor = None
            self.sigma = self._sigma_from_state()
        self._refresh()

    def brake_force(self) -> float:
        """The brake's force on the carrier (0 when open)."""
        if self.sigma != BRAKED or self.brake_anchor is None:
            return 0.0
        p = self.params
        return p.brake_stiffness * (self.brake_anchor - self.s[XC]) - p.brake_damping * self.s[VC]

    # ------------------------------------------------------------ state
    @property
    def x_link(self) -> float:
        return self.s[XL]

    @property
    def x_carrier(self) -> float:
        return self.s[XC]

    def penetration(self) -> float:
        """How far the link is inside a stop (>= 0; 0 when free)."""
        p = self.params
        lower = self.s[XC] + p.lower_face - self.s[XL]
        upper = self.s[XL] - self.s[XC] - p.upper_face
        return max(0.0, lower, upper)

    def contact_force(self) -> float:
        """Force (or torque) of the stops on the link (+ toward higher x)."""
        p = self.params
        xl, vl, xc, vc = self.s
        if self.contact < 0:
            return p.contact_stiffness * (xc + p.lower_face - xl) + p.contact_damping * (vc - vl)
        if self.contact > 0:
            return -(p.contact_stiffness * (xl - xc - p.upper_face) + p.contact_damping * (vl - vc))
        return 0.0

    def energy(self) -> float:
        """Stored energy now (J): kinetic, contact spring, hand and servo
        springs toward their held anchors."""
        p = self.params
        xl, vl, xc, vc = self.s
        e = 0.5 * p.link_mass * vl * vl + 0.5 * p.carrier_mass * vc * vc
        e += 0.5 * p.hand_stiffness * (xl - self.hand[0]) ** 2
        if self.sigma == 0:
            e += 0.5 * p.servo_stiffness * (xc - self.target) ** 2
        elif self.sigma == BRAKED and self.brake_anchor is not None:
            e += 0.5 * p.brake_stiffness * (xc - self.brake_anchor) ** 2
        pen = self.penetration()
        return e + 0.5 * p.contact_stiffness * pen * pen

    def _contact_from_state(self) -> int:
        p = self.params
        if self.s[XL] < self.s[XC] + p.lower_face:
            return -1
        if self.s[XL] > self.s[XC] + p.upper_face:
            return 1
        return 0

    def _servo_force(self) -> float:
        p = self.params
        return p.servo_stiffness * (self.target - self.s[XC]) - p.servo_damping * self.s[VC]

    def _sigma_from_state(self) -> int:
        f = self._servo_force()
        fm = self.params.force_max
        return 1 if f > fm else (-1 if f < -fm else 0)

    def _mode(self) -> LinearMode:
        key = (self.contact, self.sigma)
        mode = self._modes.get(key)
        if mode is None:
            mode = _build_mode(self.params, *key)
            self._modes[key] = mode
        return mode

    def _switch_fn(self, tag: str, c: tuple, d: float, mode: LinearMode) -> SwitchFn:
        """``c . s + d`` in ``mode``: its shape compiled once per mode (a real-time
        loop refreshes every cycle; compiling each time cost 0.7 ms a cycle)."""
        key = (self.contact, self.sigma, tag, c)
        shape = self._shapes.get(key)
        if shape is None:
            shape = self._shapes[key] = make_shape(tag, c, mode)
        return SwitchFn(shape, float(d))

    def _refresh(self) -> None:
        p = self.params
        mode = self._mode()
        make_switch = self._switch_fn
        self._m = mode
        f_link = p.hand_stiffness * self.hand[0] + p.hand_damping * self.hand[1] + self.link_force
        if self.sigma == 0:
            f_carrier = p.servo_stiffness * self.target
        elif self.sigma == BRAKED:
            assert self.brake_anchor is not None
            f_carrier = p.brake_stiffness * self.brake_anchor
        else:
            f_carrier = self.sigma * p.force_max
        fns: list[SwitchFn] = []
        ks, bs, fm, g = p.servo_stiffness, p.servo_damping, p.force_max, self.target
        if self.contact < 0:  # spring about the lower face: its offset is an input
            f_link += p.contact_stiffness * p.lower_face
            f_carrier -= p.contact_stiffness * p.lower_face
            fns.append(make_switch("loss", (1, 0, -1, 0), -p.lower_face, mode))
        elif self.contact > 0:
            f_link += p.contact_stiffness * p.upper_face
            f_carrier -= p.contact_stiffness * p.upper_face
            fns.append(make_switch("loss", (-1, 0, 1, 0), p.upper_face, mode))
        else:
            fns.append(make_switch("lower", (-1, 0, 1, 0), p.lower_face, mode))
            fns.append(make_switch("upper", (1, 0, -1, 0), -p.upper_face, mode))
        if self.sigma == BRAKED:
            kb, cb, fh = p.brake_stiffness, p.brake_damping, p.brake_hold_force
            a = self.brake_anchor
            assert a is not None
            fns.append(make_switch("slip", (0, 0, -kb, -cb), kb * a - fh, mode))
            fns.append(make_switch("slip", (0, 0, kb, cb), -fh - kb * a, mode))
        elif self.sigma == 0:
            fns.append(make_switch("sat+", (0, 0, -ks, -bs), ks * g - fm, mode))
            fns.append(make_switch("sat-", (0, 0, ks, bs), -fm - ks * g, mode))
        elif self.sigma > 0:
            fns.append(make_switch("unsat", (0, 0, ks, bs), fm - ks * g, mode))
        else:
            fns.append(make_switch("unsat", (0, 0, -ks, -bs), ks * g + fm, mode))
        self._u = (f_link, f_carrier)
        self._fns = fns

    def _switch(self, tag: str) -> None:
        if tag == "lower":
            self.contact = -1
            self.contacts_lower += 1
        elif tag == "upper":
            self.contact = 1
            self.contacts_upper += 1
        elif tag == "loss":
            self.contact = 0
        elif tag == "sat+":
            self.sigma = 1
        elif tag == "sat-":
            self.sigma = -1
        elif tag == "slip":  # the brake lets go: the servo takes the carrier
            self.brake_slips += 1
            self.brake_anchor = None
            self.sigma = self._sigma_from_state()
        else:
            self.sigma = 0
        if tag in ("lower", "upper") and self.first_contact is None:
            self.first_contact = (self.t_s, self.s[XL], tag)
        self._refresh()

    # ------------------------------------------------------------ stepping
    def advance(self, t_end_s: float) -> None:
        """Step the joint exactly to ``t_end_s`` (inputs held)."""
        if not math.isfinite(t_end_s):
            raise ValueError(f"t_end_s must be finite, got {t_end_s!r}")
        while self.t_s < t_end_s:
            t_next = min(t_end_s, self.t_s + self.max_step_s)
            self._segment(t_next)
            self.t_s = t_next

    def _account(self, mode: LinearMode, s0: tuple, u: tuple, h: float, s1: tuple) -> None:
        # coordinates shifted to the piece's start (no cancellation of large
        # spring energies about the origin), as the finger world does.
        k = mode.stiffness  # type: ignore[attr-defined]
        dxl, dxc = s1[XL] - s0[XL], s1[XC] - s0[XC]
        us = (
            u[0] - (k[0][0] * s0[XL] + k[0][1] * s0[XC]),
            u[1] - (k[1][0] * s0[XL] + k[1][1] * s0[XC]),
        )
        z0 = (0.0, s0[VL], 0.0, s0[VC])
        z1 = (dxl, s1[VL], dxc, s1[VC])
        w = us[0] * dxl + us[1] * dxc
        d = mode.dissipated(z0, us, h)
        e0, e1 = mode.energy(z0), mode.energy(z1)
        imbalance = (e1 - e0) - w + d
        self.n_pieces += 1
        # dx = s1 - s0 (and s1 itself) round at the coordinates' size, and the
        # shifted force us = u - K s0 at the held force's: the terms rounding
        # acts on are |us| |x| and |u| |dx|, beside the energies
        mag = (
            abs(us[0]) * max(abs(s0[XL]), abs(s1[XL]))
            + abs(us[1]) * max(abs(s0[XC]), abs(s1[XC]))
            + abs(u[0] * dxl)
            + abs(u[1] * dxc)
            + e0
            + e1
            + abs(d)
        )
        if mag > self.balance_magnitude_j:
            self.balance_magnitude_j = mag
        self.energy_injected += imbalance
        self.energy_worst_piece = max(self.energy_worst_piece, imbalance)
        self.work_external += w
        self.work_exchanged += abs(w)
        self.dissipated += d

    def _segment(self, t_end: float) -> None:
        s = self.s
        t = self.t_s
        zero_run = 0
        ignored: set[str] = set()
        while True:
            h = t_end - t
            if h <= 0.0:
                break
            mode, u = self._m, self._u
            s1 = mode.step(s, u, h)
            fns = [f for f in self._fns if f.tag not in ignored]
            ev = find_first_event(mode, s, u, h, s1, fns)
            if ev is None or ev[0] >= h:
                self._account(mode, s, u, h, s1)
                s = s1
                break
            tau, fn = ev
            s_ev = mode.state_at(s, u, tau) if tau > 0.0 else s
            if tau > 0.0:
                self._account(mode, s, u, tau, s_ev)
            s = s_ev
            t = t + tau
            self.s, self.t_s = s, t
            self.n_events += 1
            zero_run = zero_run + 1 if tau == 0.0 else 0
            if zero_run > MAX_ZERO_LENGTH_SWITCHES:
                ignored.add(fn.tag)
                self.sticks += 1
                continue
            self._switch(fn.tag)
        self.s = s
