"""Control laws: what the drum should do this cycle, from the finger and the last command.

Rules of this module: pure. No clock (time comes in :class:`FingerState`), no
I/O, no device, no PWM and no safety — those wrap the output in
:mod:`haptic_pc.core`. Angles are degrees and velocities deg/s (the wire's and
the source's units); the two baselines that need physics convert to SI at the
fingertip (``x_m = r * radians(x_deg)``) and back.

Each controller sees two calls:

* :meth:`Controller.on_command` once per valid command received
  (``PreContact``, ``Force`` or a DECAFF-B zone ``Status``), with the
  :class:`ExchangeContext` of the exchange it answers — above all the beta the
  display machine saw when it computed the reply (``beta_sent_deg``), so a
  latch is placed where the surface really is, whatever the reply's delay;
* :meth:`Controller.output` once per control cycle, returning a
  :class:`ControlOutput`: a mode, the drum's target angle and a PWM duty.

The contact law (DECAFF-A and DECAFF-B; the source's eqs. 3.4–3.6 and
5.3–5.4, with the deviations named here):

The display announces the surface's class (``SURFACE_RIGID`` /
``SURFACE_SOFT``, :meth:`Controller.on_surface_class`): rigid when the force
code at the wire's first degree of penetration already saturates F_max
(:func:`vr_pc.contact_model.surface_is_rigid`, computed from K, r and F_max).

* **Rigid** — once latched, the drum holds ``gamma*`` by position control
  whatever force code arrives: 0 %, 100 % and everything between. The
  source's eq. 3.6 / 5.3 (PWM at ``0 < F < 100``) is *not* applied: on a
  rigid surface such a code comes only from a sub-degree press (the 1-deg
  rounding) or the damping term, and handing over to PWM there threw the
  finger out (4–7 N against a 1–3 N press) and made DECAFF-A oscillate by
  ~15 deg at S <= 11 Hz. The position servo *is* the rigid surface.
* **Soft** — once latched, any force code (0..100 %) is force control at
  ``Phi = F / 100``: at the surface the display sends 0 %, so the drum goes
  limp and lets the finger in, and inside the force follows F = K x + B x'
  computed by the display. The source switches at ``0 < F < 100`` only, and
  treats 0 % as "hold" (eq. 3.4): a soft surface then never lets the finger
  reach ``x > 0`` unless the position servo yields (about 8 N), so it felt
  rigid. **Outward stop:** in force mode the drum never pushes the finger out
  beyond ``gamma*``: when the drum (measured) is more than
  ``stop_tolerance_deg`` outside ``gamma*`` while pushing (F > 0), the drum
  becomes a position stop at ``gamma*`` (HOLD) until the servo has brought
  it back within a quarter of that tolerance, the display's force code falls
  to 0 % or a pre-contact code arrives (hysteresis, so the stop does not
  chatter at the relay rate). A soft surface cannot push past its own rest
  position. (A latch deeper than the true surface — DECAFF-B's entry error —
  leaves the finger held there with the display's ``K (gamma* - s)``; a
  stop is what the issue asks for, not a push back to ``s``.)
* **Unknown** (a display that never announces) — the source's law as
  before this change: HOLD at 0 % and 100 %, PWM at ``0 < F < 100``, with
  the ``hold_tolerance_deg`` rule below.

Controllers (source eq. numbers):

* :class:`DecaffA` — analog feed-forward, eqs. 3.2–3.6, latch released when
  alpha grows past alpha_star again.
* :class:`DecaffB` — binary feed-forward, eqs. 5.1–5.4 and 5.9 (half-sample
  correction, optional).
* :class:`Traditional` — the source's §4.2 baseline: drum follows 0–1 deg
  ahead of the finger, force control in contact.
* :class:`BrakingPulse` — traditional plus Salcudean & Vlaar's braking pulse
  (eq. 2.3) on the first contact sample.
* :class:`PassivityControlled` — traditional plus Hannaford & Ryu's passivity
  observer / controller (IEEE T-RA 2002).
"""

from __future__ import annotations

import abc
import enum
import math
from dataclasses import dataclass
from typing import ClassVar

from protocol import (
    ALPHA_MAX_DEG,
    PERIOD_MAX_MS,
    ZONE_RULES,
    Force,
    PreContact,
    Status,
    StatusCode,
    round_half_up,
    zone_depth_deg,
    zone_entry_latch_deg,
)
from shared.spec import DEVICE

__all__ = [
    "CONTROLLERS",
    "CONTROLLER_NAMES",
    "DRUM_BRAKE_DEG_S2",
    "BrakingPulse",
    "ControlMode",
    "ControlOutput",
    "Controller",
    "DecaffA",
    "DecaffB",
    "DecaffLocal",
    "DrumTracker",
    "LOCAL_RENDERING",
    "ExchangeContext",
    "FingerState",
    "PassivityControlled",
    "Traditional",
    "braking_reference_deg",
    "make_controller",
]


class ControlMode(enum.Enum):
    """What the drum is doing (also what the log and the display show)."""

    #: Position control, the drum leads the finger (free approach).
    FREE = "free"
    #: Position control, the drum held at a latched position (gamma*).
    HOLD = "hold"
    #: PWM force control at a duty.
    FORCE = "force"
    #: Safe state; set by :mod:`haptic_pc.safety`, never by a controller.
    SAFE = "safe"


@dataclass(frozen=True, slots=True)
class FingerState:
    """The finger this cycle.

    Attributes:
        t_s: time of the sample, s.
        beta_deg: finger bend (calibrated), deg, 0..180.
        beta_dot_deg_s: its rate, deg/s (flexion positive).
        drum_deg: the drum's measured position, deg (NaN when unknown).
    """

    t_s: float
    beta_deg: float
    beta_dot_deg_s: float = 0.0
    drum_deg: float = math.nan


