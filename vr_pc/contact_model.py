"""The virtual surface's contact model: received beta in, command byte out.

Rules of this module: pure. No pyglet, no serial port, no clock of its own
(arrival times are passed in), no numpy. It is the one place where vr_pc turns
a finger angle into what the haptic side is told; the responder thread, the
renderer and haptic_pc's tests all call it.

Frame (docs/frames_and_units.md): beta and the surface position ``s`` are degrees, 0 = finger
fully extended, 180 = fully retracted; the finger is in contact when
``beta > s``. Physics is SI at the fingertip: an angle ``x_deg`` is the
fingertip travel ``x_m = r * radians(x_deg)`` with ``r`` the knuckle-to-
fingertip length.

* Pre-contact distance: ``alpha = s - beta`` (deg), capped at ``alpha_max``;
  negative once the finger has penetrated.
* Contact force: ``F = K x + B x'`` with ``x = r * radians(beta - s)`` (m) for
  ``beta > s`` (else no force), clamped to ``0..F_max`` and sent as a percent
  of ``F_max``.
* Which code goes on the wire is :func:`protocol.command_for_contact`'s rule:
  alpha while the finger is at least 1 deg from the surface, the force code
  closer than that (0 % until it penetrates).
* DECAFF-B coding (``coding="decaff-b"``) replaces the alpha code by a binary
  zone code: ``ZONE_OCCUPIED`` while the surface is within the zone depth
  ahead of the finger (and the force code is not yet due), ``ZONE_EMPTY``
  otherwise. The depth is :func:`protocol.zone_depth_deg` of the received
  betas: ``zone_depth_deg`` (the source's alpha_star) with ``zone_rule=
  "fixed"``, and with ``"speed"`` (default) at least twice the finger's step
  per exchange plus one degree, so a fast finger is seen in the zone before
  it reaches the surface. haptic_pc evaluates the same function on the betas
  it sent. Force codes in contact are the same as DECAFF-A's.
* Surface class (:func:`surface_is_rigid`): a surface is *rigid at wire
  resolution* when the force code for the first penetration the wire can
  express (1 deg, spring only) already rounds to 100 %:
  ``K * r * radians(1 deg) >= 99.5 % of F_max``. With F_max = 10 N and
  r = 0.08 m the boundary is K = 7106 N/m: 7142 is rigid (100 %), 71.42 soft
  (1 %). No surface is named, nothing is tuned: the criterion is the wire's
  own resolution. The class is announced (``SURFACE_RIGID`` /
  ``SURFACE_SOFT``, :data:`protocol.ANNOUNCEMENTS`) with the first reply,
  whenever it changes (a new surface) and every ``announce_period_s`` (1 s)
  so a lost byte heals: :attr:`ContactState.announcement`, sent right after
  the reply. haptic_pc holds a rigid surface as a position stop and renders a
  soft one by force control (:mod:`haptic_pc.controllers`).
* Local impedance coding (``coding="local"``, haptic_pc's ``decaff-a-local``
  announces it): alpha and force codes as DECAFF-A's, and with every class
  announcement the surface's K and B (:func:`protocol.impedance_codes`, 8
  bytes, :attr:`ContactState.impedance`); haptic_pc then renders the soft
  surface at its own 1 kHz loop. Before announcing, the stability guard
  (:func:`shared.render_guard.guard`, the device's nominal loop from
  ``shared.spec.DEVICE``) decides what is rendered: the surface as asked, the
  nearest stable one, or the drum as a stop (announced ``SURFACE_RIGID``);
  :attr:`ContactModel.rendering` says which and why, and the force codes
  (haptic_pc's fallback and check) use the rendered K and B. The guard's
  numerics (numpy, scipy) are imported only for this coding.
* A surface moved onto a held finger (the window's Shift+Down, or any
  :attr:`ContactModel.surface` replacement that puts the finger at least one
  degree inside): the model goes on computing the force for the new surface
  (saturated on a rigid one) and sets :attr:`ContactState.notice` once, for
  the responder to log. haptic_pc keeps the drum where it latched — where the
  finger is held — because a force code carries no position: a rigid drum
  stays a stop there (no PWM, no push), a soft one renders the force the
  display sends but never pushes the finger out beyond its latch. When the
  finger withdraws past alpha_star (or leaves the DECAFF-B zone) the latch
  is released, and the next approach latches the moved surface.

The velocity estimate, and what it costs
----------------------------------------

``x'`` is a backward difference of the two most recent received betas over
their arrival times: ``v = r * radians(beta_k - beta_{k-1}) / (t_k - t_{k-1})``.
Betas are whole degrees, so the estimate is quantised in steps of
``r * radians(1) * S`` for an exchange rate ``S``: at S = 29 Hz and r = 0.08 m
one degree per exchange is 0.0405 m/s, and at B = 650 N·s/m that one step
alone is 26 N — 2.6 times F_max, i.e. saturated. At S = 11 Hz the same step is
0.0154 m/s (10 N at B = 650). The *effective* damping of the displayed surface
therefore depends on the exchange rate (as the source notes), and a slowly
pressing finger sees either no damping (beta unchanged between exchanges) or
a saturating kick (beta moved by one degree). This model does not smooth that
away: :class:`ContactState` reports the spring and damping terms separately
(``spring_force_n``, ``damping_force_n``) and whether the sum saturated, and
:func:`velocity_step_m_per_s` gives the quantum for any exchange rate.

Edge cases of the estimate: the first beta after construction, :meth:`reset`
or a ``STOP`` has velocity 0; a beta whose arrival time is not later than the
reference one (two bytes read in the same chunk) keeps the previous velocity
and the older reference, so the next estimate spans both steps and no motion
is lost.
"""

