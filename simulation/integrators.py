"""The usual alternatives to exact stepping, for comparison only (the benchmark).

Rules of this module: nothing in the product path imports it. Each method
integrates exactly the same piecewise-linear problem as :class:`World` — the
same modes, the same held inputs changing at the same breakpoints — so the
only difference is the integrator:

* fixed-step ``euler`` (explicit), ``semi_implicit`` (symplectic Euler),
  ``implicit`` (backward Euler) and ``rk4``: for a linear mode with a held
  input each is an affine map ``s -> M s + N u``, compiled with the same
  float code generator as the exact step (so a step costs the same; only the
  number of steps and the accuracy differ). Contact is switched at step
  ends, where the sign of the gap is checked (no location).
* ``radau`` and ``lsoda``: :func:`scipy.integrate.solve_ivp` on each
  segment, with terminal events on the switching functions (the exact Jacobian
  is supplied), restarted in the new mode after each event.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from .linear import LinearMode, compile_affine
from .world import XT, World

__all__ = ["FIXED_STEP_METHODS", "IVP_METHODS", "ComparisonWorld", "method_matrices"]

FIXED_STEP_METHODS = ("euler", "semi_implicit", "implicit", "rk4")
IVP_METHODS = ("radau", "lsoda")


def method_matrices(method: str, a: np.ndarray, b: np.ndarray, h: float):
    """``(M, N)`` with one step of ``method`` being ``s1 = M s0 + N u``."""
    n = a.shape[0]
    eye = np.eye(n)
    if method == "euler":
        return eye + h * a, h * b
    if method == "implicit":
        inv = np.linalg.inv(eye - h * a)
        return inv, inv @ (h * b)
    if method == "rk4":
        ha = h * a
        ha2 = ha @ ha
        ha3 = ha2 @ ha
        m = eye + ha + ha2 / 2 + ha3 / 6 + ha3 @ ha / 24
        nmat = (eye + ha / 2 + ha2 / 6 + ha3 / 24) @ (h * b)
        return m, nmat
    if method == "semi_implicit":
        # velocities first (from the old state), then positions from the new velocities
        vel = [i for i in range(n) if i % 2 == 1]
        mv = eye.copy()
        nv = np.zeros_like(b)
        for i in vel:
            mv[i] += h * a[i]
            nv[i] = h * b[i]
        mp = eye.copy()
        for i in range(0, n, 2):
            mp[i] += h * a[i]  # a[i] selects the body's own velocity (1 or 0)
        return mp @ mv, mp @ nv
    raise ValueError(f"unknown method {method!r}; known: {FIXED_STEP_METHODS + IVP_METHODS}")


class ComparisonWorld(World):
    """:class:`World` with its exact segment replaced by another integrator.

    Args:
        method: one of :data:`FIXED_STEP_METHODS` or :data:`IVP_METHODS`.
        step_s: the fixed step (each segment is cut into equal steps <= it).
        rtol: relative tolerance for the scipy methods (atol = rtol * 1e-3).
    """

    def __init__(self, *args, method: str, step_s: float = 1e-4, rtol: float = 1e-6, **kw):
        super().__init__(*args, **kw)
        if method not in FIXED_STEP_METHODS + IVP_METHODS:
            raise ValueError(f"unknown method {method!r}")
        self.method = method
        self.step_s = step_s
        self.rtol = rtol
        self._maps: dict[tuple[str, float], Callable] = {}
        self.n_steps = 0

    def _map(self, mode: LinearMode, h: float) -> Callable:
        key = (mode.name, round(h, 12))
        fn = self._maps.get(key)
        if fn is None:
            fn = compile_affine(*method_matrices(self.method, mode.a, mode.b, h))
            self._maps[key] = fn
        return fn

    def _note_peak(self, s: tuple, t: float) -> None:
        if self.track_peak and s[XT] > self.peak_thimble_m:
            self.peak_thimble_m = s[XT]
            self.peak_time_s = t

    def _switch_if_crossed(self, s: tuple, t: float) -> None:
        for fn in self._fns:
            if fn.value(s) >= 0.0:
                if fn.tag == "onset" and self.first_contact_m is None:
                    self.first_contact_m = s[XT]
                    self.first_contact_s = t
                self.n_events += 1
                self._switch(fn.tag)
                return

    def _segment(self, t_end: float) -> None:
        self.n_segments += 1
        if self.method in IVP_METHODS:
            self._ivp_segment(t_end)
            return
        t = self.t_s
        span = t_end - t
        n = max(1, math.ceil(span / self.step_s - 1e-9))
        h = span / n
        s = self.s
        for i in range(n):
            s = self._map(self._mode, h)(s, self._u)
            self.n_steps += 1
            ti = t + (i + 1) * h
            self._note_peak(s, ti)
            if self._fns:
                self._switch_if_crossed(s, ti)
        self.s = s

    def _ivp_segment(self, t_end: float) -> None:
        t = self.t_s
        s = np.asarray(self.s, float)
        ignored: set[str] = set()
        while t < t_end - 1e-15:
            mode = self._mode
            # integrate only the states that move (an inert fixed drum's zero
            # rows stall Radau's step-size control)
            act = [i for i in range(mode.n) if mode.a[i].any() or mode.b[i].any()]
            full = s.copy()
            a = mode.a[np.ix_(act, act)]
            bu = (mode.b @ np.asarray(self._u, float))[act] + mode.a[np.ix_(act, range(mode.n))] @ (
                np.where(np.isin(np.arange(mode.n), act), 0.0, full)
            )

            def rhs(_t: float, y: np.ndarray, a: np.ndarray = a, bu: np.ndarray = bu):
                return a @ y + bu

            events = []
            fns = [fn for fn in self._fns if fn.tag not in ignored]
            for fn in fns:
                c_full = np.asarray(fn.shape.c)
                c = c_full[act]
                d_full = fn.d + float(c_full @ np.where(np.isin(np.arange(mode.n), act), 0.0, full))

                def ev(_t: float, y: np.ndarray, c: np.ndarray = c, d: float = d_full) -> float:
                    return float(c @ y + d)

                ev.terminal = True
                ev.direction = 1.0
                events.append(ev)
            kw = {"jac": a} if self.method == "radau" else {}
            sol = solve_ivp(
                rhs,
                (t, t_end),
                s[act],
                method="Radau" if self.method == "radau" else "LSODA",
                rtol=self.rtol,
                atol=self.rtol * 1e-3,
                events=events or None,
                **kw,
            )
            self.n_steps += sol.t.size

            def expand(y: np.ndarray, full: np.ndarray = full, act: list = act) -> np.ndarray:
                out = full.copy()
                out[act] = y
                return out

            for j in range(sol.t.size):
                self._note_peak(tuple(expand(sol.y[:, j])), float(sol.t[j]))
            hit = None
            for k, te in enumerate(sol.t_events or []):
                if len(te):
                    hit = (float(te[0]), k, sol.y_events[k][0])
            if hit is None:
                s = expand(sol.y[:, -1])
                t = t_end
                break
            t_hit, k, y = hit
            fn = fns[k]
            if t_hit <= t + 1e-15:  # fired at the restart instant: hold (sticking rule)
                ignored.add(fn.tag)
                continue
            t = t_hit
            s = expand(np.asarray(y, float))
            if fn.tag == "onset" and self.first_contact_m is None:
                self.first_contact_m = float(s[XT])
                self.first_contact_s = t
            self.n_events += 1
            self.s = tuple(s.tolist())
            self._switch(fn.tag)
        self.s = tuple(np.asarray(s, float).tolist())