@dataclass(frozen=True, slots=True)
class ExchangeContext:
    """What a received command refers to.

    Attributes:
        beta_sent_deg: the finger bend sent in the exchange this command
            answers (what the display machine saw), deg.
        beta_now_deg: the finger bend when the command arrived, deg.
        beta_dot_deg_s: finger rate when the command arrived, deg/s.
        exchange_period_s: T, the time between exchanges, s.
        sent_betas_deg: the last (up to three) whole-degree betas sent, oldest
            first, ending with ``beta_sent_deg`` — what DECAFF-B's speed zone
            is computed from on both machines.
        alpha_exact_deg: the display's unrounded alpha for a pre-contact
            command, deg, when a hypothetical finer wire carries it (set by an
            experiment's ``HapticCore.refine_context`` hook); None on the real
            wire, where alpha is the command's whole degrees.
    """

    beta_sent_deg: float
    beta_now_deg: float
    beta_dot_deg_s: float
    exchange_period_s: float
    sent_betas_deg: tuple[float, ...] = ()
    alpha_exact_deg: float | None = None


@dataclass(frozen=True, slots=True)
class ControlOutput:
    """One cycle's control decision.

    Attributes:
        mode: FREE / HOLD (position control) or FORCE (PWM).
        drum_target_deg: the drum's position set-point gamma, deg (kept in
            FORCE mode so a switch back has a defined target).
        duty: PWM duty Phi in 0..1 (eq. 3.8; 0 unless mode is FORCE).
    """

    mode: ControlMode
    drum_target_deg: float
    duty: float = 0.0


class Controller(abc.ABC):
    """A control law (see the module docstring for the call protocol)."""

    name: ClassVar[str] = "abstract"
    #: Whether the law needs DECAFF-B's zone codes from the display machine.
    coding: ClassVar[str] = "decaff-a"
    #: The pre-contact coding announced to vr_pc in the handshake (None: the law
    #: uses force codes only and works with either coding).
    needs_coding: ClassVar[str | None] = "decaff-a"

    @abc.abstractmethod
    def reset(self) -> None:
        """Forget every latch and the last command (start, or after the safe state)."""

    def announced_period_ms(self, exchange_period_s: float) -> int | None:
        """The exchange period to announce in the handshake, whole ms, or None.

        Only a law whose display-side rule needs T announces it (DECAFF-B's
        zone braking term); every other law keeps the handshake as it was.
        """
        return None

    @abc.abstractmethod
    def on_command(self, msg: PreContact | Force | Status, ctx: ExchangeContext) -> None:
        """Take in one valid command."""

    @abc.abstractmethod
    def output(self, finger: FingerState) -> ControlOutput:
        """This cycle's mode, drum target and duty."""

    #: The display's announced surface class: None (never announced), "rigid" or "soft".
    surface_class: str | None = None

    def take_notes(self) -> list[str]:
        """Operator messages the law left since the last call (for the log)."""
        notes = getattr(self, "notes", None)
        if not notes:
            return []
        out = list(notes)
        notes.clear()
        return out

    def on_surface_class(self, rigid: bool) -> None:
        """Take in a ``SURFACE_RIGID`` / ``SURFACE_SOFT`` announcement.

        Kept across :meth:`reset`: it describes the display's surface, not a latch.
        """
        self.surface_class = "rigid" if rigid else "soft"

    @property
    def in_contact(self) -> bool:
        """The latest command says the finger is inside a surface (force code > 0)."""
        return False

    @property
    def outside_surfaces(self) -> bool:
        """The latest command says the finger is clear of every surface.

        True after a pre-contact code (alpha, or a DECAFF-B zone code); False
        before any command and after a force code. The safe start waits for it.
        """
        return False


#: The modelled drum's braking deceleration, deg/s²: its force limit F_max = 10 N on its
#: 0.05 kg effective mass at the 0.08 m fingertip radius (200 m/s², 2500 rad/s²;
#: ``DEVICE.drum_brake_deg_s2``). A real drum's is measured; a smaller value only brakes
#: earlier.
DRUM_BRAKE_DEG_S2 = DEVICE.drum_brake_deg_s2


class DrumTracker:
    """The drum's speed from its measured position, deg/s (backward difference)."""

    def __init__(self) -> None:
        self._last: tuple[float, float] | None = None
        self.velocity_deg_s = 0.0

    def update(self, t_s: float, drum_deg: float) -> float:
        if not math.isfinite(drum_deg):
            self._last = None
            self.velocity_deg_s = 0.0
            return 0.0
        if self._last is not None and t_s > self._last[0]:
            self.velocity_deg_s = (drum_deg - self._last[1]) / (t_s - self._last[0])
        self._last = (t_s, drum_deg)
        return self.velocity_deg_s


def braking_reference_deg(
    target_deg: float, drum_deg: float, drum_deg_s: float, brake_deg_s2: float
) -> float:
    """The position servo's reference that stops the drum on ``target_deg`` instead of past it.

    A position servo limited to F_max accelerates the drum toward a far target
    until the spring term no longer dominates its damping, which for a target
    tens of degrees away is far too late: the drum (a mass on a force limit,
    at most ``brake_deg_s2`` of deceleration) runs past the target by up to
    ``v**2 / (2 a)`` and has to come back. When the drum moves toward the
    target and is within its stopping distance of it, the reference is the
    drum's own position: the servo's damping then brakes with all it has
    (time-optimal within the force limit). Otherwise the target itself.
    Unknown drum position (NaN): the target.

    In free motion the target moves with the finger, and the test still uses
    the drum's absolute speed, on purpose: the free target is where a zone
    entry may latch, so the drum keeps to where it could still stop on it —
    about ``v**2 / (2 a)`` behind it (14 deg at 2000 deg/s, less than the
    speed zone's lead at every S up to there). Judged on the speed relative
    to the moving target instead, the drum closes up at the finger's speed and
    the 2000 deg/s, 100 Hz error went back from +12.9 to +44 deg (measured).
    """
    if not (math.isfinite(drum_deg) and brake_deg_s2 > 0.0):
        return target_deg
    ahead = target_deg - drum_deg
    if ahead * drum_deg_s <= 0.0:
        return target_deg
    if abs(ahead) <= drum_deg_s * drum_deg_s / (2.0 * brake_deg_s2):
        return drum_deg
    return target_deg


