"""A switching function along the exact solution, and a bound of it over any interval.

Rules of this module: pure arithmetic on one linear mode ``s' = A s + B u``
(``u`` held) and one affine function ``g(s) = c . s + d``; no event logic
(that is :mod:`simulation.events`). The rate ``f = A s + B u`` obeys
``f' = A f``, so with ``A = V diag(lambda) V^-1`` the function is an exact
sum of exponentials from the segment's start::

    g(tau) = g(0) + sum_i m_i Re[ beta_i expm1(lambda_i tau) / lambda_i ]

with ``beta_i = (c . v_i) (w_i . f(0))`` (``w_i``: row ``i`` of ``V^-1``; one
term per real eigenvalue, ``m_i = 1``, one per conjugate pair, ``m_i = 2``; a
zero eigenvalue's term is ``beta_i tau``). From a later instant ``a`` the
same holds with ``beta_i e^(lambda_i a)``. Every mode is counted, real and
complex, slow and fast. :meth:`ModalPath.upper` bounds ``g`` over ``[a, a + L]``
by the smaller of two sums of per-term bounds:

1. a real eigenvalue's term is monotone: its maximum is ``max(0, term(L))``
   (exact); a complex pair's term is at most ``m (|gamma| max(1, |e^(lambda
   L)|) - Re gamma)``, ``gamma = beta / lambda`` (its amplitude: this bounds a
   fast oscillation that cannot reach the surface, however stiff), or, when
   tighter, it is kept as in (2);
2. every term as its chord plus ``m |beta| |lambda| max(1, |e^(lambda L)|)
   L^2 / 8`` (the bound on its second derivative over the piece; the chords
   sum to one straight line, whose maximum is at an end): this tends to
   ``max(g(a), g(a + L))`` like ``L^2``.

Each carries a rounding margin of 1e-9 of the sizes of the terms as used
(the eigenvectors' condition numbers here are 1e2..3e5). Bisection with it
therefore decides every crossing deeper than any floor above rounding.
``expm1`` keeps short pieces exact (``e^x - 1`` would lose ``eps / x``).

A defective matrix (a Jordan block, e.g. a free drum without bearing
friction: eigenvector condition number above 1e10) gets :class:`ExactPath`
instead: states from the matrix exponential, and the Taylor bound ``g(a) +
max(0, g'(a)) L + |cA| |f(a)| e^(mu L) L^2 / 2`` (``mu``: the logarithmic
2-norm of ``A``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["ExactPath", "ModalForm", "ModalPath", "modal_form"]

#: eigenvector condition number above which the matrix counts as defective.
DEFECTIVE_COND = 1e10
#: relative rounding margin on the terms' sizes.
MARGIN_REL = 1e-9
#: piece lengths (s) whose exponentials are kept per form.
MAX_CACHED_LENGTHS = 1024


def _expm1(z: complex) -> complex:
    """``e^z - 1`` without cancellation for small ``|z|``."""
    x, y = z.real, z.imag
    if y == 0.0:
        return complex(math.expm1(x), 0.0)
    s = math.sin(0.5 * y)
    return complex(math.expm1(x) * math.cos(y) - 2.0 * s * s, math.exp(x) * math.sin(y))


def _compile_rows(rows_s: np.ndarray, rows_u: np.ndarray) -> Callable:
    """``(s, u) -> tuple`` of ``rows_s[i] . s + rows_u[i] . u`` (complex constants allowed)."""
    cplx = np.iscomplexobj(rows_s) or np.iscomplexobj(rows_u)
    exprs = []
    for rs, ru in zip(rows_s, rows_u, strict=True):
        terms = []
        for var, row in (("s", rs), ("u", ru)):
            for j, c in enumerate(row):
                c = complex(c) if cplx else float(c)
                if c != 0:
                    terms.append(f"{c!r}*{var}[{j}]")
        exprs.append(" + ".join(terms) if terms else ("0j" if cplx else "0.0"))
    src = f"def rows(s, u):\n    return ({', '.join(exprs)},)\n"
    namespace: dict = {}
    exec(compile(src, "<modal-form>", "exec"), namespace)  # noqa: S102 - generated arithmetic
    return namespace["rows"]


class ModalForm:
    """The modal description of ``c . s`` in one mode (built once per shape)."""

    def __init__(self, a: np.ndarray, b: np.ndarray, c: Sequence[float]) -> None:
        a = np.asarray(a, float)
        b = np.asarray(b, float)
        cv = np.asarray(c, float)
        n = a.shape[0]
        self.a, self.b, self.c = a, b, cv
        self._cache: dict[float, tuple] = {}
        self._weights: dict[float, tuple] = {}
        lam, vec = np.linalg.eig(a)
        cond = float(np.linalg.cond(vec))
        self.defective = not math.isfinite(cond) or cond > DEFECTIVE_COND
        self.ca_norm = float(np.linalg.norm(cv @ a))
        self.mu = max(0.0, float(np.max(np.linalg.eigvalsh(0.5 * (a + a.T)))))
        if self.defective:
            return
        w = np.linalg.inv(vec)
        scale = float(np.max(np.abs(lam))) if n else 0.0
        lams, mults, rows = [], [], []
        for i in range(n):
            li = complex(lam[i])
            if li.imag < 0.0:
                continue  # its conjugate carries the pair
            k_i = (cv @ vec[:, i]) * w[i, :]  # beta_i = k_i . f
            real = li.imag == 0.0
            if abs(li) <= 1e-12 * scale:
                li = 0j  # a zero eigenvalue: a constant drift rate
            lams.append(complex(li.real, 0.0) if real else li)
            mults.append(1.0 if real else 2.0)
            rows.append(k_i)
        self.lambdas: tuple[complex, ...] = tuple(lams)
        self.mults: tuple[float, ...] = tuple(mults)
        self.abs_lambdas = tuple(abs(lm) for lm in lams)
        k = np.array(rows, dtype=complex) if rows else np.zeros((0, n), complex)
        self.betas = _compile_rows(k @ a, k @ b)

    def em1(self, length_s: float) -> tuple[complex, ...]:
        """``expm1(lambda_i L)`` per term (cached per length)."""
        got = self._cache.get(length_s)
        if got is None:
            got = tuple(_expm1(lm * length_s) for lm in self.lambdas)
            if len(self._cache) < MAX_CACHED_LENGTHS:
                self._cache[length_s] = got
        return got

    def crude(self, betas: Sequence[complex], length_s: float, g_a: float) -> float:
        """A cheap, looser upper bound: ``|expm1(lambda t) / lambda| <= min(t, 2 / |lambda|)``
        for a stable eigenvalue, so ``g <= g(a) + sum m |beta| min(L, 2 / |lambda|)``
        (with the rounding margin); inf when an eigenvalue is unstable."""
        w = self._weights.get(length_s)
        if w is None:
            w = tuple(
                math.inf
                if lm.real > 0.0
                else m * (length_s if lm == 0j else min(length_s, 2.0 / alm)) * (1.0 + MARGIN_REL)
                for lm, alm, m in zip(self.lambdas, self.abs_lambdas, self.mults, strict=True)
            )
            if len(self._weights) < MAX_CACHED_LENGTHS:
                self._weights[length_s] = w
        total = g_a
        for beta, wi in zip(betas, w, strict=True):
            total += abs(beta) * wi
        return total

    def rise(self, betas: Sequence[complex], length_s: float) -> float:
        """``g(a + L) - g(a)`` for the modal coefficients ``betas`` at ``a``."""
        total = 0.0
        for lm, m, beta, x in zip(self.lambdas, self.mults, betas, self.em1(length_s), strict=True):
            if lm == 0j:
                total += m * beta.real * length_s
            else:
                total += m * (beta * x / lm).real
        return total

    def rate(self, betas: Sequence[complex], length_s: float) -> float:
        """``g'(a + L)``."""
        return sum(
            m * (beta * (x + 1.0)).real
            for m, beta, x in zip(self.mults, betas, self.em1(length_s), strict=True)
        )

    def shifted(self, betas: Sequence[complex], length_s: float) -> tuple[complex, ...]:
        """The coefficients at ``a + L``."""
        return tuple(beta * (x + 1.0) for beta, x in zip(betas, self.em1(length_s), strict=True))

    def upper(self, betas: Sequence[complex], length_s: float, g_a: float) -> float:
        """An upper bound of ``g`` over ``[a, a + L]`` (the module docstring's two bounds)."""
        L = length_s
        chord_end = extra = size = 0.0  # bound 1
        all_end = all_slack = all_size = 0.0  # bound 2
        for lm, alm, m, beta, x in zip(
            self.lambdas, self.abs_lambdas, self.mults, betas, self.em1(L), strict=True
        ):
            if lm == 0j:
                term = m * beta.real * L
                chord_end += term
                all_end += term
                size += abs(term)
                all_size += abs(term)
                continue
            grow = max(1.0, abs(x + 1.0))
            slack = m * abs(beta) * alm * grow * L * L / 8.0
            gamma = beta / lm
            term = m * (gamma * x).real
            if lm.imag == 0.0:
                if term > 0.0:
                    extra += term
                size += abs(term)
            else:
                amp = m * abs(gamma)
                fast = amp * grow - m * gamma.real
                if fast - max(0.0, term) < slack:
                    extra += fast
                    size += amp * (1.0 + grow)
                else:
                    chord_end += term
                    extra += slack
                    size += abs(term) + slack
            all_end += term
            all_slack += slack
            all_size += abs(term) + slack
        first = max(0.0, chord_end) + extra + MARGIN_REL * size
        second = max(0.0, all_end) + all_slack + MARGIN_REL * all_size
        return g_a + min(first, second)

    def rate_lower(self, betas: Sequence[complex], length_s: float) -> float:
        """A lower bound of ``g'`` over ``[a, a + L]``: the larger of the
        per-term minima (a real term's at an end, a complex pair's at minus
        its amplitude) and the chord of the ends minus the curvature slack."""
        L = length_s
        per_term = start = end = slack = size = 0.0
        for lm, alm, m, beta, x in zip(
            self.lambdas, self.abs_lambdas, self.mults, betas, self.em1(L), strict=True
        ):
            r0 = m * beta.real
            r1 = m * (beta * (x + 1.0)).real
            grow = max(1.0, abs(x + 1.0))
            start += r0
            end += r1
            slack += m * abs(beta) * alm * alm * grow * L * L / 8.0
            per_term += min(r0, r1) if lm.imag == 0.0 else -m * abs(beta) * grow
            size += m * abs(beta) * grow
        return max(per_term, min(start, end) - slack) - MARGIN_REL * size

    def curvature_upper(self, betas: Sequence[complex], length_s: float) -> float:
        """An upper bound of ``g''`` over ``[a, a + L]`` (:meth:`rate_lower` of ``-g''``)."""
        return -self.rate_lower(
            tuple(-b * lm for b, lm in zip(betas, self.lambdas, strict=True)), length_s
        )


