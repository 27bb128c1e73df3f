"""Locating mode switches (contact onset/loss, servo saturation) inside a step.

Rules of this module: a switching function is affine in the state,
``g(s) = c . s + d``; an event is the first instant in a segment where ``g``
rises to ``>= 0``. Its time derivative is affine too,
``g'(s) = (c A) . s + (c B) . u``. The search, on the exact solution of the
current mode, **cannot miss a crossing deeper than**
:data:`PENETRATION_FLOOR_M` (1e-12 m, 7e-10 deg at the fingertip):

1. the whole step is one piece; a piece is ruled out when an upper bound of
   ``g`` over it is negative. The bound (:mod:`simulation.switch_bound`)
   counts every mode, real and complex: a fast real decay (-1487 1/s in
   free flight), a stiff contact's oscillation (its amplitude bounds it
   whatever its frequency), a slow approach (its chord plus a curvature
   slack);
2. a piece whose end has ``g >= 0`` brackets a crossing; any other piece
   that is not ruled out is halved (exact states at the cut, earliest half
   first) until its bound exceeds its ends' values by less than the floor:
   then ``g`` stays below ``max(g(a), g(b)) + floor < floor`` in it. A piece
   whose curvature bound shows ``g'' < 0`` throughout (concave: one maximum
   at most) is decided at once by that maximum (the zero of ``g'``), without
   halving. A sub-floor piece is still examined the old way (a maximum of ``g`` at a zero of
   ``g'``, + to -), which catches most grazes shallower than the floor too;
3. the first bracket is refined with Brent's method on the exact state.

A function that starts a segment on its boundary (``g(0) >= 0``, just after
the opposite switch) fires at once when it is moving inward: the sign of its
first time derivative that stands clear of rounding (``g'``, ``g''``, ...:
a finger at rest on the surface that is pulled away leaves with ``g' = 0``
and ``g''`` or a higher derivative positive; this is "leaving tangentially",
located like entering, whatever the step). Moving away, it is searched from
a tiny offset. With every derivative within rounding of zero it stays (the
world's sticking rule decides).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .linear import LinearMode
from .switch_bound import ExactPath, ModalForm, ModalPath, modal_form

__all__ = [
    "PENETRATION_FLOOR_M",
    "piece_maximum",
    "SwitchFn",
    "SwitchShape",
    "boundary_direction",
    "find_first_event",
    "make_shape",
    "make_switch",
]

#: absolute time tolerance of the root finder (s).
TIME_TOL_S = 1e-15
#: every crossing deeper than this (m, in the units of ``g``) is found.
PENETRATION_FLOOR_M = 1e-12
#: offsets (s) from which a function leaving its boundary is searched.
_LEAVE_OFFSETS_S = (1e-12, 1e-9, 1e-7)
#: pieces shorter than this (s) are not halved again (Brent decides in them).
MIN_PIECE_S = 1e-13
#: pieces one search may examine (a converging bound needs a few dozen).
MAX_PIECES = 20000
_EPS = float(np.finfo(float).eps)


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
    #: an upper bound of ``c . s`` over an interval (every mode counted).
    bound: ModalForm | None = None
    #: ``c A^k`` for k = 0..n-1 (the time derivatives ``g^(k+1) = c A^k f``).
    krylov: np.ndarray | None = None
    a: np.ndarray | None = None
    b: np.ndarray | None = None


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
    """Compile a switching function's state part, its derivative and its bound for ``mode``."""
    cv = np.asarray(c, dtype=float)
    ca = (cv @ mode.a).tolist()
    cb = (cv @ mode.b).tolist()
    rows = np.empty((mode.n, mode.n))
    row = cv
    for k in range(mode.n):
        rows[k] = row
        row = row @ mode.a
    return SwitchShape(
        tag,
        tuple(cv.tolist()),
        _compile_linear(cv.tolist()),
        _compile_linear(ca, cb),
        modal_form(mode.a, mode.b, cv),
        rows,
        mode.a,
        mode.b,
    )


def make_switch(tag: str, c: Sequence[float], d: float, mode: LinearMode) -> SwitchFn:
    """Build a switching function ``c . s + d`` for ``mode``."""
    return SwitchFn(make_shape(tag, c, mode), float(d))


