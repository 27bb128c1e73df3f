"""The simulated world: finger, contact drum and sampled wall, stepped exactly.

Rules of this module: everything that changes the physical state lives
here; it knows nothing of volts, bytes or controllers (see
:mod:`simulation.device` for the sensor side). State is six floats in the
fingertip's linear coordinate (m, m/s), flexion positive::

    s = (x_bone, v_bone, x_thimble, v_thimble, x_drum, v_drum)

Forces (N) on the three bodies:

* bone:    ``-k_h x_b - b_h v_b + f_bone`` with ``f_bone = k_h x_i + b_h v_i``
  from the operator's intent (held on the operator's grid), and the pad
  ``k_f (x_t - x_b) + b_f (v_t - v_b)``;
* thimble: the pad, linkage friction ``-c_t v_t``, the drum contact
  ``-(k_c g + b_c g')`` while in contact (``g = x_t - x_d >= 0``), and
  ``f_thimble = -F_wall`` from a sampled wall;
* drum:    the contact reaction, bearing friction, and the motor: a servo
  ``k_s (r - x_d) - b_s v_d`` limited to ``±F_max`` (position mode; the
  limit is a located event, so the servo yields under a hard press), or
  ``-Phi F_max`` (force mode, relay on/off), or nothing (off).

Between breakpoints (operator ticks, wall samples and force applications,
commands, ``max_step_s``) every input is constant, so each mode is linear
and stepped exactly (:mod:`simulation.linear`); contact onset/loss and
servo saturation are located inside the step (:mod:`simulation.events`).

**Sticking rule (against Zeno chattering).** A switching function that
fires at zero elapsed time more than :data:`MAX_ZERO_LENGTH_SWITCHES` times in
a row (contact opening and closing at the same instant, as at a tangential
graze of zero relative speed) is ignored for the rest of the current
segment: the contact stays in its last state, and is re-examined at the
next breakpoint. Each such hold is counted in the observer's ``sticks``.

**Model, state, observer.** A world is its :class:`WorldModel` (``model``:
parameters, operator, effects; fixed), its state (:meth:`World.get_state`
returns it as a :class:`WorldState` value, :meth:`World.set_state` continues
from one: save, restore, compare) and its :class:`WorldObserver`
(``observer``: counts, the energy balance, first contact, the peak).

**Energy.** With ``track_energy`` every exact piece is balanced: stored
energy change minus the work of the held inputs plus the dissipation
integral (exact, Van Loan) — what is left is energy the integrator added.
It is ~1e-15 J per step here; ``observer.energy_injected_j`` sums it, and
``observer.work_exchanged_j`` (the sum of |work in and out| per piece) is
its scale.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from .events import SwitchFn, SwitchShape, find_first_event, make_shape, piece_maximum
from .linear import LinearMode
from .modes import DrumDynamics, build_mode
from .observer import WorldObserver
from .params import DrumBody, WorldParams, deg_to_m, m_to_deg
from .sampled_wall import SampledWall
from .world_model import Intent, WorldModel
from .world_state import DrumMode, Switch, WorldState

__all__ = [
    "MAX_ZERO_LENGTH_SWITCHES",
    "DrumMode",
    "Switch",
    "World",
    "WorldModel",
    "WorldObserver",
    "WorldState",
    "build_mode",
]

XB, VB, XT, VT, XD, VD = range(6)
MAX_ZERO_LENGTH_SWITCHES = 4
#: breakpoints closer than this (s) are one instant (no picosecond slivers
#: from grids that coincide up to rounding, e.g. k * 0.001 and k / 1000).
TIME_EPS_S = 1e-12


def _require_finite(what: str, values: Sequence[float]) -> None:
    for v in values:
        if not math.isfinite(v):
            raise ValueError(f"{what}: every entry must be finite, got {tuple(values)!r}")


class World:
    """Finger + drum (+ sampled wall), advanced exactly to any time.

    Args:
        params: the world's parameters.
        intent, intent_hooks, wall_measure_hooks, wall_extra_delay_s,
        command_delay_s, slew_limit_m_per_s, actuator_lag_s, drum_force_hooks,
        track_energy, track_peak: the rest of its :class:`WorldModel` (see
            there); ``drum_force_hooks`` take the world.

    Attributes: ``model`` (fixed), ``observer`` (statistics); the state's
    parts read most often are attributes too (``t_s``, ``s``, ``contact``,
    ``drum_mode``, ``servo_ref_m``): read them, change the state only through
    the commands, :meth:`set_state` and :meth:`set_motion`.
    """

    def __init__(
        self,
        params: WorldParams,
        intent: Intent | None = None,
        *,
        track_energy: bool = False,
        track_peak: bool = False,
        intent_hooks: Sequence[Callable] = (),
        wall_measure_hooks: Sequence[Callable[[float], float]] = (),
        wall_extra_delay_s: float = 0.0,
        command_delay_s: float = 0.0,
        slew_limit_m_per_s: float = math.inf,
        actuator_lag_s: float = 0.0,
        drum_force_hooks: Sequence[Callable[[World], float]] = (),
    ) -> None:
        servo = params.drum is DrumBody.SERVO
        # a force on an absent or fixed drum does nothing (its rows are inert)
        self.model = model = WorldModel(
            params,
            intent,
            tuple(intent_hooks),
            tuple(wall_measure_hooks),
            wall_extra_delay_s,
            command_delay_s,
            slew_limit_m_per_s,
            actuator_lag_s,
            tuple(drum_force_hooks) if servo else (),
            track_energy,
            track_peak,
        )
        self.params = params
        self.finger = params.finger
        self.drum = params.drum_params
        self.radius_m = params.finger.radius_m
        self._servo = servo
        self._intent = intent
        self._intent_hooks = model.intent_hooks
        self._drum_force_hooks = model.drum_force_hooks
        #: a subclass replacing ``_segment`` (the comparison integrators) must
        #: see every segment; the inlined hot path below is World's own.
        self._own_segment = type(self)._segment is not World._segment
        self.wall = (
            SampledWall(params.wall, self.radius_m, wall_measure_hooks, wall_extra_delay_s)
            if params.wall is not None
            else None
        )
        x0 = deg_to_m(params.initial_deg, self.radius_m)
        if params.drum is DrumBody.FIXED:
            xd0 = deg_to_m(params.fixed_drum_deg, self.radius_m)
        elif servo:
            xd0 = deg_to_m(params.initial_drum_deg, self.radius_m)
        else:
            xd0 = 0.0
        self._has_drum = params.drum is not DrumBody.NONE
        self._k_h = self.finger.hand_stiffness_n_per_m
        self._b_h = self.finger.hand_damping_n_s_per_m
        self._modes: dict[tuple[bool, DrumDynamics], LinearMode] = {}
        self._shapes: dict[tuple[str, Switch], SwitchShape] = {}
        # the state (see WorldState for every field's meaning)
        self.s: tuple[float, ...] = (x0, 0.0, x0, 0.0, xd0, 0.0)
        self.t_s = 0.0
        self.contact = self._has_drum and x0 >= xd0
        self.drum_mode = DrumMode.POSITION if servo else DrumMode.OFF
        self.servo_ref_m = xd0
        self._target_m = xd0
        self._force_level = 0.0
        self._sigma = 0
        self._last_cmd_s = 0.0
        self._pending_cmds: list[tuple[float, DrumMode, float, float]] = []
        self._x_intent_m = x0
        self._f_bone = self._k_h * x0
        self._k_op = 0
        self._next_op_s = 0.0
        self._next_due_s = 0.0
        self._wall_next_s = 0.0
        self._f_drum_extra = 0.0
        self.observer = WorldObserver(peak_thimble_m=x0)
        self._refresh()

    @property
    def track_energy(self) -> bool:
        return self.model.track_energy

    @property
    def track_peak(self) -> bool:
        return self.model.track_peak

    # ------------------------------------------------------------------ state
    def get_state(self) -> WorldState:
        """The state now, as a value (save it, compare it, :meth:`set_state` it back)."""
        return WorldState(
            t_s=self.t_s,
            s=self.s,  # type: ignore[arg-type]
            contact=self.contact,
            saturation=self._sigma,
            drum_mode=self.drum_mode,
            servo_ref_m=self.servo_ref_m,
            target_m=self._target_m,
            force_level=self._force_level,
            last_command_s=self._last_cmd_s,
            pending_commands=tuple(self._pending_cmds),
            intent_m=self._x_intent_m,
            bone_force_n=self._f_bone,
            operator_ticks=self._k_op,
            next_operator_s=self._next_op_s,
            drum_extra_force_n=self._f_drum_extra,
            next_due_s=self._next_due_s,
            wall_next_s=self._wall_next_s,
            wall=self.wall.get_state() if self.wall is not None else None,
            clock_debts=tuple(
                (contact, kind, mode.clock_debt_s)
                for (contact, kind), mode in self._modes.items()
                if mode.clock_debt_s != 0.0
            ),
        )

    def set_state(self, state: WorldState) -> None:
        """Continue from ``state`` (from :meth:`get_state` of this world or one with the
        same model): advancing then gives what advancing from the saved instant gave.
        The observer is left alone."""
        if len(state.s) != 6:
            raise ValueError("state.s has six entries (x_b, v_b, x_t, v_t, x_d, v_d)")
        _require_finite("set_state", (state.t_s, *state.s))
        if (state.wall is None) != (self.wall is None):
            raise ValueError("state.wall must be given exactly when the world has a wall")
        self.t_s = float(state.t_s)
        self.s = tuple(float(v) for v in state.s)
        self.contact = bool(state.contact)
        self._sigma = int(state.saturation)
        self.drum_mode = DrumMode(state.drum_mode)
        self.servo_ref_m = state.servo_ref_m
        self._target_m = state.target_m
        self._force_level = state.force_level
        self._last_cmd_s = state.last_command_s
        self._pending_cmds = list(state.pending_commands)
        self._x_intent_m = state.intent_m
        self._f_bone = state.bone_force_n
        self._k_op = state.operator_ticks
        self._next_op_s = state.next_operator_s
        self._f_drum_extra = state.drum_extra_force_n
        self._next_due_s = state.next_due_s
        self._wall_next_s = state.wall_next_s
        if self.wall is not None and state.wall is not None:
            self.wall.set_state(state.wall)
        for mode in self._modes.values():
            mode.clock_debt_s = 0.0
        for contact, kind, debt_s in state.clock_debts:
            self._mode_for(bool(contact), DrumDynamics(kind)).clock_debt_s = debt_s
        self._refresh()

    def set_motion(self, s: Sequence[float]) -> None:
        """Replace the bodies' positions and velocities (m, m/s) only; contact and
        saturation follow from them (the rest of the state is kept)."""
        if len(s) != 6:
            raise ValueError("state has six entries (x_b, v_b, x_t, v_t, x_d, v_d)")
        _require_finite("set_motion", s)
        self.s = tuple(float(v) for v in s)
        if self.params.drum is DrumBody.FIXED:
            self.s = self.s[:4] + (self.s[XD], 0.0)
        self.contact = self._has_drum and self.s[XT] >= self.s[XD]
        self._set_sigma_from_state()
        self._refresh()

    # ------------------------------------------------------------------ modes
    def _kind(self) -> DrumDynamics:
        if not self._servo:
            return DrumDynamics.FIXED
        if self.drum_mode is DrumMode.POSITION and self._sigma == 0:
            return DrumDynamics.SERVO
        return DrumDynamics.FREE

    def mode(self) -> LinearMode:
        """The linear mode acting now."""
        return self._mode_for(self.contact, self._kind())

    def _mode_for(self, contact: bool, kind: DrumDynamics) -> LinearMode:
        key = (contact, kind)
        mode = self._modes.get(key)
        if mode is None:
            mode = build_mode(self.finger, self.drum, self.params.coupled, *key)
            self._modes[key] = mode
        return mode

    def _shape(self, mode: LinearMode, tag: Switch, c: Sequence[float]) -> SwitchShape:
        key = (mode.name, tag)
        shape = self._shapes.get(key)
        if shape is None:
            shape = make_shape(tag, c, mode)
            self._shapes[key] = shape
        return shape

    def _refresh_inputs(self) -> None:
        """Recompute the held inputs only (operator tick, wall force)."""
        wall_f = self.wall.force_n if self.wall is not None else 0.0
        self._u = (self._f_bone, -wall_f, self._f_drum_motor + self._f_drum_extra)

    def _refresh(self) -> None:
        """Recompute the mode, inputs and switching functions after any change."""
        mode = self.mode()
        self._mode = mode
        dp = self.drum
        wall_f = self.wall.force_n if self.wall is not None else 0.0
        if self.drum_mode is DrumMode.POSITION:
            if self._sigma == 0:
                f_d = dp.servo_stiffness_n_per_m * self.servo_ref_m
            else:
                f_d = self._sigma * dp.force_max_n
        elif self.drum_mode is DrumMode.FORCE:
            f_d = -self._force_level * dp.force_max_n
        else:
            f_d = 0.0
        if not self._servo:
            f_d = 0.0
        self._f_drum_motor = f_d
        self._u = (self._f_bone, -wall_f, f_d + self._f_drum_extra)
        fns: list[SwitchFn] = []
        if self._has_drum:
            if self.contact:
                fns.append(SwitchFn(self._shape(mode, Switch.LOSS, (0, 0, -1, 0, 1, 0)), 0.0))
            else:
                fns.append(SwitchFn(self._shape(mode, Switch.ONSET, (0, 0, 1, 0, -1, 0)), 0.0))
        if self._servo and self.drum_mode is DrumMode.POSITION:
            ks, bs, fmax = dp.servo_stiffness_n_per_m, dp.servo_damping_n_s_per_m, dp.force_max_n
            kr = ks * self.servo_ref_m
            if self._sigma == 0:
                up = self._shape(mode, Switch.SATURATE_UP, (0, 0, 0, 0, -ks, -bs))
                down = self._shape(mode, Switch.SATURATE_DOWN, (0, 0, 0, 0, ks, bs))
                fns.append(SwitchFn(up, kr - fmax))
                fns.append(SwitchFn(down, -fmax - kr))
            elif self._sigma > 0:
                back = self._shape(mode, Switch.UNSATURATE_UP, (0, 0, 0, 0, ks, bs))
                fns.append(SwitchFn(back, fmax - kr))
            else:
                back = self._shape(mode, Switch.UNSATURATE_DOWN, (0, 0, 0, 0, -ks, -bs))
                fns.append(SwitchFn(back, kr + fmax))
        self._fns = fns

    def _servo_force_linear(self) -> float:
        dp = self.drum
        return dp.servo_stiffness_n_per_m * (self.servo_ref_m - self.s[XD]) - (
            dp.servo_damping_n_s_per_m * self.s[VD]
        )

    def _set_sigma_from_state(self) -> None:
        if self.drum_mode is not DrumMode.POSITION:
            self._sigma = 0
            return
        f = self._servo_force_linear()
        fmax = self.drum.force_max_n
        self._sigma = 1 if f > fmax else (-1 if f < -fmax else 0)

    def _switch(self, tag: Switch) -> None:
        if tag is Switch.ONSET:
            self.contact = True
        elif tag is Switch.LOSS:
            self.contact = False
        elif tag is Switch.SATURATE_UP:
            self._sigma = 1
        elif tag is Switch.SATURATE_DOWN:
            self._sigma = -1
        else:  # unsaturated
            self._sigma = 0
        self._refresh()

    # --------------------------------------------------------------- commands
    def command_drum(self, mode: DrumMode | str, target_m: float, motor_on: bool = True) -> None:
        """Drive the drum from now on: :attr:`DrumMode.OFF`, ``POSITION`` (servo toward
        ``target_m``, fingertip metres) or ``FORCE`` (``motor_on`` pushes with F_max
        toward extension); the mode's value (``"position"``) names it too. No-op for a
        fixed or absent drum."""
        if not self._servo:
            return
        try:
            mode = DrumMode(mode)
        except ValueError:
            raise ValueError(f"drum mode must be off/position/force, got {mode!r}") from None
        if not math.isfinite(target_m):
            raise ValueError(f"drum target must be finite, got {target_m!r} m")
        level = 1.0 if (mode is DrumMode.FORCE and motor_on) else 0.0
        delay = self.model.command_delay_s
        if delay > 0.0:
            t_apply = self.t_s + delay
            self._pending_cmds.append((t_apply, mode, target_m, level))
            if t_apply < self._next_due_s:
                self._next_due_s = t_apply
        else:
            self._apply_command(mode, target_m, level)

    def _apply_command(self, mode: DrumMode, target_m: float, level: float) -> None:
        dt = self.t_s - self._last_cmd_s
        self._last_cmd_s = self.t_s
        ref = target_m
        model = self.model
        if model.slew_limit_m_per_s != math.inf:
            step = model.slew_limit_m_per_s * dt
            ref = min(max(target_m, self.servo_ref_m - step), self.servo_ref_m + step)
        if model.actuator_lag_s > 0.0:
            a = 1.0 - math.exp(-dt / model.actuator_lag_s)
            ref = self.servo_ref_m + a * (ref - self.servo_ref_m)
            level = self._force_level + a * (level - self._force_level)
        self._target_m = target_m
        self.servo_ref_m = ref
        self._force_level = level
        self.drum_mode = mode
        self._set_sigma_from_state()
        self._refresh()

    # ----------------------------------------------------------------- inputs
    def _apply_due(self) -> None:
        """Process everything due at ``t_s``; then set ``_next_due_s``."""
        t = self.t_s
        te = t + TIME_EPS_S
        changed = False
        if te >= self._next_op_s:
            if self._intent is not None:
                x_i, v_i = self._intent(t)
                for hook in self._intent_hooks:
                    x_i, v_i = hook(t, x_i, v_i, self)
                if not (math.isfinite(x_i) and math.isfinite(v_i)):
                    raise ValueError(
                        f"operator intent at t = {t:.6g} s is not finite: "
                        f"x = {x_i!r} m, v = {v_i!r} m/s"
                    )
                self._x_intent_m = x_i
                self._f_bone = self._k_h * x_i + self._b_h * v_i
                changed = True
            if self._drum_force_hooks:
                f_extra = sum(hook(self) for hook in self._drum_force_hooks)
                if not math.isfinite(f_extra):
                    raise ValueError(f"drum force at t = {t:.6g} s is not finite: {f_extra!r} N")
                self._f_drum_extra = f_extra
                changed = True
            self._k_op += 1
            self._next_op_s = self._k_op / self.params.operator_rate_hz
        nxt = self._next_op_s
        wall = self.wall
        if wall is not None:
            if te >= self._wall_next_s:
                changed = wall.process(t, self.s[XT], TIME_EPS_S) or changed
                if wall.force_n > 0.0:
                    self.observer.note_contact(self.s[XT], t)
                self._wall_next_s = wall.next_time_s()
            if self._wall_next_s < nxt:
                nxt = self._wall_next_s
        if self._pending_cmds:
            while self._pending_cmds and self._pending_cmds[0][0] <= te:
                _, mode, target, level = self._pending_cmds.pop(0)
                self._apply_command(mode, target, level)
            if self._pending_cmds and self._pending_cmds[0][0] < nxt:
                nxt = self._pending_cmds[0][0]
        self._next_due_s = nxt
        if changed:
            self._refresh_inputs()

    # --------------------------------------------------------------- stepping
    def advance_to(self, t_end_s: float) -> None:
        """Advance the world exactly to ``t_end_s`` (s; finite)."""
        if not math.isfinite(t_end_s):
            raise ValueError(f"advance_to needs a finite time, got {t_end_s!r} s")
        max_step = self.params.max_step_s
        slack = 1e-6 * max_step
        eps = TIME_EPS_S
        track_energy, track_peak = self.model.track_energy, self.model.track_peak
        track = track_energy or track_peak
        obs = self.observer
        t = self.t_s
        while t < t_end_s:
            if t + eps >= self._next_due_s:
                self._apply_due()
            t_next = self._next_due_s
            if t_end_s < t_next:
                t_next = t_end_s
            # cut by max_step only if clearly earlier (no slivers from rounding
            # when the grids coincide)
            t_cap = t + max_step
            if t_cap < t_next - slack:
                t_next = t_cap
            if t_next <= t:
                t_next = t_end_s
            if self._fns or self._own_segment:
                self._segment(t_next)
            else:  # the hot path: one exact step, nothing to locate
                mode = self._mode
                s0 = self.s
                u = self._u
                h = t_next - t
                s1 = mode.step(s0, u, h)
                self.s = s1
                obs.n_segments += 1
                if track:
                    bal = mode._raw_balance.get(h) if track_energy else None
                    if bal is not None and (not track_peak or mode.omega_max_rad_s * h <= 1.0):
                        # inlined common case of _account: compiled balance, simple peak
                        imbalance, w, d = bal(s0, s1, u)
                        obs.energy_injected_j += imbalance
                        obs.work_external_j += w
                        obs.work_exchanged_j += w if w > 0.0 else -w
                        obs.dissipated_j += d
                        if imbalance > obs.energy_worst_piece_j:
                            obs.energy_worst_piece_j = imbalance
                        if track_peak:
                            if s1[XT] > obs.peak_thimble_m:
                                obs.peak_thimble_m = s1[XT]
                                obs.peak_time_s = t_next
                            if s0[VT] > 0.0 and s1[VT] < 0.0:
                                self._peak_inside(mode, s0, u, h, s1, t)
                    else:
                        self._account(mode, s0, u, h, s1, t)
            t = t_next
            self.t_s = t

    def _account(
        self, mode: LinearMode, s0: tuple, u: tuple, h: float, s1: tuple, t0: float
    ) -> None:
        if self.model.track_energy:
            fn = mode.balance_fn(h)
            if fn is not None:
                self.observer.add_piece(*fn(s0, s1, u))
            else:
                self._account_energy(mode, s0, u, h, s1)
        if self.model.track_peak:
            self.observer.note_position(s1[XT], t0 + h)
            if (s0[VT] > 0.0 and s1[VT] < 0.0) or (
                mode.omega_max_rad_s * h > 1.0 and (s0[VT] > 0.0 or s1[VT] < 0.0)
            ):
                self._peak_inside(mode, s0, u, h, s1, t0)

    def _peak_inside(
        self, mode: LinearMode, s0: tuple, u: tuple, h: float, s1: tuple, t0: float
    ) -> None:
        obs = self.observer
        found = piece_maximum(mode, s0, u, h, s1, XT, VT, obs.peak_thimble_m)
        if found is not None:
            obs.peak_thimble_m = found[0]
            obs.peak_time_s = t0 + found[1]

    def _account_energy(self, mode: LinearMode, s0: tuple, u: tuple, h: float, s1: tuple) -> None:
        # Balance in coordinates shifted to the piece's start positions:
        # the same linear physics with small numbers (no cancellation of
        # 1e2 J spring energies about the origin).
        dxb, dxt, dxd = s1[XB] - s0[XB], s1[XT] - s0[XT], s1[XD] - s0[XD]
        k = mode.stiffness
        xr = (s0[XB], s0[XT], s0[XD])
        us = tuple(u[i] - (k[i][0] * xr[0] + k[i][1] * xr[1] + k[i][2] * xr[2]) for i in range(3))
        z0 = (0.0, s0[VB], 0.0, s0[VT], 0.0, s0[VD])
        z1 = (dxb, s1[VB], dxt, s1[VT], dxd, s1[VD])
        e0 = mode.energy(z0)
        e1 = mode.energy(z1)
        w = us[0] * dxb + us[1] * dxt + us[2] * dxd
        d = mode.dissipated(z0, us, h)
        self.observer.add_piece((e1 - e0) - w + d, w, d)

    def _segment(self, t_end: float) -> None:
        s = self.s
        t = self.t_s
        obs = self.observer
        obs.n_segments += 1
        if not self._fns:  # no switching function: one exact step, nothing to locate
            s1 = self._mode.step(s, self._u, t_end - t)
            if self.model.track_energy or self.model.track_peak:
                self._account(self._mode, s, self._u, t_end - t, s1, t)
            self.s = s1
            return
        zero_run = 0
        ignored: set[Switch] = set()
        while True:
            h = t_end - t
            if h <= 0.0:
                break
            mode = self._mode
            u = self._u
            s1 = mode.step(s, u, h)
            fns = [f for f in self._fns if f.tag not in ignored] if ignored else self._fns
            ev = find_first_event(mode, s, u, h, s1, fns) if fns else None
            if ev is None or ev[0] >= h:
                self._account(mode, s, u, h, s1, t)
                s = s1
                break
            tau, fn = ev
            s_ev = mode.state_at(s, u, tau) if tau > 0.0 else s
            self._account(mode, s, u, tau, s_ev, t)
            s = s_ev
            self.s = s
            t = t + tau
            obs.n_events += 1
            zero_run = zero_run + 1 if tau == 0.0 else 0
            if zero_run > MAX_ZERO_LENGTH_SWITCHES:
                ignored.add(fn.tag)
                obs.sticks += 1
                continue
            if fn.tag is Switch.ONSET:
                obs.note_contact(s[XT], t)
            self._switch(fn.tag)
        self.s = s

    # ------------------------------------------------------------- read-outs
    @property
    def finger_deg(self) -> float:
        """Measured finger bend: the thimble's angle (deg)."""
        return m_to_deg(self.s[XT], self.radius_m)

    @property
    def bone_deg(self) -> float:
        return m_to_deg(self.s[XB], self.radius_m)

    @property
    def drum_deg(self) -> float:
        return m_to_deg(self.s[XD], self.radius_m)

    @property
    def intent_deg(self) -> float:
        return m_to_deg(self._x_intent_m, self.radius_m)

    def contact_force_n(self) -> float:
        """Drum contact force on the thimble (N, >0 pushes toward extension)."""
        if not self.contact:
            return 0.0
        s = self.s
        dp = self.drum
        return dp.contact_stiffness_n_per_m * (s[XT] - s[XD]) + dp.contact_damping_n_s_per_m * (
            s[VT] - s[VD]
        )

    def finger_force_n(self) -> float:
        """Total force the device applies to the finger (N, toward extension)."""
        wall = self.wall.force_n if self.wall is not None else 0.0
        return self.contact_force_n() + wall

    def drum_motor_force_n(self) -> float:
        """The motor's force on the drum now (N; servo, saturated or PWM)."""
        if not self._servo:
            return 0.0
        if self.drum_mode is DrumMode.POSITION and self._sigma == 0:
            return self._servo_force_linear()
        return self._f_drum_motor

    def stored_energy_j(self) -> float:
        return self.mode().energy(self.s)

    @property
    def inputs(self) -> tuple[float, float, float]:
        """The held inputs ``(f_bone, f_thimble, f_drum)`` (N) acting now."""
        return self._u