class ModalPath:
    """``g`` along one segment from ``(s0, u)``, analytically (no matrix exponentials)."""

    def __init__(self, form: ModalForm, value0: float, s0: Sequence[float], u: Sequence[float]):
        self.form = form
        self.g0 = value0
        self.b0 = form.betas(s0, u)

    def value(self, tau: float) -> float:
        return self.g0 if tau == 0.0 else self.g0 + self.form.rise(self.b0, tau)

    def rate(self, tau: float) -> float:
        return self.form.rate(self.b0, tau)

    def upper(self, a: float, b: float, g_a: float) -> float:
        betas = self.b0 if a == 0.0 else self.form.shifted(self.b0, a)
        if self.form.crude(betas, b - a, g_a) < 0.0:
            return -math.inf  # ruled out by the cheap bound already
        return self.form.upper(betas, b - a, g_a)

    def rate_lower(self, a: float, b: float) -> float:
        betas = self.b0 if a == 0.0 else self.form.shifted(self.b0, a)
        return self.form.rate_lower(betas, b - a)

    def concave(self, a: float, b: float) -> bool:
        """True when ``g'' < 0`` throughout ``[a, b]`` (one maximum at most)."""
        betas = self.b0 if a == 0.0 else self.form.shifted(self.b0, a)
        return self.form.curvature_upper(betas, b - a) < 0.0