def boundary_direction(shape: SwitchShape, s: Sequence[float], u: Sequence[float]) -> int:
    """Where ``g`` goes from the state ``s``: +1 up, -1 down, 0 nowhere (every
    derivative within rounding of zero). The sign of the first derivative
    ``g^(k) = c A^(k-1) f`` (``f = A s + B u``) above its rounding bound
    (the rounding of ``f`` carried through ``c A^(k-1)``)."""
    a, b, rows = shape.a, shape.b, shape.krylov
    sv = np.asarray(s, float)
    uv = np.asarray(u, float)
    f = a @ sv + b @ uv
    f_round = np.abs(a) @ np.abs(sv) + np.abs(b) @ np.abs(uv) + np.abs(f)
    n = len(sv)
    for k in range(rows.shape[0]):
        d = float(rows[k] @ f)
        tol = 8.0 * (n + 2) * _EPS * float(np.abs(rows[k]) @ f_round)
        if d > tol:
            return 1
        if d < -tol:
            return -1
    return 0


def _root(g_at: Callable[[float], float], a: float, b: float) -> float:
    """The crossing in ``[a, b]`` (``g(a) < 0 <= g(b)``; the ends re-read)."""
    if a > 0.0 and g_at(a) >= 0.0:
        return a
    if g_at(b) < 0.0:
        return b  # the end's sign was rounding: the crossing is at the end
    return brentq(g_at, a, b, xtol=TIME_TOL_S, rtol=8.9e-16)


def _path(mode: LinearMode, fn: SwitchFn, s0: tuple, u: Sequence[float]):
    form = fn.shape.bound
    if form.defective:
        return ExactPath(form, mode, fn.value, fn.rate, s0, u)
    return ModalPath(form, fn.value(s0), s0, u)


def _polish(mode: LinearMode, fn: SwitchFn, s0: tuple, u, t: float, h_s: float) -> float:
    """One Newton step on the exact state (the modal sum's root is within
    rounding of the exact one; this puts the event on the exact trajectory)."""
    if t <= 0.0 or t >= h_s:
        return t
    st = mode.state_at(s0, u, t)
    g = fn.value(st)
    r = fn.rate(st, u)
    if r > 0.0:
        dt = -g / r
        if abs(dt) <= 1e-9 * max(t, 1e-12) + 1e-15:
            t2 = min(max(t + dt, 0.0), h_s)
            if fn.value(mode.state_at(s0, u, t2)) >= 0.0:
                return t2
    return t


def first_crossing(
    mode: LinearMode,
    fn: SwitchFn,
    s0: tuple,
    u: Sequence[float],
    h_s: float,
    s_end: tuple,
    stop_s: float | None = None,
) -> float | None:
    """Earliest ``tau`` in ``[0, h_s]`` where ``fn`` rises to ``>= 0``;
    pieces beginning after ``stop_s`` are not searched. None if there is
    none deeper than :data:`PENETRATION_FLOOR_M`."""
    g0 = fn.value(s0)
    a = 0.0
    path = None
    if g0 >= 0.0:
        direction = boundary_direction(fn.shape, s0, u)
        if direction > 0:
            return 0.0
        if direction == 0:
            return None  # resting on the boundary: the sticking rule decides
        path = _path(mode, fn, s0, u)
        for off in _LEAVE_OFFSETS_S:
            a = min(off, 0.25 * h_s)
            ga = path.value(a)
            if ga < 0.0:
                break
        else:
            return None  # unresolvable from rounding: as resting
    else:
        ga = g0
    gb = fn.value(s_end)
    if gb < 0.0 and path is None:
        # the common case first: one bound over the whole step
        path = _path(mode, fn, s0, u)
        if path.upper(0.0, h_s, ga) < 0.0:
            return None
    if path is None:
        path = _path(mode, fn, s0, u)
    stop = h_s if stop_s is None else stop_s

    def g_at(t: float) -> float:
        return gb if t == h_s else path.value(t)

    pieces = [(a, ga, h_s, gb)]
    examined = 0
    while pieces:
        examined += 1
        if examined > MAX_PIECES:
            raise RuntimeError(
                f"event search for {fn.tag!r} did not settle in {MAX_PIECES} pieces "
                f"(step {h_s:.3g} s): the bound is not converging"
            )
        a, ga, b, gb_ = pieces.pop()
        if a > stop:
            continue
        if gb_ >= 0.0:
            # a crossing in [a, b]; the first one once g is monotone or concave here
            if b - a <= MIN_PIECE_S or path.rate_lower(a, b) > 0.0:
                return _polish(mode, fn, s0, u, _root(g_at, a, b), h_s)
            if path.concave(a, b):
                # one maximum at most; with g(b) >= 0 after it (a root at b too) the
                # first crossing lies before the maximum
                t = _graze(path, g_at, a, b) if path.rate(b) < 0.0 else None
                return _polish(mode, fn, s0, u, _root(g_at, a, b) if t is None else t, h_s)
        else:
            upper = path.upper(a, b, ga)
            if upper < 0.0:
                continue
            if path.concave(a, b):
                # one maximum at most: at the zero of g' (if inside); exact, no halving
                t = _graze(path, g_at, a, b)
                if t is not None:
                    return _polish(mode, fn, s0, u, t, h_s)
                continue
            if upper - max(ga, gb_) < PENETRATION_FLOOR_M or b - a <= MIN_PIECE_S:
                t = _graze(path, g_at, a, b)
                if t is not None:
                    return _polish(mode, fn, s0, u, t, h_s)
                continue
        mid = 0.5 * (a + b)
        gm = path.value(mid)
        pieces.append((mid, gm, b, gb_))  # (when g(mid) >= 0 the left half returns)
        pieces.append((a, ga, mid, gm))
    return None


