"""Locating mode switches (contact onset/loss, servo saturation) inside a step.

Rules of this module: a switching function is affine in the state,
``g(s) = c . s + d``; an event is the first instant in a segment where ``g``
rises to ``>= 0``. Its time derivative is affine too,
``g'(s) = (c A) . s + (c B) . u``, so both are cheap to evaluate at the ends
of a segment. The search, on the exact solution of the current mode:

1. cut the segment into pieces of at most one radian of the mode's fastest
   oscillation (so each piece holds at most one extremum of ``g``);
2. in each piece, a sign change of ``g`` brackets a crossing; if ``g`` stays
   negative but ``g'`` goes from + to -, the piece holds a maximum: find it
   (root of ``g'``, the "velocity zero"), and if ``g >= 0`` there, the
   crossing lies before it. This is what catches a 1 nm grazing contact that
   is negative at both ends of the step;
3. refine the first bracket with Brent's method on the exact state.

A function that starts a segment on its boundary (``g(0) >= 0``, just after
the opposite switch) fires at once only if it is moving inward
(``g'(0) > 0``); otherwise it is searched from a tiny offset. The world
applies the sticking rule on top (see :mod:`simulation.world`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .linear import LinearMode

__all__ = [
    "piece_maximum",
    "SwitchFn",
    "SwitchShape",
    "find_first_event",
    "make_shape",
    "make_switch",
]

#: absolute time tolerance of the root finder (s).
TIME_TOL_S = 1e-15


def _compile_linear(coef: Sequence[float], extra: Sequence[float] = ()) -> Callable:
    """``f(s[, u]) = coef . s (+ extra . u)`` as unrolled float code (zeros skipped)."""
    terms = [f"{c!r}*s[{i}]" if c != 1.0 else f"s[{i}]" for i, c in enumerate(coef) if c != 0.0]
    terms += [f"{c!r}*u[{i}]" if c != 1.0 else f"u[{i}]" for i, c in enumerate(extra) if c != 0.0]
    src = f"def f(s, u=None):\n    return {' + '.join(terms) or '0.0'}\n"
    namespace: dict = {}
    exec(compile(src, "<switch>", "exec"), namespace)  # noqa: S102 - generated arithmetic
    return namespace["f"]


@dataclass(frozen=True, slots=True)
class SwitchShape:
    """The state-dependent part of a switching function in one mode."""

    tag: str
    c: tuple[float, ...]
    value_fn: Callable
    rate_fn: Callable


@dataclass(frozen=True, slots=True)
class SwitchFn:
    """``g(s) = c . s + d``; ``g'(s) = (cA) . s + (cB) . u`` in the current mode."""

    shape: SwitchShape
    d: float

    @property
    def tag(self) -> str:
        return self.shape.tag

    def value(self, s: Sequence[float]) -> float:
        return self.shape.value_fn(s) + self.d

    def rate(self, s: Sequence[float], u: Sequence[float]) -> float:
        return self.shape.rate_fn(s, u)


def make_shape(tag: str, c: Sequence[float], mode: LinearMode) -> SwitchShape:
    """Compile a switching function's state part and its derivative for ``mode``."""
    cv = np.asarray(c, dtype=float)
    ca = (cv @ mode.a).tolist()
    cb = (cv @ mode.b).tolist()
    return SwitchShape(
        tag, tuple(cv.tolist()), _compile_linear(cv.tolist()), _compile_linear(ca, cb)
    )


def make_switch(tag: str, c: Sequence[float], d: float, mode: LinearMode) -> SwitchFn:
    """Build a switching function ``c . s + d`` for ``mode``."""
    return SwitchFn(make_shape(tag, c, mode), float(d))


def _tangent_bound(a: float, b: float, ga: float, gb: float, ra: float, rb: float) -> float:
    """Upper bound of a concave ``g`` on ``[a, b]``: where its end tangents meet.

    A piece is at most one radian of the fastest oscillation around a
    maximum, where the solution is concave, so the bound holds there.
    """
    tau = (gb - ga + ra * a - rb * b) / (ra - rb)
    tau = min(max(tau, a), b)
    return ga + ra * (tau - a)