from __future__ import annotations

import collections
import dataclasses
import functools
import math
from dataclasses import dataclass

import protocol
from protocol import FingerAngle, Force, PreContact, Status, StatusCode
from shared.spec import DEVICE

__all__ = [
    "CODINGS",
    "ContactModel",
    "ContactParams",
    "ContactState",
    "Surface",
    "surface_is_rigid",
    "local_rendering",
    "velocity_step_m_per_s",
]

#: The pre-contact codings: analog alpha (DECAFF-A), binary zone (DECAFF-B), or
#: DECAFF-A's alpha with the surface's K and B announced for haptic_pc's own
#: impedance loop (``local``; see the module docstring).
CODINGS = ("decaff-a", "decaff-b", "local")

#: Limits the menu, the CLI and the scene file all check against.
SURFACE_MIN_DEG = 0.0
SURFACE_MAX_DEG = float(protocol.BETA_MAX_DEG)
#: Largest stiffness K, N/m: 100 times the stiffest wall of the source's
#: experiments, and still a finite force at a full 180 deg penetration.
STIFFNESS_MAX_N_PER_M = 1e7
#: Largest damping B, N·s/m.
DAMPING_MAX_N_S_PER_M = 1e5
#: Largest F_max, N (a finger force display; the source's is 10 N).
F_MAX_MAX_N = 1000.0
#: Knuckle-to-fingertip length r, m: 1 cm (a child's finger segment) to 0.5 m (a tool).
FINGERTIP_LENGTH_MIN_M = 0.01
FINGERTIP_LENGTH_MAX_M = 0.5

#: haptic_pc's controller-mode reports, as the display names them.
MODE_NAMES = {
    StatusCode.MODE_FREE: "free",
    StatusCode.MODE_HOLD: "hold",
    StatusCode.MODE_FORCE: "force",
    StatusCode.MODE_SAFE: "safe",
}


def _real(name: str, value: object, lo: float, hi: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x) or not lo <= x <= hi:
        span = f"{lo:g}..{hi:g}" if math.isfinite(hi) else f">= {lo:g}"
        raise ValueError(f"{name} must be a finite number {span}, got {value!r}")
    return x


@dataclass(frozen=True, slots=True)
class Surface:
    """The virtual surface the user placed.

    Attributes:
        position_deg: where it stands in the finger's frame, 0..180 deg
            (0 = at the fully extended finger, 90 = half-way).
        stiffness_n_per_m: K at the fingertip, N/m, >= 0.
        damping_n_s_per_m: B at the fingertip, N·s/m, >= 0.
    """

    position_deg: float
    stiffness_n_per_m: float
    damping_n_s_per_m: float

    def __post_init__(self) -> None:
        _real("surface position (deg)", self.position_deg, SURFACE_MIN_DEG, SURFACE_MAX_DEG)
        _real("stiffness K (N/m)", self.stiffness_n_per_m, 0.0, STIFFNESS_MAX_N_PER_M)
        _real("damping B (N·s/m)", self.damping_n_s_per_m, 0.0, DAMPING_MAX_N_S_PER_M)