def _check_deg(name: str, value: float, lo: float, hi: float) -> float:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and lo <= value <= hi):
        raise ValueError(f"{name} must be in {lo:g}..{hi:g} deg, got {value!r}")
    return float(value)


class _LastCommand:
    """Bookkeeping shared by all laws: the latest command's kind."""

    def __init__(self) -> None:
        self.force: int | None = None
        self.precontact_seen = False
        self.any = False

    def note(self, msg: object) -> None:
        self.any = True
        if isinstance(msg, Force):
            self.force = msg.percent
            self.precontact_seen = False
        else:
            self.force = None
            self.precontact_seen = True


class _ContactLaw:
    """The rigid / soft contact law shared by DECAFF-A and DECAFF-B (module docstring)."""

    surface_class: str | None
    latched_deg: float | None
    stop_tolerance_deg: float
    _stop_engaged: bool

    def _contact_output(self, f: int, finger: FingerState) -> ControlOutput:
        g = self.latched_deg
        assert g is not None
        if self.surface_class == "rigid":
            return ControlOutput(ControlMode.HOLD, g)
        drum = finger.drum_deg if math.isfinite(finger.drum_deg) else finger.beta_deg
        if self._stop_engaged and f > 0 and drum < g - self.stop_tolerance_deg / 4:
            return ControlOutput(ControlMode.HOLD, g)
        self._stop_engaged = False
        if f > 0 and drum < g - self.stop_tolerance_deg:
            self._stop_engaged = True  # the drum would push the finger out past gamma*
            return ControlOutput(ControlMode.HOLD, g)
        return ControlOutput(ControlMode.FORCE, g, f / 100.0)


class DecaffA(_ContactLaw, Controller):
    """DECAFF-A, analog feed-forward (source eqs. 3.2–3.6).

    * ``alpha > alpha_star``: free approach, ``gamma = beta + alpha`` (eq. 3.2)
      — the surface position. Beta is the one the display machine saw
      (``beta_sent_deg``) when ``use_sent_beta`` (default): then gamma is the
      surface itself, up to the wire's 1-deg rounding, however far the finger
      moved while the reply was on its way; the source's literal ``beta(t)``
      is ``use_sent_beta=False``. With nothing in range (``alpha >=
      alpha_max``) the drum tracks the current beta: ``gamma = beta(t) +
      alpha_max``.
    * The first command with ``alpha <= alpha_star`` latches
      ``gamma* = beta + alpha`` (eq. 3.3); while alpha stays ``<= alpha_star``
      the drum holds gamma* (eq. 3.4), also in rigid contact ``F >= 100 %``
      (eq. 3.5) and at ``F = 0 %`` (the last degree before the surface).
    * ``0 < F < 100``: force control, ``Phi = F / 100`` (eqs. 3.6, 3.8).
    * When alpha grows past alpha_star again the latch is released (back to
      eq. 3.2). A force code with no latch after a pre-contact code (the
      finger crossed alpha* and the surface within one exchange) latches where
      that code placed the surface, ``beta_ref + alpha``: information that
      places the wall, never the finger's beta at the moment the force code
      came. With no pre-contact code since the reset (the finger was already
      inside when the first command came: at start-up, or after the link
      recovered mid-press, while the safe start keeps the motor off) it holds
      the drum at ``beta_sent`` *provisionally*: the finger's place, not the
      surface's. The next pre-contact code replaces it with a
      latch from that fresh exchange (eq. 3.3), so a press interrupted by a
      link fault never leaves the surface latched inside itself (a tap that
      rests exactly at alpha* would otherwise never release it).
    * ``F = 0 %`` is position control (the last degree before the surface)
      only while the finger is within ``hold_tolerance_deg`` of gamma*. Deep
      in a soft surface, ``F = 0 %`` means the display's damping cancels its
      spring while the finger backs out; holding gamma* there would drive the
      finger out at the servo's full force, so it is force control at 0 %.
      (The source does not distinguish the two cases.)
    * With an announced surface class, the contact law of the module
      docstring replaces the three rules above once latched.
    * A surface moved while latched (the display's alpha now places it
      elsewhere) keeps the latch until alpha grows past alpha_star (eq. 3.4):
      re-latching on ``beta_sent + alpha`` is not safe, because a reply
      delayed past the next report is paired with the newer beta and would
      look like a moved surface.
    """

    name = "decaff-a"

    def __init__(
        self,
        alpha_star_deg: float = DEVICE.alpha_star_a_deg,
        alpha_max_deg: float = ALPHA_MAX_DEG,
        *,
        use_sent_beta: bool = True,
        hold_tolerance_deg: float = 1.0,
        stop_tolerance_deg: float = 0.5,
    ) -> None:
        self.alpha_max_deg = _check_deg("alpha_max", alpha_max_deg, 1.0, ALPHA_MAX_DEG)
        self.alpha_star_deg = _check_deg("alpha_star", alpha_star_deg, 0.0, self.alpha_max_deg)
        self.use_sent_beta = use_sent_beta
        self.hold_tolerance_deg = _check_deg("hold_tolerance", hold_tolerance_deg, 0.0, 180.0)
        self.stop_tolerance_deg = _check_deg("stop_tolerance", stop_tolerance_deg, 0.0, 180.0)
        self.notes: list[str] = []
        self.reset()

    def reset(self) -> None:
        self.latched_deg: float | None = None
        #: the latch came from a force code (the finger's place), not from alpha
        self.provisional = False
        self._alpha: float | None = None
        self._beta_ref = 0.0
        self._last = _LastCommand()
        self._stop_engaged = False

    @property
    def in_contact(self) -> bool:
        return bool(self._last.force)

    @property
    def outside_surfaces(self) -> bool:
        return self._last.precontact_seen

    def on_command(self, msg: PreContact | Force | Status, ctx: ExchangeContext) -> None:
        if isinstance(msg, Status):
            return  # zone codes mean nothing to DECAFF-A; other codes are not commands
        beta = ctx.beta_sent_deg if self.use_sent_beta else ctx.beta_now_deg
        self._last.note(msg)
        if isinstance(msg, PreContact):
            self._stop_engaged = False
            a = float(msg.alpha_deg)
            if ctx.alpha_exact_deg is not None:  # a finer wire (experiments)
                a = min(ctx.alpha_exact_deg, float(self.alpha_max_deg))
            if self.provisional:
                self.latched_deg, self.provisional = None, False
            if a > self.alpha_star_deg:
                self.latched_deg = None  # eq. 3.2 (and the latch release)
            elif self.latched_deg is None:
                self.latched_deg = beta + a  # eq. 3.3: alpha(t) <= a*, alpha(t-1) > a*
            self._alpha = a
            self._beta_ref = beta
        elif isinstance(msg, Force) and self.latched_deg is None:
            if self._alpha is not None and self._alpha < self.alpha_max_deg:
                # the finger got in within one exchange (alpha was still > alpha*): the
                # wall is where the last pre-contact code placed it, never the finger's
                # place at the moment the force code came (that put it inside itself)
                self.latched_deg = self._beta_ref + self._alpha
            else:
                # no alpha since the reset (start-up, a recovery mid-press: the safe start
                # holds the motor off until a pre-contact code replaces this)
                self.latched_deg, self.provisional = beta, True

    def output(self, finger: FingerState) -> ControlOutput:
        f = self._last.force
        if f is not None and self.latched_deg is not None and self.surface_class is not None:
            return self._contact_output(f, finger)
        if f is not None and 0 < f < 100:
            target = self.latched_deg if self.latched_deg is not None else finger.beta_deg
            return ControlOutput(ControlMode.FORCE, target, f / 100.0)
        if self.latched_deg is not None:
            if f == 0 and finger.beta_deg > self.latched_deg + self.hold_tolerance_deg:
                return ControlOutput(ControlMode.FORCE, self.latched_deg, 0.0)
            return ControlOutput(ControlMode.HOLD, self.latched_deg)
        a = self._alpha
        if a is None or a >= self.alpha_max_deg:
            return ControlOutput(ControlMode.FREE, finger.beta_deg + self.alpha_max_deg)
        beta = self._beta_ref if self.use_sent_beta else finger.beta_deg
        return ControlOutput(ControlMode.FREE, beta + a)