def _piece_event(
    mode: LinearMode,
    sa: tuple,
    sb: tuple,
    u: Sequence[float],
    a: float,
    b: float,
    fn: SwitchFn,
    s0: tuple,
) -> float | None:
    """Earliest crossing time of ``fn`` in ``[a, b]`` (times from the segment start)."""
    ga = fn.value(sa)
    gb = fn.value(sb)

    def g_at(t: float) -> float:
        return fn.value(mode.state_at(s0, u, t))

    if ga >= 0.0:
        if a == 0.0:
            rate = fn.rate(sa, u)
            if rate > 0.0:
                return 0.0
            # on the boundary moving away: search from a tiny offset
            off = min(1e-12, (b - a) * 1e-3)
            a2 = a + off
            sa = mode.state_at(s0, u, a2)
            ga = fn.value(sa)
            a = a2
            if ga >= 0.0:
                return None  # tangent on the boundary: the sticking rule decides
        else:
            return a
    if gb >= 0.0:
        return brentq(g_at, a, b, xtol=TIME_TOL_S, rtol=8.9e-16)
    ra = fn.rate(sa, u)
    rb = fn.rate(sb, u)
    if ra > 0.0 and rb < 0.0 and _tangent_bound(a, b, ga, gb, ra, rb) >= 0.0:

        def r_at(t: float) -> float:
            return fn.rate(mode.state_at(s0, u, t), u)

        t_peak = brentq(r_at, a, b, xtol=TIME_TOL_S, rtol=8.9e-16)
        if g_at(t_peak) >= 0.0:
            return brentq(g_at, a, t_peak, xtol=TIME_TOL_S, rtol=8.9e-16)
    return None


def _may_cross(fn: SwitchFn, sa: tuple, sb: tuple, u: Sequence[float], dt: float) -> bool:
    """Cheap test: could ``fn`` reach zero in a piece from ``sa`` to ``sb``?"""
    ga = fn.value(sa)
    gb = fn.value(sb)
    if ga >= 0.0 or gb >= 0.0:
        return True
    ra = fn.rate(sa, u)
    if ra <= 0.0:
        return False
    rb = fn.rate(sb, u)
    return rb < 0.0 and _tangent_bound(0.0, dt, ga, gb, ra, rb) >= 0.0


def find_first_event(
    mode: LinearMode,
    s0: tuple,
    u: Sequence[float],
    h_s: float,
    s_end: tuple,
    fns: Sequence[SwitchFn],
) -> tuple[float, SwitchFn] | None:
    """First ``(tau, fn)`` with ``fn`` crossing to ``>= 0`` in ``(0, h_s]``, or None."""
    if not fns:
        return None
    n = mode.substeps(h_s)
    dt = h_s / n
    sa = s0
    for i in range(n):
        last = i == n - 1
        sb = s_end if last else mode.step(sa, u, dt)
        a = i * dt
        b = h_s if last else (i + 1) * dt
        best: tuple[float, SwitchFn] | None = None
        for fn in fns:
            if not _may_cross(fn, sa, sb, u, b - a):
                continue
            t = _piece_event(mode, sa, sb, u, a, b, fn, s0)
            if t is not None and (best is None or t < best[0]):
                best = (t, fn)
        if best is not None:
            return best
        sa = sb
    return None


def piece_maximum(
    mode: LinearMode,
    s0: tuple,
    u: Sequence[float],
    h_s: float,
    s_end: tuple,
    pos: int,
    vel: int,
    floor: float,
) -> tuple[float, float] | None:
    """The largest ``s[pos]`` above ``floor`` inside the step, at a zero of
    ``s[vel]`` going + to -, as ``(value, tau)``; None if none beats ``floor``.

    Same pieces as the event search; a piece is examined only if its end
    tangents (concavity, as in :func:`_tangent_bound`) allow a value above
    ``floor``.
    """
    n = mode.substeps(h_s)
    dt = h_s / n
    sa = s0
    best: tuple[float, float] | None = None
    for i in range(n):
        last = i == n - 1
        sb = s_end if last else mode.step(sa, u, dt)
        va, vb = sa[vel], sb[vel]
        if va > 0.0 and vb < 0.0:
            bound = _tangent_bound(0.0, dt, sa[pos], sb[pos], va, vb)
            if bound > floor:
                a = i * dt

                def v_at(t: float, sa: tuple = sa) -> float:
                    return mode.state_at(sa, u, t)[vel]

                lo, hi = v_at(0.0), v_at(dt)
                if lo > 0.0 and hi < 0.0:
                    t_peak = brentq(v_at, 0.0, dt, xtol=TIME_TOL_S, rtol=8.9e-16)
                else:  # rounding moved the sign to an end
                    t_peak = 0.0 if lo <= 0.0 else dt
                x = mode.state_at(sa, u, t_peak)[pos]
                if x > floor and (best is None or x > best[0]):
                    best = (x, a + t_peak)
                    floor = x
        sa = sb
    return best
