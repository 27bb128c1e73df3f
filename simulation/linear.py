"""Exact stepping of a linear system with a held input (zero-order hold).

Rules of this module: everything linear lives here, nothing here knows what
a finger is. A :class:`LinearMode` is ``s' = A s + B u`` with ``u`` constant
over a segment, a stored-energy matrix ``P`` (``E = s^T P s / 2``) and a
dissipation matrix ``Q`` (power dissipated ``= s^T Q s``). For a segment of
length ``h`` it provides, exactly up to rounding:

* the state at the end, ``s1 = Phi(h) s0 + Gamma(h) u`` (one matrix
  exponential of the augmented matrix ``[[A, B], [0, 0]]``);
* the energy dissipated over the segment, ``z0^T W(h) z0`` with
  ``z = [s; u]`` (Van Loan's block-exponential integral).

The matrices for a step size are computed once and compiled into a plain
Python function of floats (unrolled, exact zeros skipped): on 6 states that
is several times faster than numpy on tiny arrays (PLATFORM.md, Numerics).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import scipy.linalg

__all__ = [
    "LinearMode",
    "compile_affine",
    "compile_displacement",
    "compile_quadratic",
    "discretise",
    "rate_integral",
    "mass_spring_damper",
]

StepFn = Callable[[Sequence[float], Sequence[float]], tuple]


def mass_spring_damper(
    masses_kg: Sequence[float], k: np.ndarray, c: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """State-space matrices of n point masses joined by springs and dampers.

    State ``(x_0, v_0, x_1, v_1, ...)`` (m, m/s), input one force per mass (N).
    ``k`` (N/m) and ``c`` (N s/m) are the n x n stiffness and damping matrices.
    Returns ``(a, b, p, q)``: ``x' = a x + b u``; stored energy ``x^T p x / 2``
    (kinetic + elastic, J); dissipated power ``x^T q x`` (W).
    """
    n = len(masses_kg)
    a = np.zeros((2 * n, 2 * n))
    b = np.zeros((2 * n, n))
    p = np.zeros((2 * n, 2 * n))
    q = np.zeros((2 * n, 2 * n))
    for i, m in enumerate(masses_kg):
        a[2 * i, 2 * i + 1] = 1.0
        b[2 * i + 1, i] = 1.0 / m
        p[2 * i + 1, 2 * i + 1] = m
        for j in range(n):
            a[2 * i + 1, 2 * j] = -k[i, j] / m
            a[2 * i + 1, 2 * j + 1] = -c[i, j] / m
            p[2 * i, 2 * j] = k[i, j]
            q[2 * i + 1, 2 * j + 1] = c[i, j]
    return a, b, p, q


def discretise(a: np.ndarray, b: np.ndarray, h_s: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi, Gamma)`` of ``s' = A s + B u`` over ``h_s`` with ``u`` held."""
    n, m = b.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = a
    aug[:n, n:] = b
    e = scipy.linalg.expm(aug * h_s)
    # Impose the structural zeros exactly: an entry can be non-zero only if
    # its column reaches its row in the graph of the augmented matrix (the
    # Pade solve may leave 1e-17 crumbs that drift a fixed drum over time).
    reach = (aug != 0.0) | np.eye(n + m, dtype=bool)
    for _ in range(max(1, int(np.ceil(np.log2(n + m))) + 1)):
        reach = reach | ((reach.astype(np.int64) @ reach.astype(np.int64)) > 0)
    e = np.where(reach, e, 0.0)
    for i in range(n):
        if not aug[i].any():
            e[i, :] = 0.0
            e[i, i] = 1.0
    return e[:n, :n].copy(), e[:n, n:].copy()


