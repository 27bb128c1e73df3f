"""An independent reference for the exact stepper: event-located DOP853 on its own loop.

Rules of this module: for the benchmark and the tests only (nothing in the
product path imports it), and independent of the stepper: it builds its
right-hand side from the parameters (the forces written out, not the modes'
matrices), keeps its own breakpoint loop (operator ticks and the sampled
wall's samples and delayed forces, as the model defines them) and locates
contacts on DOP853's dense output. What it shares with :class:`World` is the
*model*: the parameters, :class:`~simulation.sampled_wall.SampledWall` (the
discrete controller the wall is), the 1e-12 s instant of a breakpoint and
the sticking rule's count. Drums: fixed or none (the hard scenes); a servo
drum is refused.

The integration variable is the displacement from each restart (a stiff
contact's ``k x_t`` and ``k x_d`` would cancel to 1e-16 of 8e3 N in every
evaluation otherwise). A contact crossing is searched on each solver step:
a sign change of the gap at its ends; or both ends clear with a maximum of
the gap inside (its rate + to -) that reaches the surface: a graze inside one
step (``solver_max_step_s``, 2e-5 s by default, keeps one extremum per step
for the contact oscillations here, up to 1.4e5 rad/s). Brent refines it to
1e-16 s.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import scipy.integrate
from scipy.optimize import brentq

from .observer import WorldObserver
from .params import DrumBody, WorldParams, deg_to_m
from .sampled_wall import SampledWall

__all__ = ["ReferenceWorld"]

#: breakpoints closer than this (s) are one instant (the model's rule).
INSTANT_S = 1e-12
#: zero-length switches in a row before a contact is held to the next breakpoint.
MAX_ZERO_LENGTH_SWITCHES = 4
LOCATE_TOL_S = 1e-16
RTOL = 4 * float(np.finfo(float).eps)


class ReferenceWorld:
    """The finger against a fixed drum or a sampled wall, integrated by DOP853."""

    def __init__(
        self,
        params: WorldParams,
        intent: Callable[[float], tuple[float, float]] | None = None,
        *,
        rtol: float = 1e-13,
        atol: float = 1e-16,
        solver_max_step_s: float = 2e-5,
        track_peak: bool = True,
        method: str = "DOP853",
    ) -> None:
        if params.drum is DrumBody.SERVO:
            raise ValueError("the reference driver models a fixed drum or none, not a servo drum")
        fp, dp = params.finger, params.drum_params
        r = fp.radius_m
        self.params = params
        self.intent = intent
        if method not in ("DOP853", "Radau"):
            raise ValueError(f"method must be 'DOP853' or 'Radau' (stiff modes), got {method!r}")
        self.solver_cls = getattr(scipy.integrate, method)
        self.rtol, self.atol, self.max_step = rtol, atol, solver_max_step_s
        self.track_peak = track_peak
        self.m_b = fp.bone_mass_kg
        self.m_t = fp.thimble_mass_kg + (dp.coupled_inertia_kg if params.coupled else 0.0)
        self.k_h, self.b_h = fp.hand_stiffness_n_per_m, fp.hand_damping_n_s_per_m
        self.k_f, self.b_f = fp.pad_stiffness_n_per_m, fp.pad_damping_n_s_per_m
        self.c_t = fp.thimble_damping_n_s_per_m
        self.k_c, self.b_c = dp.contact_stiffness_n_per_m, dp.contact_damping_n_s_per_m
        x0 = deg_to_m(params.initial_deg, r)
        self.x_drum = deg_to_m(params.fixed_drum_deg, r) if params.drum is DrumBody.FIXED else None
        self.s = (x0, 0.0, x0, 0.0, 0.0 if self.x_drum is None else self.x_drum, 0.0)
        self.t_s = 0.0
        self.contact = self.x_drum is not None and x0 >= self.x_drum
        self.wall = SampledWall(params.wall, r) if params.wall is not None else None
        self._f_bone = self.k_h * x0
        self._k_op = 0
        self._next_op = 0.0
        self._wall_next = 0.0
        self.observer = WorldObserver(peak_thimble_m=x0)
        self.n_steps = 0

    # ------------------------------------------------------------ the model
    def _due(self) -> None:
        t = self.t_s
        if t + INSTANT_S >= self._next_op:
            if self.intent is not None:
                x_i, v_i = self.intent(t)
                self._f_bone = self.k_h * x_i + self.b_h * v_i
            self._k_op += 1
            self._next_op = self._k_op / self.params.operator_rate_hz
        if self.wall is not None and t + INSTANT_S >= self._wall_next:
            self.wall.process(t, self.s[2], INSTANT_S)
            if self.wall.force_n > 0.0:
                self.observer.note_contact(self.s[2], t)
            self._wall_next = self.wall.next_time_s()

    def _next_break(self) -> float:
        nxt = self._next_op
        if self.wall is not None:
            nxt = min(nxt, self._wall_next)
        return nxt

    def _rhs(self, s0: tuple, contact: bool) -> Callable:
        """``y' `` for ``y = (x_b, v_b, x_t, v_t) - s0`` with the inputs held."""
        xb0, vb0, xt0, vt0 = s0[:4]
        wall_f = self.wall.force_n if self.wall is not None else 0.0
        k_h, b_h, k_f, b_f, c_t = self.k_h, self.b_h, self.k_f, self.b_f, self.c_t
        k_c, b_c, m_b, m_t = self.k_c, self.b_c, self.m_b, self.m_t
        hand0 = self._f_bone - k_h * xb0
        pad0 = xt0 - xb0
        gap0 = xt0 - self.x_drum if contact else 0.0

        def rhs(_t: float, y: np.ndarray) -> np.ndarray:
            vb, vt = vb0 + y[1], vt0 + y[3]
            pad = k_f * (pad0 + y[2] - y[0]) + b_f * (vt - vb)
            f_b = hand0 - k_h * y[0] - b_h * vb + pad
            f_t = -pad - c_t * vt - wall_f
            if contact:
                f_t -= k_c * (gap0 + y[2]) + b_c * vt
            return np.array((vb, f_b / m_b, vt, f_t / m_t))

        return rhs

    # ----------------------------------------------------------- stepping
    def advance_to(self, t_end_s: float) -> None:
        if not math.isfinite(t_end_s):
            raise ValueError(f"t_end_s must be finite, got {t_end_s!r}")
        while self.t_s < t_end_s:
            if self.t_s + INSTANT_S >= self._next_break():
                self._due()
            t_next = min(self._next_break(), t_end_s)
            if t_next <= self.t_s:
                t_next = t_end_s
            self._segment(t_next)
            self.t_s = t_next
            self.observer.n_segments += 1

    def _segment(self, t_end: float) -> None:
        t = self.t_s
        zero_run = 0
        held = False
        while t < t_end - 1e-15:
            s0 = self.s
            rhs = self._rhs(s0, self.contact)
            sign = 1.0 if not self.contact else -1.0  # g = sign * (x_t - x_d) rises to 0
            g0 = None if self.x_drum is None or held else sign * (s0[2] - self.x_drum)
            solver = self.solver_cls(
                rhs, t, np.zeros(4), t_end, rtol=self.rtol, atol=self.atol, max_step=self.max_step
            )
            hit = self._drive(solver, rhs, s0, g0, sign)
            if hit is None:
                y = solver.y
                self.s = (s0[0] + y[0], s0[1] + y[1], s0[2] + y[2], s0[3] + y[3]) + s0[4:]
                return
            te, y = hit
            self.s = (s0[0] + y[0], s0[1] + y[1], s0[2] + y[2], s0[3] + y[3]) + s0[4:]
            zero_run = zero_run + 1 if te <= t + 1e-15 else 0
            if zero_run > MAX_ZERO_LENGTH_SWITCHES:
                held = True
                self.observer.sticks += 1
                continue
            t = te
            self.observer.n_events += 1
            self.contact = not self.contact
            if self.contact:
                self.observer.note_contact(self.s[2], t)
        return

    def _drive(self, solver, rhs, s0: tuple, g0: float | None, sign: float):
        """Step to the end; the first crossing ``(t, y)`` of the gap, or None."""
        x0, v0 = s0[2], s0[3]
        t_start = solver.t
        y_old = solver.y.copy()
        if g0 is not None:
            g_old = g0
            r_old = sign * (v0 + y_old[3])
            if g_old >= 0.0 and r_old > 0.0:
                return t_start, y_old
        while solver.status == "running":
            msg = solver.step()
            if solver.status == "failed":
                raise RuntimeError(f"reference DOP853 failed at t = {solver.t:.9g} s: {msg}")
            self.n_steps += 1
            t0, t1, y1 = solver.t_old, solver.t, solver.y.copy()
            dense = None
            hit = None
            if g0 is not None:
                g_new = g0 + sign * y1[2]
                r_new = sign * (v0 + y1[3])
                first = t0 == t_start
                rising = g_old < 0.0 <= g_new
                graze = g_old < 0.0 and g_new < 0.0 and r_old > 0.0 and r_new < 0.0
                # starting on the boundary (just switched, or at rest on the
                # surface) and still >= 0 at the step's end: it left at once
                # unless it dipped below and came back
                stayed = first and g_old >= 0.0 and g_new >= 0.0
                if rising or graze or stayed:
                    dense = solver.dense_output()

                    def g(tt: float, sol=dense) -> float:
                        return g0 + sign * float(sol(tt)[2])

                    def rate(tt: float, sol=dense) -> float:
                        return sign * (v0 + float(sol(tt)[3]))

                    if stayed:
                        if r_old <= 0.0 < r_new:
                            t_ext = brentq(rate, t0, t1, xtol=LOCATE_TOL_S, rtol=RTOL)
                            if g(t_ext) < 0.0:
                                te = brentq(g, t_ext, t1, xtol=LOCATE_TOL_S, rtol=RTOL)
                                hit = (te, dense(te))
                        if hit is None:
                            hit = (t0, y_old)
                    else:
                        lo, hi, ok = t0, t1, True
                        if graze:
                            t_ext = brentq(rate, t0, t1, xtol=LOCATE_TOL_S, rtol=RTOL)
                            ok = g(t_ext) >= 0.0
                            hi = t_ext
                        if ok:
                            te = (
                                lo
                                if g(lo) >= 0.0
                                else brentq(g, lo, hi, xtol=LOCATE_TOL_S, rtol=RTOL)
                            )
                            hit = (te, dense(te))
                g_old, r_old = g_new, r_new
            t_stop = t1 if hit is None else hit[0]
            if self.track_peak:
                if v0 + y_old[3] > 0.0 and (v0 + (y1 if hit is None else hit[1])[3]) <= 0.0:
                    dense = dense or solver.dense_output()
                    self._peak(dense, t0, t_stop, x0, v0)
                y_stop = y1 if hit is None else hit[1]
                self.observer.note_position(x0 + float(y_stop[2]), t_stop)
            if hit is not None:
                return hit
            y_old = y1
        return None

    def _peak(self, dense, t0: float, t1: float, x0: float, v0: float) -> None:
        if t1 <= t0:
            return

        def v(tt: float) -> float:
            return v0 + float(dense(tt)[3])

        if not (v(t0) > 0.0 and v(t1) <= 0.0):
            return
        tp = brentq(v, t0, t1, xtol=LOCATE_TOL_S, rtol=4 * np.finfo(float).eps) if v(t1) < 0 else t1
        self.observer.note_position(x0 + float(dense(tp)[2]), tp)
