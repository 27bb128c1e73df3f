"""Chapter 2's force and energy balance of one contact, measured (source eqs. 2.8-2.26).

The source argues with algebra: a real finger on a real wall absorbs its
kinetic energy in its own damping (eqs. 2.8-2.9); a traditional virtual wall
adds the simulation's penetration x_s, so the operator feels a force error
k_f x_s(t2) (eq. 2.13) and an energy error that grows with x_s(t2)²
(eqs. 2.14-2.17); and in the Lagrangian form errors in the impulse, damping
and potential terms magnify the energy quadratically (eqs. 2.19-2.26). Here
the same quantities are measured on the project's exact simulations: the
real wall is a :class:`~simulation.world.World` with a fixed drum at the
surface; the controllers run in lockstep with vr_pc's contact model on the
simulated device (:mod:`lockstep`), every one on the same press.

**The ledger of one contact** (:class:`ContactLedger`), between t1 (the
instant the thimble reaches the surface, located on the exact trajectory by
bisection) and t2 (the settle criterion of :func:`settle_index`):

    W_op + W_act = ΔKE + ΔPE_finger + ΔPE_surface + D_finger + D_surface + residual

* ``W_op``: the operator's work, the hand's force on the finger bone
  ``f_bone - k_h x_b - b_h v_b`` times the bone's velocity (the hand's own
  spring and damper are the operator's, not the finger's);
* ``W_act``: the actuator's work, the drum motor's force (servo, saturated or
  PWM) times the drum's velocity, plus a sampled wall's force on the thimble;
  zero for a real wall;
* ``KE``: bone, thimble and drum; ``PE_finger``: the pad ``k_f (x_b - x_t)² / 2``;
  ``PE_surface``: the drum contact ``k_c (x_t - x_d)² / 2`` while in contact;
* ``D_finger``: the pad's damping ``b_f (v_b - v_t)²`` (and any linkage
  friction); ``D_surface``: the contact's damping and the drum bearing's.

The integrals are Gauss-Legendre quadrature of the exact states (the world
advanced to each node through its public API): pieces of at most 0.5 ms
between the 1 kHz breakpoints, 8 nodes each, every located switching event
(contact onset or loss, servo saturation) bracketed by bisection to 1e-13 s
so no piece holds a kink. The residual is the quadrature's and the stepper's
error together; it is judged against ``exchanged_j``, the sum of the terms'
magnitudes.

**Errors against the real wall** (eqs. 2.13, 2.15-2.17), for each press:
``force_error_n = F(t2) - F_real(t2)`` (the hand's force on the bone, which the
operator feels) and ``energy_error_j = E - E_real`` where ``E = KE(t1) + W_op``
is what the contact cost the operator from t1 to t2. ``x_s_m`` is the
thimble's position past the surface at t2. Beside them, the source's
predictions ``k_f x_s`` and eq. 2.17's ``k_f x_s x_f + k_f x_s² / 2 + b_f x'(t1) x_s / 2``.

**Eq. 2.26** (:func:`lagrangian_terms`, :func:`magnification`): the bone's
momentum at t1 is the sum of the impulse ``I``, damping ``B`` and potential
``K`` integrals over the press (eq. 2.25); perturbing one by a fraction eps
changes the apparent energy ``(I + B + K)² / 2m`` by
``(2 eps T S + eps² T²) / 2m`` (T the term, S the sum): linear and quadratic
in the error, never just linear.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from simulation.params import DrumBody, WorldParams, deg_to_m
from simulation.world import World

__all__ = [
    "CONTROLLERS",
    "EXCHANGE_HZ",
    "GL_NODES",
    "LEDGER_TERMS",
    "PIECE_S",
    "QUICK_SPEEDS_DEG_S",
    "REST_S",
    "SAMPLED_WALL_DAMPING_N_S_PER_M",
    "SAMPLED_WALL_HZ",
    "SAMPLED_WALL_STIFFNESS_N_PER_M",
    "SETTLE_A_M_S2",
    "SETTLE_V_M_S",
    "SETTLE_WINDOW_S",
    "SPEEDS_DEG_S",
    "ContactLedger",
    "LedgerTotals",
    "Press",
    "PressResult",
    "fit_exponent",
    "grid",
    "lagrangian_terms",
    "magnification",
    "row",
    "run_press",
    "settle_index",
]

CONTROLLERS = ("traditional", "decaff-a", "decaff-b")
EXCHANGE_HZ = (11.0, 29.0, 100.0)
SPEEDS_DEG_S = (50.0, 100.0, 200.0, 400.0, 800.0)
QUICK_SPEEDS_DEG_S = (50.0, 200.0, 800.0)
#: The settled-penetration family: no traditional press at 11-100 Hz settles on a
#: rigid wall (its sampled, delayed force saturates and throws the finger out), so
#: eq. 2.17's settled x_s(t2) is measured on the simulation's sampled wall at 1 kHz,
#: where it settles, over stiffnesses that spread x_s(t2) over a decade.
SAMPLED_WALL_HZ = 1000.0
SAMPLED_WALL_STIFFNESS_N_PER_M = (500.0, 1000.0, 2000.0, 7142.0)
SAMPLED_WALL_DAMPING_N_S_PER_M = 10.0
#: Gauss-Legendre nodes per piece and the longest piece (s). Measured on the fastest
#: DECAFF-A and DECAFF-B presses (800 deg/s): 1 ms pieces leave up to 2.2e-10 of the
#: exchange (the drum contact's ~4.7e3 /s mode, doubled in a quadratic integrand,
#: is under-resolved); 0.5 ms and 0.25 ms both leave 2-4e-13, the rounding floor.
GL_NODES = 8
PIECE_S = 5e-4
#: a located switching event is bracketed to this width (s).
EVENT_BRACKET_S = 1e-13
LEDGER_TERMS = (
    "ke_t1_j",
    "work_operator_j",
    "work_actuator_j",
    "d_finger_j",
    "d_surface_j",
    "pe_finger_t2_j",
    "pe_surface_t2_j",
    "ke_t2_j",
)

XB, VB, XT, VT, XD, VD = range(6)


@dataclass
class LedgerTotals:
    """The ledger's integrals from t1 so far (J, N s, N m s)."""

    work_operator_j: float = 0.0
    work_actuator_j: float = 0.0
    d_finger_j: float = 0.0
    d_surface_j: float = 0.0
    #: eq. 2.22-2.24 on the bone: -int F_hand dt, int b_f (v_b - v_t) dt, int k_f (x_b - x_t) dt
    impulse_n_s: float = 0.0
    damping_n_s: float = 0.0
    potential_n_s: float = 0.0