def _graze(path, g_at: Callable[[float], float], a: float, b: float) -> float | None:
    """A maximum of ``g`` at a zero of ``g'`` (+ to -) in ``[a, b]`` reaching 0, or None."""
    if not (path.rate(a) > 0.0 and path.rate(b) < 0.0):
        return None
    t_peak = brentq(path.rate, a, b, xtol=TIME_TOL_S, rtol=8.9e-16)
    if g_at(t_peak) >= 0.0:
        return _root(g_at, a, t_peak)
    return None


def find_first_event(
    mode: LinearMode,
    s0: tuple,
    u: Sequence[float],
    h_s: float,
    s_end: tuple,
    fns: Sequence[SwitchFn],
) -> tuple[float, SwitchFn] | None:
    """First ``(tau, fn)`` with ``fn`` crossing to ``>= 0`` in ``[0, h_s]``, or None."""
    best: tuple[float, SwitchFn] | None = None
    for fn in fns:
        t = first_crossing(mode, fn, s0, u, h_s, s_end, None if best is None else best[0])
        if t is not None and (best is None or t < best[0]):
            best = (t, fn)
    return best


def _peak_shapes(mode: LinearMode, pos: int, vel: int) -> tuple[SwitchShape, SwitchShape]:
    cache = mode.__dict__.setdefault("_peak_shapes", {})
    key = (pos, vel)
    got = cache.get(key)
    if got is None:
        cx = np.zeros(mode.n)
        cx[pos] = 1.0
        cv = np.zeros(mode.n)
        cv[vel] = -1.0
        got = cache[key] = (make_shape("peak", cx, mode), make_shape("halt", cv, mode))
    return got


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
    ``s[vel]`` going + to -, as ``(value, tau)``; None if none beats ``floor``
    (by more than :data:`PENETRATION_FLOOR_M`, the event search's floor).

    The event search run twice: the first instant ``s[pos]`` rises above
    ``floor``, then the first zero of ``s[vel]`` after it (the maximum); then
    again above that maximum, to the step's end.
    """
    shape_x, shape_v = _peak_shapes(mode, pos, vel)
    best: tuple[float, float] | None = None
    t_o, s_o = 0.0, s0  # the search's origin: the segment's start, then each maximum
    for _ in range(64):
        rest = h_s - t_o
        if rest <= 4.0 * TIME_TOL_S:
            break
        t1 = first_crossing(mode, SwitchFn(shape_x, -floor), s_o, u, rest, s_end)
        if t1 is None or t1 >= rest:
            break
        s1 = mode.state_at(s_o, u, t1) if t1 > 0.0 else s_o
        t2 = first_crossing(mode, SwitchFn(shape_v, 0.0), s1, u, rest - t1, s_end)
        if t2 is None or t2 >= rest - t1:
            break  # still rising at the step's end: the end value is the peak
        t2 = max(t2, 1e-15) if t1 == 0.0 else t2
        s2 = mode.state_at(s1, u, t2)
        x = s2[pos]
        if x > floor:
            best = (x, t_o + t1 + t2)
            floor = x
        t_o, s_o = t_o + t1 + t2, s2
    return best