@dataclass(frozen=True, slots=True)
class ContactParams:
    """Device and coding parameters of the contact model.

    Attributes:
        f_max_n: the device's maximum fingertip force (100 % on the wire), N.
        fingertip_length_m: knuckle-to-fingertip length r, m.
        alpha_max_deg: largest pre-contact distance sent (1..50 deg; 50 = the
            wire's "nothing in range").
        zone_depth_deg: DECAFF-B bounding-zone depth ahead of the finger, deg
            (the source's alpha_star for DECAFF-B, 10 deg in its example); the
            least depth of the speed zone.
        coding: ``"decaff-a"`` (alpha codes) or ``"decaff-b"`` (zone codes).
        zone_rule: ``"speed"`` (the zone grows with the finger's step per
            exchange, default) or ``"fixed"`` (the source's), see
            :func:`protocol.zone_depth_deg`. haptic_pc's DECAFF-B must use the same.
        zone_brake_deg: the speed zone's braking term ``a * T**2`` (deg: the
            drum's braking deceleration times the exchange period squared, see
            :func:`protocol.braking_gap_deg`); 0 (default) leaves it out.
            haptic_pc's DECAFF-B must use the same (``DecaffB.zone_brake_deg(T)``):
            vr_pc sets it from the period haptic_pc announces in the handshake
            (:meth:`with_exchange_period`).
        announce_period_s: the surface class is re-announced at least this
            often, s (> 0).
        announce: send the surface-class announcements at all (False: a
            display that behaves as before them; haptic_pc then keeps the
            source's contact law).
    """

    f_max_n: float = DEVICE.f_max_n
    fingertip_length_m: float = DEVICE.fingertip_radius_m
    alpha_max_deg: int = DEVICE.alpha_max_deg
    zone_depth_deg: float = DEVICE.alpha_star_b_deg
    coding: str = "decaff-a"
    zone_rule: str = "speed"
    zone_brake_deg: float = 0.0
    announce_period_s: float = 1.0
    announce: bool = True

    def with_exchange_period(self, period_ms: int) -> ContactParams:
        """These parameters with the zone braking term for haptic_pc's announced period.

        ``a T**2`` with the device's drum deceleration (``DEVICE.zone_brake_deg``),
        the same whole-ms T haptic_pc's DECAFF-B uses, so both machines compute
        the same zone from the same betas.
        """
        return dataclasses.replace(self, zone_brake_deg=DEVICE.zone_brake_deg(period_ms))

    def __post_init__(self) -> None:
        if _real("F_max (N)", self.f_max_n, 0.0, F_MAX_MAX_N) <= 0:
            raise ValueError(f"F_max (N) must be > 0, got {self.f_max_n!r}")
        _real(
            "fingertip length (m)",
            self.fingertip_length_m,
            FINGERTIP_LENGTH_MIN_M,
            FINGERTIP_LENGTH_MAX_M,
        )
        a = self.alpha_max_deg
        if isinstance(a, bool) or not isinstance(a, int) or not 1 <= a <= protocol.ALPHA_MAX_DEG:
            raise ValueError(
                f"alpha_max (deg) must be a whole number 1..{protocol.ALPHA_MAX_DEG}, got {a!r}"
            )
        _real("zone depth (deg)", self.zone_depth_deg, 0.0, SURFACE_MAX_DEG)
        _real("zone braking term (deg)", self.zone_brake_deg, 0.0)
        if self.coding not in CODINGS:
            raise ValueError(f"coding must be one of {', '.join(CODINGS)}, got {self.coding!r}")
        if self.zone_rule not in protocol.ZONE_RULES:
            raise ValueError(
                f"zone rule must be one of {', '.join(protocol.ZONE_RULES)}, got {self.zone_rule!r}"
            )
        if _real("announce period (s)", self.announce_period_s, 0.0) <= 0:
            raise ValueError(f"announce period (s) must be > 0, got {self.announce_period_s!r}")