class DecaffLocal(DecaffA):
    """DECAFF-A with the local impedance rendering (the ``local`` coding).

    The pre-contact law is DECAFF-A's (alpha codes, the latch ``gamma* = beta
    + alpha``). The display also announces the surface's K and B
    (``protocol.impedance_codes``, with its class); once latched on a soft
    surface the device renders it itself, every control cycle::

        F = K x + B x',   x = r * radians(beta - gamma*) > 0

    from its own beta and beta' (the core's backward difference over
    ``velocity_window`` cycles), duty ``Phi = F / F_max`` clipped to 0..1. So
    the rate that limits what renders is the device's loop, not the exchange.
    Before the finger reaches ``gamma*`` the drum waits there as a stop
    (HOLD); within ``stop_tolerance_deg`` of it the drum yields to the law;
    the outward stop of the shared contact law applies (the drum never pushes
    the finger out past ``gamma*``).

    The stability guard (:func:`shared.render_guard.guard`, this loop's period
    and velocity window) decides what is rendered: the announced surface, the
    nearest stable one, or the drum as a stop; said once in :attr:`notes`
    (and kept in :attr:`rendering`). A rigid class is a stop as in DECAFF-A.

    The display's force code stays the fallback (no K and B announced yet:
    DECAFF-A's law) and the check: each force code is compared with this law
    evaluated as the display does (whole-degree betas sent, their difference
    over T); a disagreement beyond :meth:`check_bound_percent` is counted in
    :attr:`disagreements` and the first one noted.
    """

    name = "decaff-a-local"
    coding = "local"
    needs_coding = "local"

    def __init__(
        self,
        alpha_star_deg: float = DEVICE.alpha_star_a_deg,
        alpha_max_deg: float = ALPHA_MAX_DEG,
        *,
        control_period_s: float = DEVICE.control_period_s,
        velocity_window: int = DEVICE.velocity_window,
        fingertip_length_m: float = DEVICE.fingertip_radius_m,
        f_max_n: float = DEVICE.f_max_n,
        **options: object,
    ) -> None:
        for name, v in (
            ("control_period_s", control_period_s),
            ("fingertip_length_m", fingertip_length_m),
            ("f_max_n", f_max_n),
        ):
            if isinstance(v, bool) or not (
                isinstance(v, (int, float)) and math.isfinite(v) and v > 0
            ):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if isinstance(velocity_window, bool) or not (
            isinstance(velocity_window, int) and velocity_window >= 1
        ):
            raise ValueError(
                f"velocity_window must be a whole number >= 1, got {velocity_window!r}"
            )
        self.control_period_s = float(control_period_s)
        self.velocity_window = velocity_window
        self.fingertip_length_m = float(fingertip_length_m)
        self.f_max_n = float(f_max_n)
        #: the announced surface (coded K, B) and what the guard renders it as
        self.impedance: tuple[float, float] | None = None
        self.rendering = None
        #: force codes that disagreed with the local law beyond the bound
        self.disagreements = 0
        self.checks = 0
        super().__init__(alpha_star_deg, alpha_max_deg, **options)  # type: ignore[arg-type]

    def on_impedance(self, stiffness_n_per_m: float, damping_n_s_per_m: float) -> None:
        """Take in the display's K (N/m) and B (N·s/m) announcement (kept across reset)."""
        new = (float(stiffness_n_per_m), float(damping_n_s_per_m))
        if new == self.impedance and self.rendering is not None:
            return
        self.impedance = new
        self._rerender()

    def on_surface_class(self, rigid: bool) -> None:
        before = self.surface_class
        super().on_surface_class(rigid)
        if self.surface_class != before and self.impedance is not None:
            self._rerender()

    def _rerender(self) -> None:
        from shared.render_guard import guard

        k, b = self.impedance  # type: ignore[misc]
        r = guard(
            k,
            b,
            self.control_period_s,
            velocity_window=self.velocity_window,
            rigid=self.surface_class == "rigid",
        )
        if self.rendering is None or r != self.rendering:
            self.rendering = r
            self.notes.append(f"rendering: {r.line()}")

    def _local_duty(self, beta_deg: float, beta_dot_deg_s: float) -> float:
        r = self.rendering
        assert r is not None and self.latched_deg is not None
        x = self.fingertip_length_m * math.radians(beta_deg - self.latched_deg)
        if x <= 0.0:
            return 0.0
        v = self.fingertip_length_m * math.radians(beta_dot_deg_s)
        f = r.k_n_per_m * x + r.b_n_s_per_m * v
        if not math.isfinite(f):  # a non-finite rate: no force (the core's checks see why)
            return 0.0
        return min(max(f / self.f_max_n, 0.0), 1.0)

    def check_bound_percent(self) -> float:
        """How far (percent of F_max) a display's force code may differ from the local law.

        The display's surface is where its own K acts and the latch is the
        wire's whole degree of it (up to 1 deg apart), its K and B carried
        within 1.2 % by the announcement, the code rounded to 1 %: the bound
        is the spring of one degree, 5 % of the force, plus 2 points.
        """
        r = self.rendering
        k = r.k_n_per_m if r is not None else 0.0
        return 100.0 * k * self.fingertip_length_m * math.radians(1.0) / self.f_max_n + 2.0

    def on_command(self, msg: PreContact | Force | Status, ctx: ExchangeContext) -> None:
        super().on_command(msg, ctx)
        r = self.rendering
        if not (isinstance(msg, Force) and r is not None and r.rendered_as == "local"):
            return
        if self.latched_deg is None or self.provisional or self.surface_class != "soft":
            return
        betas = ctx.sent_betas_deg or (ctx.beta_sent_deg,)
        t = max(ctx.exchange_period_s, 1e-9)
        step = betas[-1] - betas[-2] if len(betas) >= 2 else 0.0
        rad = self.fingertip_length_m * math.pi / 180.0
        x = rad * (ctx.beta_sent_deg - self.latched_deg)
        f = r.k_n_per_m * x + r.b_n_s_per_m * rad * step / t if x > 0 else 0.0
        want = 100.0 * min(max(f / self.f_max_n, 0.0), 1.0)
        self.checks += 1
        bound = self.check_bound_percent() + 0.05 * want
        if abs(msg.percent - want) > bound:
            self.disagreements += 1
            if self.disagreements == 1:
                self.notes.append(
                    f"check: the display's force {msg.percent} % differs from the local "
                    f"law's {want:.1f} % at beta {ctx.beta_sent_deg:g} deg by more than "
                    f"{bound:.1f} % (counted from now on, this note once)"
                )

    def output(self, finger: FingerState) -> ControlOutput:
        r = self.rendering
        g = self.latched_deg
        if r is None or g is None or self.provisional or self.surface_class != "soft":
            return super().output(finger)
        if r.rendered_as == "stop":
            return ControlOutput(ControlMode.HOLD, g)
        if finger.beta_deg < g - self.stop_tolerance_deg:
            return ControlOutput(ControlMode.HOLD, g)  # the drum waits at the surface
        duty = self._local_duty(finger.beta_deg, finger.beta_dot_deg_s)
        drum = finger.drum_deg if math.isfinite(finger.drum_deg) else finger.beta_deg
        if self._stop_engaged and duty > 0 and drum < g - self.stop_tolerance_deg / 4:
            return ControlOutput(ControlMode.HOLD, g)
        self._stop_engaged = False
        if duty > 0 and drum < g - self.stop_tolerance_deg:
            self._stop_engaged = True  # the drum would push the finger out past gamma*
            return ControlOutput(ControlMode.HOLD, g)
        return ControlOutput(ControlMode.FORCE, g, duty)