class ContactLedger:
    """Advance a :class:`World` and integrate the energy ledger from t1 on.

    ``surface_m`` is the surface's fingertip position (m); t1 is the first
    instant the thimble reaches it (located by bisection on the exact
    trajectory). Call :meth:`advance` with increasing times (the 1 kHz cycle
    grid: inputs change only there); :meth:`snapshot` returns the ledger at
    the world's present time.
    """

    def __init__(self, world: World, surface_m: float, stop_after_s: float | None = None) -> None:
        self.world = world
        self.surface_m = surface_m
        #: with a time (s): a contact with the drum that begins after it is the surface
        #: too (DECAFF's stop, wherever it latched)
        self.stop_after_s = stop_after_s
        self._free_seen = False
        f = world.finger
        d = world.drum
        self._kh, self._bh = f.hand_stiffness_n_per_m, f.hand_damping_n_s_per_m
        self._kf, self._bf, self._ct = (
            f.pad_stiffness_n_per_m,
            f.pad_damping_n_s_per_m,
            f.thimble_damping_n_s_per_m,
        )
        self._mb = f.bone_mass_kg
        self._mt = f.thimble_mass_kg + (d.coupled_inertia_kg if world.params.coupled else 0.0)
        self._moving_drum = world.params.drum is DrumBody.SERVO
        self._md = d.mass_kg if self._moving_drum else 0.0
        self._has_drum = world.params.drum is not DrumBody.NONE
        self._kc, self._bc = d.contact_stiffness_n_per_m, d.contact_damping_n_s_per_m
        self._bd = d.friction_damping_n_s_per_m if self._moving_drum else 0.0
        nodes, weights = np.polynomial.legendre.leggauss(GL_NODES)
        self._nodes = tuple(float(v) for v in (nodes + 1.0) / 2.0)
        self._weights = tuple(float(v) for v in weights / 2.0)
        self.t1_s: float | None = None
        self.state_t1: tuple[float, ...] | None = None
        self.totals = LedgerTotals()
        #: switching events bracketed inside the ledger's window
        self.events = 0
        #: quadrature pieces integrated
        self.pieces = 0

    # ------------------------------------------------------------ integrands
    def _rates(self) -> tuple[float, float, float, float, float, float, float]:
        """(operator power, actuator power, finger and surface dissipation, W;
        hand force, pad damping force, pad spring force, N) now."""
        w = self.world
        s = w.s
        f_bone, f_thimble, _ = w.inputs
        f_hand = f_bone - self._kh * s[XB] - self._bh * s[VB]
        p_op = f_hand * s[VB]
        p_act = f_thimble * s[VT]
        if self._moving_drum:
            p_act += w.drum_motor_force_n() * s[VD]
        dv = s[VB] - s[VT]
        d_f = self._bf * dv * dv + self._ct * s[VT] * s[VT]
        d_s = self._bd * s[VD] * s[VD]
        if w.contact:
            g = s[VT] - s[VD]
            d_s += self._bc * g * g
        return (
            p_op,
            p_act,
            d_f,
            d_s,
            f_hand,
            self._bf * dv,
            self._kf * (s[XB] - s[XT]),
        )

    def stored(self) -> tuple[float, float, float]:
        """Kinetic, finger (pad) and surface (drum contact) energy now, J."""
        w = self.world
        s = w.s
        ke = 0.5 * (self._mb * s[VB] ** 2 + self._mt * s[VT] ** 2 + self._md * s[VD] ** 2)
        pe_f = 0.5 * self._kf * (s[XB] - s[XT]) ** 2
        pe_s = 0.5 * self._kc * (s[XT] - s[XD]) ** 2 if (self._has_drum and w.contact) else 0.0
        return ke, pe_f, pe_s

    def _add(self, rates: Sequence[float], dt: float) -> None:
        t = self.totals
        t.work_operator_j += rates[0] * dt
        t.work_actuator_j += rates[1] * dt
        t.d_finger_j += rates[2] * dt
        t.d_surface_j += rates[3] * dt
        t.impulse_n_s -= rates[4] * dt
        t.damping_n_s += rates[5] * dt
        t.potential_n_s += rates[6] * dt

    # -------------------------------------------------------------- stepping
    def advance(self, t_end_s: float) -> None:
        """Advance the world to ``t_end_s`` (s), integrating the ledger after t1."""
        w = self.world
        if self.t1_s is None:
            if self.stop_after_s is not None and w.t_s >= self.stop_after_s and not w.contact:
                self._free_seen = True
            state = w.get_state()
            w.advance_to(t_end_s)
            if not self._touched():
                return
            self._locate_t1(state, t_end_s)
        while w.t_s < t_end_s:
            self._piece(min(w.t_s + PIECE_S, t_end_s))

    def _touched(self) -> bool:
        """Has the finger met the surface: the thimble at it, or (``stop_after_s`` set)
        a contact with the drum begun after that time (free at a cycle after it)."""
        w = self.world
        if w.s[XT] >= self.surface_m:
            return True
        return self._free_seen and w.contact

    def _locate_t1(self, state, t_end_s: float) -> None:
        w = self.world
        lo, hi = state.t_s, t_end_s
        w.set_state(state)
        if self._touched():  # already there when the run started
            hi = lo
        while hi - lo > EVENT_BRACKET_S:
            mid = 0.5 * (lo + hi)
            w.set_state(state)
            w.advance_to(mid)
            if self._touched():
                hi = mid
            else:
                lo = mid
        w.set_state(state)
        if hi > state.t_s:
            w.advance_to(hi)
        self.t1_s = w.t_s
        self.state_t1 = tuple(w.s)
        self.stored_t1 = self.stored()

    def _piece(self, b: float) -> None:
        """Integrate [t, b]; a switching event inside splits it at the event."""
        w = self.world
        obs = w.observer
        a = w.t_s
        start = w.get_state()
        n0 = obs.n_events
        h = b - a
        samples = []
        for x in self._nodes:
            w.advance_to(a + x * h)
            if obs.n_events != n0:
                break
            samples.append(self._rates())
        else:
            w.advance_to(b)
            if obs.n_events == n0:
                for r, wt in zip(samples, self._weights, strict=True):
                    self._add(r, wt * h)
                self.pieces += 1
                return
        # an event inside [a, b]: bracket it, integrate up to it, step over it.
        # ``good`` is the smallest time past the event that a single step from ``a``
        # reached (the event finder may refuse a sliver step right at the event).
        lo, hi = a, w.t_s
        good = hi
        while hi - lo > EVENT_BRACKET_S:
            mid = 0.5 * (lo + hi)
            w.set_state(start)
            before = obs.n_events
            try:
                w.advance_to(mid)
            except ValueError:
                hi = mid
                continue
            if obs.n_events != before:
                hi = good = mid
            else:
                lo = mid
        # the event finder may refuse a step ending a sliver before the event: back
        # the clean end off by a bracket at a time until it is accepted
        for attempt in range(8):
            w.set_state(start)
            try:
                parts = self._clean_parts(lo) if lo > a else []
                break
            except ValueError:
                lo = max(a, lo - EVENT_BRACKET_S * 4**attempt)
        else:  # pragma: no cover - never seen
            raise RuntimeError(f"cannot step to the event at {lo!r} s")
        for r, dt in parts:
            self._add(r, dt)
        r0 = self._rates()
        w.set_state(start)
        w.advance_to(good)
        r1 = self._rates()
        self._add([(p + q) / 2 for p, q in zip(r0, r1, strict=True)], good - lo)
        self.events += 1
        self.pieces += 1

    def _clean_parts(self, b: float) -> list[tuple[tuple, float]]:
        """Advance through [t, b] (known to hold no switching event), returning the
        quadrature's (rates, weight) pairs; nothing is added until it succeeds."""
        w = self.world
        a = w.t_s
        h = b - a
        parts = []
        for x, wt in zip(self._nodes, self._weights, strict=True):
            w.advance_to(a + x * h)
            parts.append((self._rates(), wt * h))
        w.advance_to(b)
        return parts

    def snapshot(self) -> dict[str, float]:
        """The ledger from t1 to now: every term, the residual and the scale (J)."""
        if self.t1_s is None:
            raise ValueError("the thimble has not reached the surface: no ledger yet")
        ke1, pf1, ps1 = self.stored_t1
        ke2, pf2, ps2 = self.stored()
        t = self.totals
        inflow = t.work_operator_j + t.work_actuator_j
        change = (ke2 - ke1) + (pf2 - pf1) + (ps2 - ps1) + t.d_finger_j + t.d_surface_j
        terms = (ke1, pf1, ps1, ke2, pf2, ps2, t.work_operator_j, t.work_actuator_j)
        return {
            "t1_s": self.t1_s,
            "t_s": self.world.t_s,
            "ke_t1_j": ke1,
            "pe_finger_t1_j": pf1,
            "pe_surface_t1_j": ps1,
            "work_operator_j": t.work_operator_j,
            "work_actuator_j": t.work_actuator_j,
            "d_finger_j": t.d_finger_j,
            "d_surface_j": t.d_surface_j,
            "pe_finger_t2_j": pf2,
            "pe_surface_t2_j": ps2,
            "ke_t2_j": ke2,
            "ledger_residual_j": inflow - change,
            "exchanged_j": sum(abs(v) for v in terms) + t.d_finger_j + t.d_surface_j,
            "impulse_n_s": t.impulse_n_s,
            "damping_n_s": t.damping_n_s,
            "potential_n_s": t.potential_n_s,
            "events": float(self.events),
            "pieces": float(self.pieces),
        }


