"""The stability guard: can a soft surface F = K x + B x' be rendered at a given loop rate?

Rules of this module: pure numerics (numpy, scipy), no I/O. Both programs
call it — haptic_pc for the K and B the display announces and its own
control loop, vr_pc for the surface it is about to announce — so each says,
once, what it renders instead of a surface that would limit-cycle.

The exact discrete model (the same construction as
``experiments.contact_semantics.contact_loop_spectral_radius``, built here
so both apps can use it): the finger's bone on the hand's spring and damper
to a fixed intent, the fingertip pad between bone and thimble, the drum
riding on the thimble (its mass and bearing friction added to the
thimble's), and the rendered force held over each sample period ``T``
(zero-order hold, matrix exponential). The law is

    F_k = K x_k + B (x_k - x_{k-n}) / (n T)

with ``x`` the thimble's penetration: ``n = 1`` is the display's law at the
exchange period; the device's local law uses its own velocity estimate, a
backward difference over ``n = velocity_window`` control cycles. The state
is the plant's four and the last ``n`` penetrations; the rendering is
stable when the spectral radius of that map is below ``1 - RHO_MARGIN``.

The hand is the one guess: a real operator's hand stiffness and damping are
not measured. The guard is conservative by asking for stability with every
hand in :data:`HANDS` (the simulated finger's, and one with a quarter of its
hand and pad damping and twice its hand stiffness: a stiffer, livelier
grip). Saturation, the 1-deg wire and PWM's on/off relay are not in the
model (they bound or dither an oscillation, they do not remove it).

A requested surface outside the stable region is rendered as the nearest
stable one: the same K with the largest stable B not above the request when
one exists; else (K above what the loop can hold at any B) the device's local
loop holds it by the drum as a stop, and the display's loop renders the
largest stable K. A surface the display calls rigid is a stop in any case.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

__all__ = [
    "HANDS",
    "RHO_MARGIN",
    "HandModel",
    "Rendering",
    "guard",
    "rest_equilibrium_deg",
    "spectral_radius",
]

#: A rendering is stable when its spectral radius is below 1 - RHO_MARGIN.
RHO_MARGIN = 1e-3


@dataclass(frozen=True, slots=True)
class HandModel:
    """The operator's finger and the drum on it, SI (the simulated finger's by default)."""

    bone_mass_kg: float = 0.02
    hand_stiffness_n_per_m: float = 100.0
    hand_damping_n_s_per_m: float = 2.0
    pad_stiffness_n_per_m: float = 200.0
    pad_damping_n_s_per_m: float = 6.0
    thimble_mass_kg: float = 0.005
    thimble_damping_n_s_per_m: float = 0.0
    drum_mass_kg: float = 0.05
    drum_friction_n_s_per_m: float = 0.5

    def series_stiffness_n_per_m(self) -> float:
        """The hand's spring and the pad in series: what presses the thimble statically."""
        kh, kp = self.hand_stiffness_n_per_m, self.pad_stiffness_n_per_m
        return 1.0 / (1.0 / kh + 1.0 / kp)


#: The hands the guard asks stability for (module docstring).
HANDS: tuple[HandModel, ...] = (
    HandModel(),
    replace(
        HandModel(),
        hand_stiffness_n_per_m=200.0,
        hand_damping_n_s_per_m=0.5,
        pad_damping_n_s_per_m=1.5,
    ),
)


def _check(name: str, value: float, lo: float = 0.0) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if not (math.isfinite(value) and value >= lo):
        raise ValueError(f"{name} must be finite and >= {lo:g}, got {value!r}")
    return float(value)


@lru_cache(maxsize=64)
def _plant(hand: HandModel, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    import scipy.linalg

    h = hand
    mb, mt = h.bone_mass_kg, h.thimble_mass_kg + h.drum_mass_kg
    kh, bh = h.hand_stiffness_n_per_m, h.hand_damping_n_s_per_m
    kp, bp = h.pad_stiffness_n_per_m, h.pad_damping_n_s_per_m
    bt = h.thimble_damping_n_s_per_m + h.drum_friction_n_s_per_m
    aug = np.zeros((5, 5))
    aug[:4, :4] = [
        [0.0, 1.0, 0.0, 0.0],
        [-(kh + kp) / mb, -(bh + bp) / mb, kp / mb, bp / mb],
        [0.0, 0.0, 0.0, 1.0],
        [kp / mt, bp / mt, -kp / mt, -(bp + bt) / mt],
    ]
    aug[3, 4] = -1.0 / mt  # the rendered force pushes the thimble out
    e = scipy.linalg.expm(aug * period_s)
    return e[:4, :4], e[:4, 4]


def spectral_radius(
    k_n_per_m: float,
    b_n_s_per_m: float,
    period_s: float,
    velocity_window: int = 1,
    hand: HandModel | None = None,
) -> float:
    """The sampled contact loop's spectral radius (1 or more: it oscillates or grows)."""
    k = _check("K (N/m)", k_n_per_m)
    b = _check("B (N·s/m)", b_n_s_per_m)
    t = _check("the sample period (s)", period_s)
    if t <= 0.0:
        raise ValueError(f"the sample period must be > 0 s, got {period_s!r}")
    n = velocity_window
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"the velocity window must be a whole number >= 1, got {n!r}")
    phi, gam = _plant(hand or HandModel(), t)
    size = 4 + n  # plant, then x_{k-1} .. x_{k-n}
    law = np.zeros(size)
    law[2] = k + b / (n * t)
    law[3 + n] = -b / (n * t)
    m = np.zeros((size, size))
    m[:4, :4] = phi
    m[:4, :] += np.outer(gam, law)
    m[4, 2] = 1.0
    for i in range(1, n):
        m[4 + i, 3 + i] = 1.0
    return float(np.max(np.abs(np.linalg.eigvals(m))))