def rate_integral(a: np.ndarray, h_s: float) -> np.ndarray:
    """``Psi(h) = integral_0^h exp(A t) dt``: the step ``s1 = s0 + Psi(h) (A s0 + B u)``.

    The displacement form of the zero-order-hold step: a state at rest
    (``A s0 + B u = 0``) stays exactly where it is, and rounding scales with
    the motion, not with the state's size. For a stiff mode (eigenvalue
    -2e7 1/s) the affine map's fixed entries carry ``2^k eps`` from the
    exponential's squarings, which a quasi-static state accumulates every
    step (a linear drift, 5e-9 deg in 0.3 s).
    """
    n = a.shape[0]
    aug = np.zeros((2 * n, 2 * n))
    aug[:n, :n] = a
    aug[:n, n:] = np.eye(n)
    e = scipy.linalg.expm(aug * h_s)
    psi = e[:n, n:].copy()
    for i in range(n):
        if not a[i].any():
            psi[i, :] = 0.0
            psi[i, i] = h_s
    return psi


def compile_displacement(psi: np.ndarray, a: np.ndarray, b: np.ndarray) -> StepFn:
    """A function ``(s, u) -> tuple`` computing ``s + psi @ (a @ s + b @ u)`` in floats."""
    n, m = b.shape
    xs = [f"x{j}" for j in range(n)]
    us = [f"u{j}" for j in range(m)]
    lines = [f"    {', '.join(xs)}, = s", f"    {', '.join(us)}, = u"]
    for i in range(n):
        terms = [_term(float(a[i, j]), xs[j]) for j in range(n)]
        terms += [_term(float(b[i, j]), us[j]) for j in range(m)]
        kept = [t for t in terms if t is not None]
        lines.append(f"    f{i} = {' + '.join(kept) if kept else '0.0'}")
    rows = []
    for i in range(n):
        terms = [_term(float(psi[i, j]), f"f{j}") for j in range(n)]
        kept = [t for t in terms if t is not None]
        rows.append(f"x{i} + ({' + '.join(kept)})" if kept else f"x{i}")
    src = "def step(s, u):\n" + "\n".join(lines) + f"\n    return ({', '.join(rows)},)\n"
    namespace: dict = {}
    exec(compile(src, "<exact-step-displacement>", "exec"), namespace)  # noqa: S102
    return namespace["step"]


def dissipation_gramian(a: np.ndarray, b: np.ndarray, q: np.ndarray, h_s: float) -> np.ndarray:
    """``W`` with ``integral_0^h s(t)^T Q s(t) dt = z0^T W z0``, ``z0 = [s0; u]``.

    Van Loan's block exponential overflows on stiff modes (its ``-M^T``
    block grows like ``exp(|lambda| h)``), so it is taken over a short
    ``h / 2^k`` (``|M| h / 2^k <= 1``) and doubled back up:
    ``W(2t) = W(t) + Phi(t)^T W(t) Phi(t)``, ``Phi(2t) = Phi(t)^2``.
    """
    n, m = b.shape
    k = n + m
    mz = np.zeros((k, k))
    mz[:n, :n] = a
    mz[:n, n:] = b
    qz = np.zeros((k, k))
    qz[:n, :n] = q
    norm = float(np.max(np.sum(np.abs(mz), axis=1))) if k else 0.0
    doublings = max(0, math.ceil(math.log2(norm * h_s))) if norm * h_s > 1.0 else 0
    tau = h_s / 2.0**doublings
    big = np.zeros((2 * k, 2 * k))
    big[:k, :k] = -mz.T
    big[:k, k:] = qz
    big[k:, k:] = mz
    e = scipy.linalg.expm(big * tau)
    phi = e[k:, k:]
    w = phi.T @ e[:k, k:]
    for _ in range(doublings):
        w = w + phi.T @ w @ phi
        phi = phi @ phi
    return 0.5 * (w + w.T)


def _term(coef: float, var: str) -> str | None:
    if coef == 0.0:
        return None
    if coef == 1.0:
        return var
    return f"{coef!r}*{var}"