class DecaffB(_ContactLaw, Controller):
    """DECAFF-B, binary feed-forward (source eqs. 5.1–5.4, 5.9).

    * Zone empty: ``gamma = beta + alpha_max`` (eq. 5.1), tracking the
      current beta.
    * On entry (empty -> occupied): latch
      ``gamma* = beta + alpha_star - beta' * T / 2`` (eq. 5.9) with
      ``half_sample_correction`` (default), else ``beta + alpha_star``
      (eq. 5.2). ``beta`` is the one the display saw, ``beta'`` the finger
      rate when the code arrived, ``T`` the exchange period. The finger
      enters the zone some time in the sample period before the code, so the
      uncorrected latch is up to ``beta' * T`` too deep (eq. 5.5); the
      correction centres that error, halving its worst case.
    * Hold gamma* while the zone stays occupied at 0 % or 100 % force
      (eq. 5.4); PWM at ``Phi = F / 100`` for ``0 < F < 100`` (eq. 5.3).
    * An analog alpha code (a DECAFF-A display) counts as occupied when
      ``alpha <= alpha_star``.
    * ``F = 0 %`` with the finger more than ``hold_tolerance_deg`` past
      gamma* is force control at 0 %, as in :class:`DecaffA`.
    * With an announced surface class, the contact law of the module
      docstring replaces the two rules above once latched.
    * ``zone_rule="speed"`` (default): the display's zone grows with the
      finger's step per exchange (:func:`protocol.zone_depth_deg`, evaluated
      here on the betas this side sent, so both machines agree exactly), and
      the entry latches at the middle of the interval the entry leaves for
      the surface (:func:`protocol.zone_entry_latch_deg`), which for a
      fixed zone is eq. 5.9 with ``beta' T`` in whole degrees. Bound: within
      ``beta' T / 2 + 1`` deg of the surface at constant speed, at any speed
      (for a finger still accelerating across the entry: half the entry
      interval, which the zone's growth between the two betas widens).
      In free motion the drum then waits at the zone's far edge,
      ``gamma = beta(t) + min(depth, alpha_max)`` instead of eq. 5.1's
      ``beta + alpha_max``: the entry then needs a short move back (about
      half a step) instead of a ``alpha_max - alpha_star`` swing that a fast
      finger outruns. The depth is at least twice the step per exchange, so
      the drum stays ahead of the finger.
      ``zone_rule="fixed"`` is the source's zone, latch and eq. 5.1 above
      (the display must use the same rule).
    * The drum stops on its target (``drum_brake_deg_s2``, default
      :data:`DRUM_BRAKE_DEG_S2`, 0 = off): in free motion and hold the servo's
      reference is :func:`braking_reference_deg` of the law's target and
      the measured drum. Without it a latch tens of degrees from a drum
      moving at the finger's speed sent the force-limited servo to ~4700
      deg/s and 30-60 deg past the latch (a drum already at the surface
      stops a 2000 deg/s finger within 1.4 deg: the finger's momentum was
      never the limit). Not in the source (its finger was slower).
    * ``zone_braking=True`` (default) adds the drum's braking gap ``v**2 / a``
      to the speed zone (:func:`protocol.braking_gap_deg`, the ``brake_deg``
      of :meth:`zone_brake_deg`, ``a = DEVICE.drum_brake_deg_s2``): the
      surface is then known early enough for the drum to stop from the
      finger's speed. It matters only where ``beta' > a T`` (above 1432 deg/s
      at 100 Hz, never at S <= 29 Hz). The display must use the same
      ``ContactParams.zone_brake_deg``, so it must know T: haptic_pc announces
      its period in whole ms in the handshake (:meth:`announced_period_ms`,
      ``protocol.period_codes``, 1..95 ms) and both sides use that whole-ms T;
      above 95 ms (S < 10.5 Hz) nothing is announced and the term is 0 on
      both sides (the plain speed zone). The lockstep builder wires both.
    * Soft surfaces: the entry's latch is a guess within the zone interval,
      so on a soft surface the first force code re-latches ``gamma* =
      beta_sent`` (the real surface, within the wire's last degree; the
      outward stop is there), and a finger that reaches a latch that fell
      short (still zone codes, finger within ``stop_tolerance_deg`` of
      ``gamma*``) is let through at 0 % force until the display reports
      contact.
    """

    name = "decaff-b"
    coding = "decaff-b"
    needs_coding = "decaff-b"

    def __init__(
        self,
        alpha_star_deg: float = DEVICE.alpha_star_b_deg,
        alpha_max_deg: float = ALPHA_MAX_DEG,
        *,
        half_sample_correction: bool = True,
        hold_tolerance_deg: float = 1.0,
        stop_tolerance_deg: float = 0.5,
        zone_rule: str = "speed",
        drum_brake_deg_s2: float = DRUM_BRAKE_DEG_S2,
        zone_braking: bool = True,
    ) -> None:
        if isinstance(drum_brake_deg_s2, bool) or not (
            isinstance(drum_brake_deg_s2, (int, float))
            and math.isfinite(drum_brake_deg_s2)
            and drum_brake_deg_s2 >= 0.0
        ):
            raise ValueError(
                f"drum_brake_deg_s2 must be a finite number >= 0, got {drum_brake_deg_s2!r}"
            )
        self.drum_brake_deg_s2 = float(drum_brake_deg_s2)
        self.zone_braking = bool(zone_braking)
        self.alpha_max_deg = _check_deg("alpha_max", alpha_max_deg, 1.0, ALPHA_MAX_DEG)
        self.alpha_star_deg = _check_deg("alpha_star", alpha_star_deg, 0.0, self.alpha_max_deg)
        self.half_sample_correction = half_sample_correction
        self.hold_tolerance_deg = _check_deg("hold_tolerance", hold_tolerance_deg, 0.0, 180.0)
        self.stop_tolerance_deg = _check_deg("stop_tolerance", stop_tolerance_deg, 0.0, 180.0)
        if zone_rule not in ZONE_RULES:
            raise ValueError(f"zone_rule must be one of {', '.join(ZONE_RULES)}, got {zone_rule!r}")
        self.zone_rule = zone_rule
        self.reset()

    def reset(self) -> None:
        self.latched_deg: float | None = None
        self.occupied = False
        self._free_lead_deg = self.alpha_max_deg
        self._last = _LastCommand()
        self._stop_engaged = False
        self._drum_track = DrumTracker()

    @property
    def in_contact(self) -> bool:
        return bool(self._last.force)

    @property
    def outside_surfaces(self) -> bool:
        return self._last.precontact_seen

    def announced_period_ms(self, exchange_period_s: float) -> int | None:
        """T in whole ms (1..95) when the zone's braking term needs the display to know it."""
        if self.zone_rule != "speed" or not self.zone_braking:
            return None
        if not (math.isfinite(exchange_period_s) and exchange_period_s > 0.0):
            return None
        ms = round_half_up(exchange_period_s * 1000.0)
        return ms if 1 <= ms <= PERIOD_MAX_MS else None

    def zone_brake_deg(self, exchange_period_s: float) -> float:
        """The speed zone's braking term ``a * T**2`` (deg) for an exchange period (s).

        ``a`` is the device's drum deceleration (``DEVICE.drum_brake_deg_s2``)
        and T the period as the handshake announces it (whole ms,
        :meth:`announced_period_ms`), so the display computes the same value
        (``ContactParams.zone_brake_deg``). 0 without ``zone_braking`` or when
        the period cannot be announced (the plain speed zone on both sides).
        """
        ms = self.announced_period_ms(exchange_period_s)
        if ms is None:
            return 0.0
        return DEVICE.zone_brake_deg(ms)

    def _latch(self, ctx: ExchangeContext) -> float:
        if self.zone_rule == "speed":
            betas = ctx.sent_betas_deg or (ctx.beta_sent_deg,)
            brake = self.zone_brake_deg(ctx.exchange_period_s)
            return zone_entry_latch_deg(self.alpha_star_deg, betas, "speed", brake_deg=brake)
        g = ctx.beta_sent_deg + self.alpha_star_deg
        if self.half_sample_correction:
            g -= ctx.beta_dot_deg_s * ctx.exchange_period_s / 2.0
        return g

    def on_command(self, msg: PreContact | Force | Status, ctx: ExchangeContext) -> None:
        if isinstance(msg, Status):
            if msg.code is StatusCode.ZONE_EMPTY:
                occupied = False
            elif msg.code is StatusCode.ZONE_OCCUPIED:
                occupied = True
            else:
                return
        elif isinstance(msg, PreContact):
            occupied = msg.alpha_deg <= self.alpha_star_deg
        else:
            first = self._last.force is None
            self._last.note(msg)
            self.occupied = True
            if self.latched_deg is None or (first and self.surface_class == "soft"):
                # soft: the surface is where the first force code says (within the
                # wire's last degree), not where the zone entry guessed it
                self.latched_deg = ctx.beta_sent_deg
            return
        self._last.note(msg)
        self._stop_engaged = False
        if self.zone_rule == "speed":
            betas = ctx.sent_betas_deg or (ctx.beta_sent_deg,)
            brake = self.zone_brake_deg(ctx.exchange_period_s)
            depth = zone_depth_deg(self.alpha_star_deg, betas, "speed", brake_deg=brake)
            self._free_lead_deg = min(self.alpha_max_deg, depth)
        if not occupied:
            self.latched_deg = None
        elif not self.occupied or self.latched_deg is None:
            self.latched_deg = self._latch(ctx)
        self.occupied = occupied

    def output(self, finger: FingerState) -> ControlOutput:
        out = self._law_output(finger)
        drum_v = self._drum_track.update(finger.t_s, finger.drum_deg)
        if self.drum_brake_deg_s2 > 0.0 and out.mode in (ControlMode.FREE, ControlMode.HOLD):
            target = braking_reference_deg(
                out.drum_target_deg, finger.drum_deg, drum_v, self.drum_brake_deg_s2
            )
            return ControlOutput(out.mode, target, out.duty)
        return out

    def _law_output(self, finger: FingerState) -> ControlOutput:
        if not self.occupied or self.latched_deg is None:
            return ControlOutput(ControlMode.FREE, finger.beta_deg + self._free_lead_deg)
        f = self._last.force
        if f is not None and self.surface_class is not None:
            return self._contact_output(f, finger)
        if (
            f is None
            and self.surface_class == "soft"
            and (finger.beta_deg >= self.latched_deg - self.stop_tolerance_deg)
        ):
            # the entry's latch fell short of a soft surface: the finger on the drum
            # is let through at zero force until the display reports contact
            return ControlOutput(ControlMode.FORCE, self.latched_deg, 0.0)
        if f is not None and 0 < f < 100:
            return ControlOutput(ControlMode.FORCE, self.latched_deg, f / 100.0)
        if f == 0 and finger.beta_deg > self.latched_deg + self.hold_tolerance_deg:
            return ControlOutput(ControlMode.FORCE, self.latched_deg, 0.0)
        return ControlOutput(ControlMode.HOLD, self.latched_deg)