@dataclass(frozen=True, slots=True)
class ContactState:
    """Everything the model worked out for one received beta.

    Attributes:
        beta_deg: the received finger bend, whole degrees.
        t_s: its arrival time, s (the caller's clock).
        alpha_deg: ``s - beta`` capped at ``alpha_max`` (negative when penetrated).
        penetration_deg: ``max(0, beta - s)``, deg.
        penetration_m: the same at the fingertip, m.
        velocity_m_per_s: backward-difference fingertip velocity from the
            received betas (flexion positive), m/s.
        spring_force_n: ``K x``, N (0 out of contact).
        damping_force_n: ``B x'``, N (0 out of contact; may be negative).
        force_n: ``K x + B x'`` clamped to ``0..F_max``, N.
        force_percent: ``force_n`` as a percent of F_max (unrounded).
        saturated: the unclamped force exceeded F_max.
        command: the message sent back (``PreContact``, ``Force`` or a zone ``Status``).
        reply_byte: ``command`` encoded.
        rigid: the surface is rigid at wire resolution (:func:`surface_is_rigid`).
        zone_depth_deg: the DECAFF-B zone depth used for this beta, deg.
        announcement: a ``SURFACE_RIGID`` / ``SURFACE_SOFT`` byte to send right
            after the reply, or None (see the module docstring).
        impedance: the local coding's K and B announcement, sent right after
            ``announcement`` (b"" otherwise).
        notice: a one-line message for the log when the surface was just moved
            onto the finger, else "".
    """

    beta_deg: int
    t_s: float
    alpha_deg: float
    penetration_deg: float
    penetration_m: float
    velocity_m_per_s: float
    spring_force_n: float
    damping_force_n: float
    force_n: float
    force_percent: float
    saturated: bool
    command: PreContact | Force | Status
    reply_byte: int
    rigid: bool = False
    zone_depth_deg: float = 0.0
    announcement: int | None = None
    notice: str = ""
    impedance: bytes = b""

    @property
    def in_contact(self) -> bool:
        """The finger has penetrated the surface (beta > s)."""
        return self.penetration_deg > 0


def surface_is_rigid(stiffness_n_per_m: float, params: ContactParams | None = None) -> bool:
    """Whether a surface of stiffness K (N/m) is rigid at the wire's resolution.

    True when the force code the model would send at the first penetration the
    wire can express — one degree, the spring term alone — already rounds to
    100 % of F_max (``K * r * radians(1) >= 0.995 * F_max``). Damping is left
    out on purpose: it depends on the finger's speed, the class must not.
    """
    p = params if params is not None else ContactParams()
    f = stiffness_n_per_m * p.fingertip_length_m * math.radians(protocol.SWITCH_OVER_DEG)
    code = protocol.command_for_contact(-float(protocol.SWITCH_OVER_DEG), 100.0 * f / p.f_max_n)
    return isinstance(code, Force) and code.percent >= protocol.FORCE_MAX_PERCENT


@functools.lru_cache(maxsize=256)
def local_rendering(stiffness_n_per_m: float, damping_n_s_per_m: float, params: ContactParams):
    """What the local coding renders a surface of K (N/m) and B (N·s/m) as: the stability
    guard (:func:`shared.render_guard.guard`) on the announced (coded) K and B at the
    device's nominal loop (``DEVICE.control_period_s``, ``DEVICE.velocity_window``); a
    surface rigid at wire resolution is the drum's stop."""
    from shared.render_guard import guard

    k = protocol.impedance_value(
        protocol.impedance_level(stiffness_n_per_m, "stiffness"), "stiffness"
    )
    b = protocol.impedance_value(protocol.impedance_level(damping_n_s_per_m, "damping"), "damping")
    r = guard(
        k,
        b,
        DEVICE.control_period_s,
        velocity_window=DEVICE.velocity_window,
        rigid=surface_is_rigid(stiffness_n_per_m, params),
    )
    if r.rendered_as == "local" and r.changed:
        # what the guard chose, on the announcement's grid rounded down (toward the stable
        # side), so haptic_pc's own guard finds the announced surface stable as it is
        k_c, b_c = _coded_down(r.k_n_per_m, "stiffness"), _coded_down(r.b_n_s_per_m, "damping")
        r = dataclasses.replace(r, k_n_per_m=k_c, b_n_s_per_m=b_c)
    return r


def _coded_down(value: float, quantity: str) -> float:
    """The largest value the impedance announcement carries that is not above ``value``."""
    n = protocol.impedance_level(value, quantity)
    while n > 0 and protocol.impedance_value(n, quantity) > value:
        n -= 1
    return protocol.impedance_value(n, quantity)


def velocity_step_m_per_s(
    exchange_hz: float, fingertip_length_m: float = DEVICE.fingertip_radius_m
) -> float:
    """The velocity estimate's quantum: one whole degree per exchange, m/s.

    0.0405 m/s at 29 Hz and r = 0.08 m; multiply by B for the damping force
    one degree of motion between two exchanges produces (26 N at B = 650).
    """
    return fingertip_length_m * math.radians(1.0) * exchange_hz