def compile_affine(phi: np.ndarray, gamma: np.ndarray) -> StepFn:
    """A function ``(s, u) -> tuple`` computing ``phi @ s + gamma @ u`` in floats."""
    n, m = gamma.shape
    xs = [f"x{j}" for j in range(n)]
    us = [f"u{j}" for j in range(m)]
    rows = []
    for i in range(n):
        terms = [_term(float(phi[i, j]), xs[j]) for j in range(n)]
        terms += [_term(float(gamma[i, j]), us[j]) for j in range(m)]
        kept = [t for t in terms if t is not None]
        rows.append(" + ".join(kept) if kept else "0.0")
    src = (
        "def step(s, u):\n"
        f"    {', '.join(xs)}, = s\n"
        f"    {', '.join(us)}, = u\n"
        f"    return ({', '.join(rows)},)\n"
    )
    namespace: dict = {}
    exec(compile(src, "<exact-step>", "exec"), namespace)  # noqa: S102 - generated arithmetic
    return namespace["step"]


def compile_quadratic(mat: np.ndarray, scale: float = 1.0) -> Callable[[Sequence[float]], float]:
    """A function ``z -> scale * z^T mat z`` (mat symmetric), unrolled in floats."""
    k = mat.shape[0]
    zs = [f"z{j}" for j in range(k)]
    terms = []
    for i in range(k):
        if mat[i, i] != 0.0:
            terms.append(f"{scale * float(mat[i, i])!r}*z{i}*z{i}")
        for j in range(i + 1, k):
            if mat[i, j] != 0.0:
                terms.append(f"{2.0 * scale * float(mat[i, j])!r}*z{i}*z{j}")
    src = f"def quad(z):\n    {', '.join(zs)}, = z\n    return {' + '.join(terms) or '0.0'}\n"
    namespace: dict = {}
    exec(compile(src, "<quadratic>", "exec"), namespace)  # noqa: S102 - generated arithmetic
    return namespace["quad"]