class Traditional(Controller):
    """The baseline (source §4.2): an actuator coupled to the finger.

    Free motion: position control ``gamma = beta + lead`` (0..1 deg ahead),
    standing in for the physical coupling. In contact (force code > 0):
    force control at ``Phi = F / 100``, F computed by the display machine
    from the penetration. No pre-contact information is used.
    """

    name = "traditional"
    needs_coding = None

    def __init__(self, lead_deg: float = 0.5) -> None:
        self.lead_deg = _check_deg("lead", lead_deg, 0.0, 1.0)
        self.reset()

    def reset(self) -> None:
        self._last = _LastCommand()

    @property
    def in_contact(self) -> bool:
        return bool(self._last.force)

    @property
    def outside_surfaces(self) -> bool:
        return self._last.precontact_seen

    def on_command(self, msg: PreContact | Force | Status, ctx: ExchangeContext) -> None:
        if isinstance(msg, Status) and msg.code not in (
            StatusCode.ZONE_EMPTY,
            StatusCode.ZONE_OCCUPIED,
        ):
            return
        self._last.note(msg)

    def output(self, finger: FingerState) -> ControlOutput:
        target = finger.beta_deg + self.lead_deg
        f = self._last.force
        if f:
            return ControlOutput(ControlMode.FORCE, target, f / 100.0)
        return ControlOutput(ControlMode.FREE, target)