# ---------------------------------------------------------------------- presses
@dataclass(frozen=True)
class Press:
    """One press: the finger approaches at ``speed_deg_s`` and the hand aims
    ``press_deg`` past a surface at ``surface_deg`` (K, B), shown at S Hz."""

    controller: str  # "real", "traditional", "decaff-a", "decaff-b"
    exchange_hz: float
    speed_deg_s: float
    surface_deg: float = 60.0
    stiffness_n_per_m: float = 7142.0
    damping_n_s_per_m: float = 650.0
    start_deg: float = 20.0
    press_deg: float = 15.0
    #: simulated time after t1 (s): the settle search's horizon
    hold_s: float = 0.5
    #: "lockstep" (the controller with vr_pc over the wire) or, for traditional
    #: only, "sampled_wall": the simulation's sampled wall F = K x + B x' pushing
    #: the coupled finger directly at S Hz (no wire, no PWM: eq. 2.10's wall)
    rig: str = "lockstep"

    def __post_init__(self) -> None:
        for name in ("exchange_hz", "speed_deg_s", "stiffness_n_per_m", "hold_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        for name in ("surface_deg", "start_deg", "press_deg", "damping_n_s_per_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if not (self.start_deg < self.surface_deg <= 180.0 and self.press_deg > 0):
            raise ValueError("a press starts before the surface and aims past it")
        if self.controller not in ("real", *CONTROLLERS):
            raise ValueError(f"controller must be real or one of {', '.join(CONTROLLERS)}")
        if self.rig not in ("lockstep", "sampled_wall"):
            raise ValueError(f"rig must be lockstep or sampled_wall, got {self.rig!r}")
        if self.rig == "sampled_wall" and self.controller != "traditional":
            raise ValueError("the sampled_wall rig is the traditional method's wall")

    @property
    def seconds(self) -> float:
        """Approach time plus the hold after reaching the surface (s)."""
        return REST_S + (self.surface_deg - self.start_deg) / self.speed_deg_s + self.hold_s + 0.05


@dataclass
class PressResult:
    press: Press
    #: the ledger from t1 to t2 (see :meth:`ContactLedger.snapshot`)
    ledger: dict[str, float]
    t1_s: float
    t2_s: float
    settled: bool
    x_s_m: float
    #: pad compression x_b - x_t at t2 (the source's x_f), m
    x_f_m: float
    #: the hand's force on the bone at t2 (what the operator feels), N
    force_n: float
    #: the thimble's velocity at t1 (the source's x'(t1)), m/s
    v_t1_m_s: float
    #: the bone's velocity at t1 and t2, m/s
    v_bone_t1_m_s: float = 0.0
    v_bone_t2_m_s: float = 0.0

    @property
    def energy_j(self) -> float:
        """What the contact cost the operator from t1 to t2: KE(t1) + W_op, J."""
        return self.ledger["ke_t1_j"] + self.ledger["work_operator_j"]


#: settle criterion: over a window of SETTLE_WINDOW_S after t2 the thimble's
#: speed stays below SETTLE_V_M_S and its acceleration (1 ms differences of the
#: exact velocity) below SETTLE_A_M_S2.
SETTLE_WINDOW_S = 0.05
SETTLE_V_M_S = 2e-3
SETTLE_A_M_S2 = 0.5
#: the operator rests this long before the approach (s)
REST_S = 0.4


def settle_index(
    v_m_s: np.ndarray,
    dt_s: float,
    start: int,
    *,
    window_s: float = SETTLE_WINDOW_S,
    v_tol: float = SETTLE_V_M_S,
    a_tol: float = SETTLE_A_M_S2,
) -> int | None:
    """The first sample ``i >= start`` from which every body's |v| and |dv/dt| (the
    columns of ``v_m_s``, m/s, sampled every ``dt_s``) stay within the tolerances
    for ``window_s``; None if there is none (the press never settles)."""
    v = np.asarray(v_m_s, dtype=float)
    if v.ndim == 1:
        v = v[:, None]
    a = np.zeros_like(v)
    a[1:] = np.diff(v, axis=0) / dt_s
    ok = np.all((np.abs(v) <= v_tol) & (np.abs(a) <= a_tol), axis=1)
    n = int(round(window_s / dt_s))
    if len(ok) < n:
        return None
    # bad[i] = any not ok in [i, i + n)
    bad = np.convolve((~ok).astype(int), np.ones(n, dtype=int), mode="valid") > 0
    cand = np.flatnonzero(~bad[start:]) if start < len(bad) else np.array([], dtype=int)
    return int(start + cand[0]) if cand.size else None


def _real_world(p: Press, intent: Callable) -> World:
    params = WorldParams(drum=DrumBody.FIXED, fixed_drum_deg=p.surface_deg, initial_deg=p.start_deg)
    return World(params, intent)


def _sampled_wall_world(p: Press, intent: Callable) -> World:
    from simulation.params import WallParams

    wall = WallParams(p.surface_deg, p.stiffness_n_per_m, p.damping_n_s_per_m, p.exchange_hz)
    params = WorldParams(drum=DrumBody.NONE, coupled=True, wall=wall, initial_deg=p.start_deg)
    return World(params, intent)


def _operator(p: Press):
    """The press: rest ``REST_S`` at the start (every drum has reached its place: the
    servo drum starts retracted at 180 deg), then approach at the press's speed."""
    from haptic_pc.simulated import make_operator
    from simulation.operator import Subject

    rest = Subject(reaction_s=REST_S)  # the nominal hand, not sped up, delayed
    return make_operator(
        "slow",
        start_deg=p.start_deg,
        target_deg=p.surface_deg + p.press_deg,
        speed_deg_s=p.speed_deg_s,
    ).with_subject(rest)


class _LedgerDevice:
    """The simulated device with the ledger stepping its world (read at 1 kHz)."""

    def __init__(self, device, ledger: ContactLedger, on_cycle: Callable[[], None]) -> None:
        self._device = device
        self._ledger = ledger
        self._on_cycle = on_cycle
        self.servo_min_v = device.servo_min_v
        self.servo_max_v = device.servo_max_v

    def read(self, t_s: float):
        self._ledger.advance(t_s)
        self._on_cycle()
        return self._device.read(t_s)

    def write(self, cmd) -> None:
        self._device.write(cmd)

    def close(self) -> None:
        self._device.close()


def run_press(p: Press) -> PressResult:
    """One press through the ledger: the real wall or a controller in lockstep."""
    op = _operator(p)
    radius = WorldParams().finger.radius_m
    surface_m = deg_to_m(p.surface_deg, radius)
    snaps: list[dict[str, float]] = []
    vel: list[float] = []
    states: list[tuple] = []
    hand: list[float] = []

    direct = p.controller == "real" or p.rig == "sampled_wall"
    if p.controller == "real":
        world = _real_world(p, op.intent_m(radius))
    elif p.rig == "sampled_wall":
        world = _sampled_wall_world(p, op.intent_m(radius))
    else:
        from lockstep import build_simulated
        from lockstep.runner import run_lockstep
        from vr_pc.contact_model import Surface

        rig = build_simulated(
            p.controller,
            Surface(p.surface_deg, p.stiffness_n_per_m, p.damping_n_s_per_m),
            op,
            exchange_hz=p.exchange_hz,
        )
        world = rig.device.world
    # DECAFF's drum is the surface, wherever it latched (short of the surface by the
    # wire's whole degrees or the calibration, by up to half a step for DECAFF-B):
    # its t1 is the finger's first contact with the drum once the approach has begun
    # (the drum, arriving from 180 deg, may touch the resting finger before), if that
    # comes first
    after = None if p.controller in ("real", "traditional") else REST_S
    ledger = ContactLedger(world, surface_m, after)

    def record() -> None:
        if ledger.t1_s is None:
            return
        snaps.append(ledger.snapshot())
        vel.append((world.s[VB], world.s[VT]))
        states.append(tuple(world.s))
        hand.append(ledger._rates()[4])

    n = int(round(p.seconds * 1000.0))
    if direct:
        for k in range(n):
            ledger.advance(k / 1000.0)
            record()
    else:
        run_lockstep(
            rig.core, _LedgerDevice(rig.device, ledger, record), rig.display, seconds=p.seconds
        )
    if ledger.t1_s is None:
        raise ValueError(f"the finger never reached the surface in {p}")
    v = np.array(vel)
    i2 = settle_index(v, 1e-3, 0)
    settled = i2 is not None
    if i2 is None:
        i2 = len(snaps) - 1 - int(round(SETTLE_WINDOW_S * 1000.0))
    s2 = states[i2]
    return PressResult(
        press=p,
        ledger=snaps[i2],
        t1_s=ledger.t1_s,
        t2_s=snaps[i2]["t_s"],
        settled=settled,
        x_s_m=s2[XT] - surface_m,
        x_f_m=s2[XB] - s2[XT],
        force_n=hand[i2],
        v_t1_m_s=ledger.state_t1[VT],
        v_bone_t1_m_s=ledger.state_t1[VB],
        v_bone_t2_m_s=s2[VB],
    )


def grid(quick: bool) -> list[Press]:
    """Every press of the section: the real wall at each speed, each controller at
    each S and speed, on the rigid surface (K = 7142 N/m, the source's B for S)."""
    from .accuracy import damping_for

    speeds = QUICK_SPEEDS_DEG_S if quick else SPEEDS_DEG_S
    out = [Press("real", 1000.0, v) for v in speeds]
    for ctl in CONTROLLERS:
        for s in EXCHANGE_HZ:
            for v in speeds:
                out.append(Press(ctl, s, v, damping_n_s_per_m=damping_for(s)))
    for k in SAMPLED_WALL_STIFFNESS_N_PER_M:
        for v in speeds:
            out.append(
                Press(
                    "traditional",
                    SAMPLED_WALL_HZ,
                    v,
                    stiffness_n_per_m=k,
                    damping_n_s_per_m=SAMPLED_WALL_DAMPING_N_S_PER_M,
                    rig="sampled_wall",
                )
            )
    return out


# ------------------------------------------------------------------- analysis
def fit_exponent(x: Sequence[float], y: Sequence[float]) -> dict[str, float]:
    """Least-squares slope of log|y| against log x over the points with x > 0 and
    y != 0: the exponent n of |y| ~ c x^n, with its standard error and count."""
    xa, ya = np.asarray(x, float), np.abs(np.asarray(y, float))
    keep = (xa > 0) & (ya > 0) & np.isfinite(xa) & np.isfinite(ya)
    lx, ly = np.log(xa[keep]), np.log(ya[keep])
    n = int(keep.sum())
    if n < 3 or np.ptp(lx) == 0:
        return {"exponent": math.nan, "stderr": math.nan, "n": float(n), "coefficient": math.nan}
    (slope, icpt), cov = np.polyfit(lx, ly, 1, cov=True)
    return {
        "exponent": float(slope),
        "stderr": float(math.sqrt(cov[0, 0])),
        "n": float(n),
        "coefficient": float(math.exp(icpt)),
    }


def lagrangian_terms(r: PressResult, bone_mass_kg: float) -> dict[str, float]:
    """Eqs. 2.22-2.26 on the bone over [t1, t2]: the impulse, damping and potential
    integrals (N s), their sum against the momentum change m (v(t1) - v(t2)), and
    the apparent energy (I + B + K)² / 2m against KE of the bone at t1."""
    led = r.ledger
    i, b, k = led["impulse_n_s"], led["damping_n_s"], led["potential_n_s"]
    total = i + b + k
    m = bone_mass_kg
    momentum = m * (r.v_bone_t1_m_s - r.v_bone_t2_m_s)
    return {
        "I": i,
        "B": b,
        "K": k,
        "sum_n_s": total,
        "momentum_change_n_s": momentum,
        "momentum_residual_n_s": total - momentum,
        "energy_j": total * total / (2 * m),
        "ke_bone_t1_j": 0.5 * m * r.v_bone_t1_m_s**2,
    }


def magnification(terms: dict[str, float], bone_mass_kg: float, eps: float) -> dict[str, dict]:
    """Eq. 2.26: perturb I, B and K in turn by the fraction ``eps``; the apparent
    energy's change, recomputed from the perturbed terms, against the expansion's
    prediction ``(2 eps T S + eps² T²) / 2m`` and its linear part alone."""
    m = bone_mass_kg
    s = terms["I"] + terms["B"] + terms["K"]
    e0 = s * s / (2 * m)
    out = {}
    for name in ("I", "B", "K"):
        t = terms[name]
        s_p = s + eps * t
        measured = s_p * s_p / (2 * m) - e0
        predicted = (2 * eps * t * s + eps * eps * t * t) / (2 * m)
        out[name] = {
            "eps": eps,
            "term_n_s": t,
            "delta_energy_j": measured,
            "predicted_j": predicted,
            "linear_j": 2 * eps * t * s / (2 * m),
            "quadratic_j": eps * eps * t * t / (2 * m),
        }
    return out


def row(r: PressResult, real: PressResult) -> dict[str, object]:
    """One data row: the press against the real wall on the same press."""
    p = r.press
    finger = WorldParams().finger
    kf, bf = finger.pad_stiffness_n_per_m, finger.pad_damping_n_s_per_m
    xs, xf, v1 = r.x_s_m, real.x_f_m, r.v_t1_m_s
    return {
        "controller": p.controller,
        "rig": "real wall" if p.controller == "real" else p.rig,
        "exchange_hz": p.exchange_hz,
        "speed_deg_s": p.speed_deg_s,
        "stiffness_n_per_m": p.stiffness_n_per_m,
        "damping_n_s_per_m": p.damping_n_s_per_m,
        "t1_s": r.t1_s,
        "t2_s": r.t2_s,
        "settled": r.settled,
        "x_s_m": xs,
        "x_f_m": r.x_f_m,
        "force_n": r.force_n,
        "force_error_n": r.force_n - real.force_n,
        "force_error_predicted_n": kf * xs,
        "energy_j": r.energy_j,
        "energy_error_j": r.energy_j - real.energy_j,
        "ke_error_t1_j": r.ledger["ke_t1_j"] - real.ledger["ke_t1_j"],
        "energy_error_predicted_j": kf * xs * xf + 0.5 * kf * xs * xs + 0.5 * bf * v1 * xs,
        "ledger_residual_j": r.ledger["ledger_residual_j"],
        "exchanged_j": r.ledger["exchanged_j"],
        "ledger": {k: r.ledger[k] for k in LEDGER_TERMS},
    }