class LinearMode:
    """One linear mode of a piecewise-linear system, with cached exact steps.

    ``step(s, u, h)`` is exact for held ``u``; step sizes seen before use a
    compiled float function, others (lengths cut by events) fall back to a
    fresh matrix exponential. ``energy(s)`` is the stored energy (J),
    ``dissipated(s, u, h)`` the energy dissipated over the step (J).
    """

    #: step sizes kept per mode (grid steps and the few phases between
    #: interleaved grids repeat; event cuts do not).
    MAX_CACHED = 2048
    #: uses of a step size before it is compiled to float code (compiling
    #: costs about as much as 40 numpy steps).
    COMPILE_AFTER = 8
    #: step lengths share a cached step when equal after rounding to this
    #: many decimals of a second (the cache quantum, 1e-12 s).
    QUANTUM_DIGITS = 12
    #: the clock debt (s) at which the accumulated residuals are stepped
    #: (the clock's own rounding near t = 4 s is 9e-16 s).
    DEBT_LIMIT_S = 5e-16
    #: step lengths share a cached matrix when equal after rounding to this
    #: many decimals of a second (the cache quantum, 1e-12 s).
    QUANTUM_DIGITS = 12
    #: residuals (s) below this are not stepped: 1e-18 s moves a 1 m/s
    #: fingertip by 1e-18 m (7e-17 deg), far below the clock's own rounding
    #: (1e-16 s near t = 1 s).
    RESIDUAL_NEGLIGIBLE_S = 1e-18

    def __init__(
        self,
        a: np.ndarray,
        b: np.ndarray,
        p: np.ndarray,
        q: np.ndarray,
        name: str = "",
    ) -> None:
        self.a = np.asarray(a, dtype=float)
        self.b = np.asarray(b, dtype=float)
        self.p = np.asarray(p, dtype=float)
        self.q = np.asarray(q, dtype=float)
        self.name = name
        self.n, self.m = self.b.shape
        self._steps: dict[float, StepFn] = {}
        self._raw_steps: dict[float, tuple[StepFn, float]] = {}
        self._raw_balance: dict[float, Callable] = {}
        self._mats: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self._diss: dict[float, Callable] = {}
        self._diss_mats: dict[float, np.ndarray] = {}
        self._seen: dict[float, int] = {}
        self._disp_steps: dict[float, StepFn] = {}
        self._disp_seen: dict[float, int] = {}
        self._psi: dict[float, np.ndarray] = {}
        self._balance: dict[float, Callable] = {}
        self._raw_seen: dict[float, int] = {}
        self._at_key: tuple | None = None
        self._at_points: list[tuple[float, np.ndarray]] = []
        self._powers: np.ndarray | None = None
        self._factorials: np.ndarray | None = None
        #: residual time (s) the rounded steps still owe the world's clock.
        self._debt_s = 0.0
        #: ``(s, u) -> A s + B u`` in floats (pays the debt).
        self._derivative_fn = compile_affine(self.a, self.b)
        self._balance_w: dict[float, np.ndarray] = {}
        self._raw_seen: dict[float, int] = {}
        #: ``(s, u) -> A s + B u`` in floats (steps a residual to first order:
        #: the second-order term, ``d^2/2`` times the jerk, is below 1e-16 m/s)
        self._derivative_fn = compile_affine(self.a, self.b)
        #: ``factory(W(h)) -> balance(s0, s1, u)``: a compiled per-step energy
        #: balance for repeated step sizes (set by the owner of the mode).
        self.balance_factory: Callable[[np.ndarray], Callable] | None = None
        self.energy = compile_quadratic(self.p, 0.5)
        eig = np.linalg.eigvals(self.a) if self.n else np.zeros(0)
        #: fastest oscillation (rad/s): sets how finely events are searched.
        self.omega_max_rad_s = float(np.max(np.abs(eig.imag))) if eig.size else 0.0
        #: largest |eigenvalue| (1/s): the reach of the series in state_at.
        self.spectral_radius_per_s = float(np.max(np.abs(eig))) if eig.size else 0.0
        finite = eig.real[np.isfinite(eig.real)]
        self.decay_max_per_s = float(np.max(-finite)) if finite.size else 0.0

    def step(self, s: Sequence[float], u: Sequence[float], h_s: float) -> tuple:
        """State after ``h_s`` seconds with ``u`` held (exact).

        Grid steps differ in their last bits (``k/1000 - (k-1)/1000``, and
        differences of times near 60 s carry 1e-14 s of rounding); they share
        one cached step, keyed and computed at ``h_s`` rounded to the cache
        quantum (1e-12 s). The residual ``h_s - rounded`` is not dropped: it
        is added to the mode's clock debt, and once the debt exceeds
        :attr:`DEBT_LIMIT_S` it is stepped (to first order, ``s += debt *
        (A s + B u)``; the next term is below 1e-25 m here) and cleared. So
        the physics keeps the world's clock to within 5e-16 s (3.6e-13 deg
        at 1 m/s; 5e-13 deg at the fastest grasp's 1.4 m/s), on any grid: a
        grid that does not divide 1 ms (1/3 ms rounds 3.3e-16 s short each
        step, other lengths up to 5e-13 s) used to lag without bound (1e-10
        deg over a fraction of a second). A raw length whose residual alone
        exceeds the limit has it folded into its compiled step instead. On
        a grid the quantum divides, the residuals are the clock's own
        rounding, which telescopes: the debt stays small. Lengths seen once
        use a fresh exponential; repeated ones a cached matrix, then compiled
        float code.
        """
        if self.spectral_radius_per_s * h_s > self.STIFF_RHO_H:
            return self._step_stiff(s, u, h_s)
        hit = self._raw_steps.get(h_s)
        if hit is not None:
            fn, delta = hit
            if delta != 0.0:
                if (delta > self.DEBT_LIMIT_S or delta < -self.DEBT_LIMIT_S) and self._fold(h_s):
                    return self._raw_steps[h_s][0](s, u)
                debt = self._debt_s + delta
                if debt > self.DEBT_LIMIT_S or debt < -self.DEBT_LIMIT_S:
                    self._debt_s = 0.0
                    return self._pay(fn(s, u), u, debt)
                self._debt_s = debt
            return fn(s, u)
        h_raw = h_s
        if h_s > 1e-9:
            h_s = round(h_s, self.QUANTUM_DIGITS)
        delta = h_raw - h_s
        fn = self._steps.get(h_s)
        if fn is None:
            seen = self._seen.get(h_s, 0) + 1
            if len(self._seen) < self.MAX_CACHED or h_s in self._seen:
                self._seen[h_s] = seen
            mats = self._mats.get(h_s)
            if mats is None:
                mats = discretise(self.a, self.b, h_s)
                if seen >= 2 and len(self._mats) < self.MAX_CACHED:
                    self._mats[h_s] = mats
            elif seen >= self.COMPILE_AFTER:
                fn = compile_affine(*mats)
                self._steps[h_s] = fn
            if fn is None:
                phi, gamma = mats
                s1 = tuple((phi @ np.asarray(s, float) + gamma @ np.asarray(u, float)).tolist())
                return self._settle(s1, u, delta)
        elif len(self._raw_steps) < 4 * self.MAX_CACHED:
            self._raw_steps[h_raw] = (fn, delta)
        return self._settle(fn(s, u), u, delta)

    #: ``spectral radius x step`` above which a step uses the displacement
    #: form (:func:`rate_integral`); the default contact mode (4.4e3 1/s) at
    #: 1 ms is 4.4 and keeps the affine map.
    STIFF_RHO_H = 100.0

    def _step_stiff(self, s: Sequence[float], u: Sequence[float], h_s: float) -> tuple:
        """:meth:`step` in the displacement form (cached per quantised length, then compiled)."""
        h_raw = h_s
        if h_s > 1e-9:
            h_s = round(h_s, self.QUANTUM_DIGITS)
        fn = self._disp_steps.get(h_s)
        if fn is None:
            seen = self._disp_seen.get(h_s, 0) + 1
            if len(self._disp_seen) < self.MAX_CACHED or h_s in self._disp_seen:
                self._disp_seen[h_s] = seen
            psi = self._psi.get(h_s)
            if psi is None:
                psi = rate_integral(self.a, h_s)
                if seen >= 2 and len(self._psi) < self.MAX_CACHED:
                    self._psi[h_s] = psi
            if seen >= self.COMPILE_AFTER and h_s in self._psi:
                fn = compile_displacement(psi, self.a, self.b)
                self._disp_steps[h_s] = fn
            else:
                sv = np.asarray(s, float)
                f = self.a @ sv + self.b @ np.asarray(u, float)
                return self._settle(tuple((sv + psi @ f).tolist()), u, h_raw - h_s)
        return self._settle(fn(s, u), u, h_raw - h_s)

    @property
    def clock_debt_s(self) -> float:
        """The residual time (s) the rounded steps still owe the world's clock (state:
        it is paid on a later step, see :meth:`step`)."""
        return self._debt_s

    @clock_debt_s.setter
    def clock_debt_s(self, debt_s: float) -> None:
        self._debt_s = float(debt_s)

    def _fold(self, h_raw: float) -> bool:
        """A raw length whose residual alone exceeds the debt limit would pay
        on every step: once it recurs, fold its residual into one compiled
        step (``R Phi``, ``R Gamma + G``, second order in the residual ``d``:
        the next term, ``d^3`` times the state's third derivative, is below
        1e-24 of the state here). True when the raw length now has one."""
        n = self._raw_seen.get(h_raw, 0) + 1
        if len(self._raw_seen) < 4 * self.MAX_CACHED:
            self._raw_seen[h_raw] = n
        if n < self.COMPILE_AFTER:
            return False
        h_q = round(h_raw, self.QUANTUM_DIGITS)
        mats = self._mats.get(h_q)
        if mats is None:
            return False
        delta = h_raw - h_q
        phi, gamma = mats
        ad = self.a * delta
        r = np.eye(self.n) + ad + ad @ ad / 2.0
        g = (np.eye(self.n) + ad / 2.0) @ self.b * delta
        self._raw_steps[h_raw] = (compile_affine(r @ phi, r @ gamma + g), 0.0)
        return True

    def _settle(self, s1: tuple, u: Sequence[float], delta_s: float) -> tuple:
        debt = self._debt_s + delta_s
        if debt > self.DEBT_LIMIT_S or debt < -self.DEBT_LIMIT_S:
            self._debt_s = 0.0
            return self._pay(s1, u, debt)
        self._debt_s = debt
        return s1

    def _pay(self, s1: tuple, u: Sequence[float], debt_s: float) -> tuple:
        d = self._derivative_fn(s1, u)
        return tuple(x + debt_s * dx for x, dx in zip(s1, d, strict=True))

    def state_at(self, s: Sequence[float], u: Sequence[float], tau_s: float) -> tuple:
        """State after ``tau_s`` (any length; for event and peak location).

        A root finder asks for many instants after the same start ``(s, u)``;
        each exact answer is kept as a checkpoint, and an instant within
        ``1 / rho`` (``rho``: the spectral radius of ``A``) of one is reached
        from it by the exponential series ``x + sum tau^k/k! A^(k-1) f``,
        30 terms, used when the last is below 1e-17 of the sum (else the matrix
        exponential is used): the same exact solution, several times cheaper
        than a fresh exponential.
        """
        if tau_s == 0.0:
            return tuple(s)
        key = (tuple(s), tuple(u))
        if key != self._at_key:
            self._at_key = key
            self._at_points = []
        near = None
        for tj, sj in self._at_points:
            if abs(tau_s - tj) * self.spectral_radius_per_s <= 1.0 and (
                near is None or abs(tau_s - tj) < abs(tau_s - near[0])
            ):
                near = (tj, sj)
        if near is not None:
            got = self._series(near[1], key[1], tau_s - near[0])
            if got is not None:
                return got
        sv = np.asarray(s, float)
        if self.spectral_radius_per_s * tau_s > self.STIFF_RHO_H:
            out = sv + rate_integral(self.a, tau_s) @ (self.a @ sv + self.b @ np.asarray(u, float))
        else:
            phi, gamma = discretise(self.a, self.b, tau_s)
            out = phi @ sv + gamma @ np.asarray(u, float)
        if len(self._at_points) < 16:
            self._at_points.append((tau_s, out))
        return tuple(out.tolist())

    #: terms of the exponential series in :meth:`state_at` (1/30! = 4e-33).
    SERIES_TERMS = 30

    def _series(self, x: np.ndarray, u: Sequence[float], dt: float) -> tuple | None:
        if self._powers is None:
            k = self.SERIES_TERMS
            powers = np.empty((k, self.n, self.n))
            powers[0] = np.eye(self.n)
            for i in range(1, k):
                powers[i] = powers[i - 1] @ self.a
            self._powers = powers
            self._factorials = np.array([math.factorial(i) for i in range(1, k + 1)], float)
        f = self.a @ x + self.b @ np.asarray(u, float)
        c = dt ** np.arange(1, self.SERIES_TERMS + 1) / self._factorials
        acc = x + np.tensordot(c, self._powers, axes=1) @ f
        last = c[-1] * (self._powers[-1] @ f)  # the last term: the truncation's size
        if float(np.max(np.abs(last))) > 1e-17 * (float(np.max(np.abs(acc))) + 1e-300):
            return None
        return tuple(acc.tolist())

    def dissipated(self, s: Sequence[float], u: Sequence[float], h_s: float) -> float:
        """Energy (J) dissipated by the mode's dampers over ``h_s`` from ``s``
        (the quantised length's integral plus the residual's, as in :meth:`step`)."""
        h_raw = h_s
        if h_s > 1e-9:
            h_s = round(h_s, self.QUANTUM_DIGITS)
        delta = h_raw - h_s
        if abs(delta) > self.RESIDUAL_NEGLIGIBLE_S:
            # d/dh of the integral is the power at the end: delta * s(h)^T Q s(h)
            mats = self._mats.get(h_s) or discretise(self.a, self.b, h_s)
            end = mats[0] @ np.asarray(s, float) + mats[1] @ np.asarray(u, float)
            return self._dissipated_q(s, u, h_s) + delta * float(end @ self.q @ end)
        return self._dissipated_q(s, u, h_s)

    def _dissipated_q(self, s: Sequence[float], u: Sequence[float], h_s: float) -> float:
        fn = self._diss.get(h_s)
        if fn is not None:
            return fn(tuple(s) + tuple(u))
        w = self._diss_mats.get(h_s)
        seen = self._seen.get(h_s, 0)
        if w is None:
            w = dissipation_gramian(self.a, self.b, self.q, h_s)
            if seen >= 2 and len(self._diss_mats) < self.MAX_CACHED:
                self._diss_mats[h_s] = w
        elif seen >= self.COMPILE_AFTER:
            fn = compile_quadratic(w)
            self._diss[h_s] = fn
            return fn(tuple(s) + tuple(u))
        z = np.asarray(tuple(s) + tuple(u), float)
        return float(z @ w @ z)

    def balance_fn(self, h_s: float) -> Callable | None:
        """The compiled energy balance for a repeated step size, else None."""
        fn = self._raw_balance.get(h_s)
        if fn is not None:
            return fn
        h_raw = h_s
        if h_s > 1e-9:
            h_s = round(h_s, self.QUANTUM_DIGITS)
        fn = self._balance.get(h_s)
        if fn is None and self.balance_factory is not None and h_s in self._steps:
            w = dissipation_gramian(self.a, self.b, self.q, h_s)
            self._balance_w[h_s] = w
            fn = self.balance_factory(w)
            self._balance[h_s] = fn
        delta = h_raw - h_s
        if fn is not None and abs(delta) > self.RESIDUAL_NEGLIGIBLE_S:
            if len(self._raw_balance) >= 4 * self.MAX_CACHED:
                return None  # the caller balances with dissipated() instead
            # W(h + d) = W(h) + d Phi_z^T Q_z Phi_z (the residual's integral)
            phi, gamma = self._mats[h_s]
            n, m = self.n, self.m
            phi_z = np.zeros((n + m, n + m))
            phi_z[:n, :n], phi_z[:n, n:], phi_z[n:, n:] = phi, gamma, np.eye(m)
            q_z = np.zeros((n + m, n + m))
            q_z[:n, :n] = self.q
            fn = self.balance_factory(self._balance_w[h_s] + delta * (phi_z.T @ q_z @ phi_z))
        if fn is not None and len(self._raw_balance) < 4 * self.MAX_CACHED:
            self._raw_balance[h_raw] = fn
        return fn

    def derivative(self, s: Sequence[float], u: Sequence[float]) -> np.ndarray:
        """``A s + B u`` (numpy; for the comparison integrators)."""
        return self.a @ np.asarray(s, float) + self.b @ np.asarray(u, float)

    def substeps(self, h_s: float) -> int:
        """How many pieces to cut ``h_s`` into so that each holds at most one
        extremum of a switching function (one radian of the fastest mode)."""
        if self.omega_max_rad_s == 0.0:
            return 1
        return max(1, math.ceil(h_s * self.omega_max_rad_s - 1e-9))