class BrakingPulse(Traditional):
    """Traditional control plus a braking pulse on wall entry (source eq. 2.3).

    Salcudean & Vlaar's law, in the wall's frame (x > 0 outside):
    ``f_k = -(k_pulse + k_v / T)(x_{k-1} - x_{k-2})`` on the first sample
    inside (``x_{k-2} > 0``, ``x_{k-1} <= 0``), the PD wall otherwise. Here
    the display machine computes the PD wall (F = Kx + Bx'), so this law adds
    the pulse on the haptic side: on the first force code after a pre-contact
    code, for one exchange period, the duty is at least
    ``(k_pulse + k_v / T) * dx / F_max`` where ``dx`` is the fingertip travel
    between the last two betas sent (m, flexion positive). ``k_v`` defaults
    to 0 because the display's B already acts; set it to the display's B to
    reproduce eq. 2.3 literally.
    """

    name = "braking-pulse"

    def __init__(
        self,
        lead_deg: float = 0.5,
        *,
        k_pulse_n_per_m: float = 1000.0,
        k_v_n_s_per_m: float = 0.0,
        fingertip_length_m: float = DEVICE.fingertip_radius_m,
        f_max_n: float = DEVICE.f_max_n,
    ) -> None:
        if k_pulse_n_per_m < 0 or k_v_n_s_per_m < 0 or fingertip_length_m <= 0 or f_max_n <= 0:
            raise ValueError("braking pulse gains must be >= 0; r and F_max > 0")
        self.k_pulse_n_per_m = k_pulse_n_per_m
        self.k_v_n_s_per_m = k_v_n_s_per_m
        self.fingertip_length_m = fingertip_length_m
        self.f_max_n = f_max_n
        super().__init__(lead_deg)

    def reset(self) -> None:
        super().reset()
        self._sent: list[float] = []
        self.pulse_duty = 0.0
        self._pulse_until_s: float | None = None
        self._pulse_pending = False
        self._period_s = 0.0

    def on_command(self, msg: PreContact | Force | Status, ctx: ExchangeContext) -> None:
        was_free = not self.in_contact
        self._sent = (self._sent + [ctx.beta_sent_deg])[-2:]
        super().on_command(msg, ctx)
        if isinstance(msg, Force) and msg.percent > 0 and was_free and len(self._sent) == 2:
            dx_m = self.fingertip_length_m * math.radians(self._sent[1] - self._sent[0])
            t = max(ctx.exchange_period_s, 1e-9)
            f_n = (self.k_pulse_n_per_m + self.k_v_n_s_per_m / t) * max(dx_m, 0.0)
            self.pulse_duty = min(max(f_n / self.f_max_n, 0.0), 1.0)
            self._pulse_pending = True
            self._period_s = ctx.exchange_period_s
        elif not self.in_contact:
            self.pulse_duty = 0.0
            self._pulse_until_s = None

    def output(self, finger: FingerState) -> ControlOutput:
        out = super().output(finger)
        if self._pulse_pending:
            self._pulse_pending = False
            self._pulse_until_s = finger.t_s + self._period_s
        if self._pulse_until_s is not None:
            if finger.t_s < self._pulse_until_s and out.mode is ControlMode.FORCE:
                return ControlOutput(out.mode, out.drum_target_deg, max(out.duty, self.pulse_duty))
            self._pulse_until_s = None
        return out