def worst_radius(k: float, b: float, period_s: float, velocity_window: int = 1) -> float:
    """The largest spectral radius over :data:`HANDS`."""
    return max(spectral_radius(k, b, period_s, velocity_window, h) for h in HANDS)


def _stable(k: float, b: float, period_s: float, n: int) -> bool:
    return worst_radius(k, b, period_s, n) < 1.0 - RHO_MARGIN


def _largest(ok, lo: float, hi: float, steps: int = 40) -> float:
    """The largest x in [lo, hi] with ok(x), ok(lo) True and ok(hi) False (bisection in log)."""
    a, z = lo, hi
    for _ in range(steps):
        mid = math.sqrt(a * z) if a > 0 else z / 2.0
        if ok(mid):
            a = mid
        else:
            z = mid
        if z - a <= 1e-3 * z:
            break
    return a


@dataclass(frozen=True, slots=True)
class Rendering:
    """What a requested surface is rendered as.

    Attributes:
        requested_k_n_per_m, requested_b_n_s_per_m: the surface asked for.
        k_n_per_m, b_n_s_per_m: what is rendered (the drum's stop: K and B as asked).
        rendered_as: ``"local"`` (the device's loop), ``"display"`` (the
            display's force code at the exchange) or ``"stop"`` (the drum held
            as a position stop).
        rho: the worst spectral radius of what is rendered (0 for a stop).
        requested_rho: the worst spectral radius of the request as asked.
        reason: one line, why (empty when rendered as asked).
    """

    requested_k_n_per_m: float
    requested_b_n_s_per_m: float
    k_n_per_m: float
    b_n_s_per_m: float
    rendered_as: str
    rho: float
    requested_rho: float
    reason: str = ""

    @property
    def changed(self) -> bool:
        return self.reason != ""

    def as_dict(self) -> dict[str, object]:
        return {
            "requested_k_n_per_m": self.requested_k_n_per_m,
            "requested_b_n_s_per_m": self.requested_b_n_s_per_m,
            "k_n_per_m": self.k_n_per_m,
            "b_n_s_per_m": self.b_n_s_per_m,
            "rendered_as": self.rendered_as,
            "rho": self.rho,
            "requested_rho": self.requested_rho,
            "reason": self.reason,
        }

    def line(self) -> str:
        """The one-line statement for the log, the HUD and STATS."""
        head = (
            f"surface K {self.requested_k_n_per_m:g} N/m, B {self.requested_b_n_s_per_m:g} "
            f"N·s/m rendered {self.rendered_as}"
        )
        if not self.changed:
            return f"{head} as asked (rho {self.rho:.3f})"
        return (
            f"{head} as K {self.k_n_per_m:.4g} N/m, B {self.b_n_s_per_m:.4g} N·s/m: {self.reason}"
        )


def guard(
    k_n_per_m: float,
    b_n_s_per_m: float,
    period_s: float,
    *,
    velocity_window: int = 1,
    rigid: bool = False,
    where: str = "local",
) -> Rendering:
    """What a requested surface is rendered as by a loop of ``period_s`` (module docstring).

    ``rigid``: the display holds this surface as a stop (its class): nothing to
    guard. ``where``: ``"local"`` or ``"display"``, named in the result.
    """
    k = _check("K (N/m)", k_n_per_m)
    b = _check("B (N·s/m)", b_n_s_per_m)
    n = velocity_window
    if rigid:
        return Rendering(k, b, k, b, "stop", 0.0, 0.0)
    rho0 = worst_radius(k, b, period_s, n)
    if rho0 < 1.0 - RHO_MARGIN:
        return Rendering(k, b, k, b, where, rho0, rho0)
    rate = f"{1.0 / period_s:.4g} Hz"
    if _stable(k, 0.0, period_s, n):
        b_ok = _largest(lambda x: _stable(k, x, period_s, n), 0.0, b)
        why = (
            f"B {b:g} N·s/m limit-cycles at the {where} loop's {rate} (rho {rho0:.3f}); "
            f"the largest stable B at this K"
        )
        return Rendering(k, b, k, b_ok, where, worst_radius(k, b_ok, period_s, n), rho0, why)
    if where == "local":
        why = (
            f"K {k:g} N/m is above what the local loop at {rate} holds (rho {rho0:.3f}); "
            "the drum holds it as a stop"
        )
        return Rendering(k, b, k, b, "stop", 0.0, rho0, why)
    b_use = b if _stable(1.0, b, period_s, n) else 0.0
    k_ok = _largest(lambda x: _stable(x, b_use, period_s, n), 1.0, k)
    why = (
        f"K {k:g} N/m is above what the {where} loop at {rate} holds (rho {rho0:.3f}); "
        "the largest stable K"
    )
    return Rendering(k, b, k_ok, b_use, where, worst_radius(k_ok, b_use, period_s, n), rho0, why)


def rest_equilibrium_deg(
    k_n_per_m: float, press_deg: float, hand: HandModel | None = None
) -> float:
    """The series-spring rest: how far a finger pressing ``press_deg`` past the surface
    (its intent, deg) rests inside a surface of stiffness K (hand and pad in series
    against K), deg."""
    k = _check("K (N/m)", k_n_per_m)
    press = _check("the press (deg)", press_deg)
    k_eff = (hand or HandModel()).series_stiffness_n_per_m()
    return k_eff / (k_eff + k) * press