class ExactPath:
    """``g`` along one segment on exact states (matrix exponentials), Taylor-bounded."""

    def __init__(self, form: ModalForm, mode, value_fn, rate_fn, s0, u) -> None:
        self.form, self.mode, self.value_fn, self.rate_fn = form, mode, value_fn, rate_fn
        self.s0, self.u = tuple(s0), tuple(u)
        self.g0 = value_fn(s0)

    def _state(self, tau: float):
        return self.s0 if tau == 0.0 else self.mode.state_at(self.s0, self.u, tau)

    def value(self, tau: float) -> float:
        return self.value_fn(self._state(tau))

    def rate(self, tau: float) -> float:
        return self.rate_fn(self._state(tau), self.u)

    def upper(self, a: float, b: float, g_a: float) -> float:
        s = self._state(a)
        rate = self.rate_fn(s, self.u)
        f = self.form.a @ np.asarray(s, float) + self.form.b @ np.asarray(self.u, float)
        L = b - a
        curv = self.form.ca_norm * float(np.linalg.norm(f)) * math.exp(self.form.mu * L)
        return (
            g_a
            + max(0.0, rate) * L
            + curv * L * L / 2.0
            + MARGIN_REL * (abs(rate) * L + curv * L * L)
        )

    def rate_lower(self, a: float, b: float) -> float:
        return -math.inf  # no cheap bound: the search bisects to the time tolerance

    def concave(self, a: float, b: float) -> bool:
        return False


def modal_form(a: np.ndarray, b: np.ndarray, c: Sequence[float]) -> ModalForm:
    """The modal form of ``c . s`` in the mode ``s' = a s + b u``."""
    return ModalForm(a, b, c)