class PassivityControlled(Traditional):
    """Traditional control with Hannaford & Ryu's passivity observer and controller.

    The observer integrates the energy the operator puts into the device's
    port, ``E += F v dt`` (F = ``duty * F_max`` against flexion, N;
    v = fingertip velocity, flexion positive, m/s). A passive port keeps
    ``E >= 0``; the sampled, delayed wall of the traditional method pushes
    the finger out with more energy than it absorbed (``E < 0``). The
    controller then lowers the force just enough that ``E`` stays at 0:
    ``F = min(F, -E / (v dt))`` while ``v < 0`` (the one-port, impedance-type
    PC with a variable damper, restricted to the push-only drum). ``E`` is
    reset at the end of each contact, so stored energy from an earlier
    contact cannot license an active one later.
    """

    name = "passivity"

    def __init__(
        self,
        lead_deg: float = 0.5,
        *,
        fingertip_length_m: float = DEVICE.fingertip_radius_m,
        f_max_n: float = DEVICE.f_max_n,
    ) -> None:
        if fingertip_length_m <= 0 or f_max_n <= 0:
            raise ValueError("r and F_max must be > 0")
        self.fingertip_length_m = fingertip_length_m
        self.f_max_n = f_max_n
        super().__init__(lead_deg)

    def reset(self) -> None:
        super().reset()
        self.energy_j = 0.0
        self.dissipated_j = 0.0
        self._t_prev: float | None = None

    def output(self, finger: FingerState) -> ControlOutput:
        out = super().output(finger)
        dt = 0.0 if self._t_prev is None else max(finger.t_s - self._t_prev, 0.0)
        self._t_prev = finger.t_s
        if out.mode is not ControlMode.FORCE:
            self.energy_j = 0.0
            return out
        v = self.fingertip_length_m * math.radians(finger.beta_dot_deg_s)
        f = out.duty * self.f_max_n
        if v < 0 and dt > 0 and self.energy_j + f * v * dt < 0:
            f_ok = max(0.0, -self.energy_j / (v * dt))
            self.dissipated_j += (f - f_ok) * (-v) * dt
            f = min(f, f_ok)
        self.energy_j += f * v * dt
        return ControlOutput(out.mode, out.drum_target_deg, f / self.f_max_n)


CONTROLLERS: dict[str, type[Controller]] = {
    c.name: c for c in (DecaffA, DecaffB, Traditional, BrakingPulse, PassivityControlled)
}
#: Laws with a rendering of their own (``haptic-pc --rendering local``), by name.
LOCAL_RENDERING: dict[str, type[Controller]] = {"decaff-a": DecaffLocal}
#: The controllers' names, in the order the command lines and the demo offer them.
CONTROLLER_NAMES: tuple[str, ...] = tuple(CONTROLLERS)


def make_controller(name: str, **params: object) -> Controller:
    """A controller by its CLI name with keyword parameters."""
    try:
        cls = {**CONTROLLERS, DecaffLocal.name: DecaffLocal}[name]
    except KeyError:
        raise ValueError(
            f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}"
        ) from None
    return cls(**params)  # type: ignore[arg-type]