def checked_report(beta_deg: int, t_s: float) -> float:
    """A display's input checked: ``beta_deg`` a whole degree in 0..180, ``t_s`` finite;
    returns ``t_s`` as a float. ValueError otherwise."""
    if isinstance(beta_deg, bool) or not isinstance(beta_deg, int):
        raise ValueError(f"beta_deg must be a whole number of degrees, got {beta_deg!r}")
    if not 0 <= beta_deg <= protocol.BETA_MAX_DEG:
        raise ValueError(f"beta_deg must be in 0..{protocol.BETA_MAX_DEG}, got {beta_deg}")
    t = float(t_s)
    if not math.isfinite(t):
        raise ValueError(f"t_s must be finite, got {t_s!r}")
    return t


class ContactModel:
    """Turns each received beta into the reply byte, remembering the last one.

    ``surface`` may be replaced at any time (the window's keys do it); the
    next beta uses the new one. Not thread-safe beyond that: one thread (the
    responder) calls :meth:`update` / :meth:`respond`.
    """

    def __init__(self, surface: Surface, params: ContactParams | None = None) -> None:
        self.surface = surface
        self.params = params if params is not None else ContactParams()
        #: The last state computed, or None before the first beta.
        self.last: ContactState | None = None
        #: haptic_pc's last reported controller mode (``"free"``, ...), or None.
        self.haptic_mode: str | None = None
        #: Bytes :meth:`respond` was given that were not betas (never acted on).
        self.invalid_bytes = 0
        self._ref: tuple[int, float] | None = None  # (beta, t) the velocity differences from
        self._velocity = 0.0
        self._betas: collections.deque[float] = collections.deque(maxlen=3)
        self._announced: tuple[object, float] | None = None  # (what, t) last announced
        self._surface_seen: Surface | None = None  # the surface the last beta used
        #: How many times a surface was moved onto the finger (see the module docstring).
        self.moved_onto_finger = 0

    def reset(self) -> None:
        """Forget the velocity and zone history and the last announcement.

        The next beta has velocity 0, the zone starts from its least depth, and
        the surface class is announced again with the next reply.
        """
        self._ref = None
        self._velocity = 0.0
        self._betas.clear()
        self._announced = None

    @property
    def rigid(self) -> bool:
        """The current surface is rigid at wire resolution (:func:`surface_is_rigid`), or
        (local coding) the guard holds it by the drum as a stop."""
        if self.params.coding == "local":
            return self.rendering.rendered_as == "stop"
        return surface_is_rigid(self.surface.stiffness_n_per_m, self.params)

    @property
    def rendering(self):
        """Local coding: what the guard renders the surface as
        (:class:`shared.render_guard.Rendering`, of the announced, coded K and B);
        None for the other codings (the display renders at the exchange)."""
        if self.params.coding != "local":
            return None
        s = self.surface
        return local_rendering(s.stiffness_n_per_m, s.damping_n_s_per_m, self.params)

    def _announcement(self, rigid: bool, t: float) -> int | None:
        if not self.params.announce:
            return None
        r = self.rendering
        what = (rigid, None if r is None else (r.k_n_per_m, r.b_n_s_per_m))
        last = self._announced
        if last is not None and last[0] == what and t - last[1] < self.params.announce_period_s:
            return None
        self._announced = (what, t)
        return int(StatusCode.SURFACE_RIGID if rigid else StatusCode.SURFACE_SOFT)

    # -- the model -----------------------------------------------------------

    def _estimate_velocity(self, beta_deg: int, t_s: float) -> float:
        r = self.params.fingertip_length_m
        if self._ref is None:
            self._ref = (beta_deg, t_s)
            self._velocity = 0.0
        else:
            ref_beta, ref_t = self._ref
            dt = t_s - ref_t
            if dt > 0:
                self._velocity = r * math.radians(beta_deg - ref_beta) / dt
                self._ref = (beta_deg, t_s)
            # dt <= 0: same read chunk; keep the old reference and velocity.
        return self._velocity

    def update(self, beta_deg: int, t_s: float) -> ContactState:
        """The contact state for finger angle ``beta_deg`` (whole deg) arriving at ``t_s`` (s)."""
        return self.compute(beta_deg, checked_report(beta_deg, t_s))

    def compute(self, beta_deg: float, t_s: float) -> ContactState:
        """The model itself, for any finite angle ``beta_deg`` (deg) at ``t_s`` (s).

        The wire only ever gives whole degrees (:meth:`update` checks that);
        an experiment may feed a finer angle here to measure what the byte's
        resolution costs (the accuracy sweep's fine wire).
        """
        t = float(t_s)
        if not (math.isfinite(beta_deg) and math.isfinite(t)):
            raise ValueError(f"beta_deg and t_s must be finite, got {beta_deg!r}, {t_s!r}")
        p, s = self.params, self.surface
        v = self._estimate_velocity(beta_deg, t)

        alpha = min(s.position_deg - beta_deg, float(p.alpha_max_deg))
        pen_deg = max(0.0, beta_deg - s.position_deg)
        pen_m = p.fingertip_length_m * math.radians(pen_deg)
        r = self.rendering
        k_n, b_n = (
            (s.stiffness_n_per_m, s.damping_n_s_per_m)
            if r is None
            else (r.k_n_per_m, r.b_n_s_per_m)
        )
        if pen_deg > 0:
            spring = k_n * pen_m
            damper = b_n * v
        else:
            spring = damper = 0.0
        raw = spring + damper
        force = min(max(raw, 0.0), p.f_max_n)
        percent = 100.0 * force / p.f_max_n

        command: PreContact | Force | Status = protocol.command_for_contact(alpha, percent)
        self._betas.append(beta_deg)
        zone = protocol.zone_depth_deg(
            p.zone_depth_deg, tuple(self._betas), p.zone_rule, brake_deg=p.zone_brake_deg
        )
        if p.coding == "decaff-b" and isinstance(command, PreContact):
            occupied = s.position_deg - beta_deg <= zone
            command = Status(StatusCode.ZONE_OCCUPIED if occupied else StatusCode.ZONE_EMPTY)
        rigid = self.rigid
        notice = ""
        seen, self._surface_seen = self._surface_seen, s
        if seen is not None and seen.position_deg != s.position_deg and self.last is not None:
            before = max(0.0, self.last.beta_deg - seen.position_deg)
            if pen_deg >= max(before, 0.0) + protocol.SWITCH_OVER_DEG:
                self.moved_onto_finger += 1
                notice = (
                    f"surface moved onto the finger: now {pen_deg:.1f} deg inside "
                    f"({seen.position_deg:g} -> {s.position_deg:g} deg); haptic_pc keeps "
                    "its latch until the finger leaves the surface"
                )

        state = ContactState(
            beta_deg=beta_deg,
            t_s=t,
            alpha_deg=alpha,
            penetration_deg=pen_deg,
            penetration_m=pen_m,
            velocity_m_per_s=v,
            spring_force_n=spring,
            damping_force_n=damper,
            force_n=force,
            force_percent=percent,
            saturated=raw > p.f_max_n,
            command=command,
            reply_byte=protocol.encode_command(command),
            rigid=rigid,
            zone_depth_deg=zone,
            announcement=(ann := self._announcement(rigid, t)),
            notice=notice,
            impedance=b""
            if ann is None or r is None
            else protocol.impedance_codes(r.k_n_per_m, r.b_n_s_per_m),
        )
        self.last = state
        return state

    # -- the wire ------------------------------------------------------------

    def handle_status(self, code: StatusCode) -> None:
        """Note haptic_pc's mode report (``MODE_*`` sets :attr:`haptic_mode`).

        Link control (``HELLO``, ``STOP``, keep-alives, codings) is not the
        model's: the connection (:class:`protocol.DisplayConnection`) decodes
        it, and its caller resets the model on ``STOP`` (:meth:`reset`).
        """
        if code in MODE_NAMES:
            self.haptic_mode = MODE_NAMES[code]

    def respond(self, beta_byte: int, t_s: float) -> int | None:
        """The reply byte to one beta byte (0..180); None for any other byte.

        For callers that feed betas alone (benches, unit tests). Bytes that are
        not betas are not decoded here (a lockstep peer that must honour the
        handshake, ``STOP`` and the modes is :class:`vr_pc.display_peer.DisplayPeer`);
        they are counted in :attr:`invalid_bytes` and never change the state.
        """
        msg = protocol.decode_report(beta_byte)
        if isinstance(msg, FingerAngle):
            return self.update(msg.beta_deg, t_s).reply_byte
        self.invalid_bytes += 1
        return None
