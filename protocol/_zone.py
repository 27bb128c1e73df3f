"""DECAFF-B's bounding zone: how deep it is, and where an entry says the surface is.

Rules of this module: pure arithmetic on the whole-degree betas that crossed
the wire. Both machines evaluate it on the same sequence — vr_pc on the betas
it received, haptic_pc on the betas it sent — so they agree exactly without
another byte on the wire.

The source's zone (``rule="fixed"``) is ``alpha_star`` deep (eq. 5.2). A
finger faster than ``alpha_star / T`` crosses it, and the surface, between
two exchanges (eq. 5.5): the first code the drum sees is already a force
code, and the latch lands where the finger happened to be.

The speed zone (``rule="speed"``, the default) grows with the finger's step
per exchange, ``step = beta_k - beta_(k-1)`` (whole deg, which is beta' T up
to the rounding)::

    depth_k = max(alpha_star, margin * step + 1)

With ``margin = 2`` a finger at constant speed that enters the zone at
exchange k is still at least ``step + 1`` deg short of the surface (it was
outside ``depth_(k-1)`` one step earlier), so the drum has about one whole
exchange period to get there; the ``+ 1`` is the last degree, in which the
display sends a force code instead of a zone code.

Where the entry places the surface: the zone was empty at k-1 and is
occupied at k, and a zone code (not a force code) means the surface is at
least 1 deg ahead, so ``s`` lies in ``(beta_(k-1) + depth_(k-1), beta_k +
depth_k]`` and ``[beta_k + 1, ...)``. :func:`zone_entry_latch_deg` returns the
middle of that interval. For the fixed zone it is ``beta_k + alpha_star -
step / 2``, eq. 5.9 with ``beta' T`` measured in whole degrees. Its error is
at most half the interval's width, ``step / 2 + (depth_k - depth_(k-1)) / 2``:
at constant speed ``step`` varies by the 1-deg rounding, so the bound is
``beta' T / 2 + 1`` deg (plus the 1-deg rounding of the betas themselves
when measured on the true finger).

The drum's braking (``brake_deg``; 0 here, haptic_pc's DECAFF-B default
sets it): a drum moving ahead of
the finger at the finger's speed ``v`` needs ``v**2 / a`` of the finger's
travel to stop and be there first (``a``: its force limit over its mass).
The speed zone leaves ``step + 1`` ahead of the entry; with ``brake_deg =
a * T**2`` the depth is at least ``step + 1 + step**2 / brake_deg``
(:func:`braking_gap_deg`), which is deeper than the plain speed zone only
when ``step > a T**2``, i.e. ``beta' > a T``. Both machines need the same
``brake_deg``, so the display must know the exchange period: haptic_pc
announces it in whole ms in the handshake (:func:`protocol.period_codes`).
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = [
    "ZONE_MARGIN",
    "ZONE_RULES",
    "braking_gap_deg",
    "zone_depth_deg",
    "zone_entry_latch_deg",
]

#: The zone rules: the source's fixed depth, or one that grows with the finger's speed.
ZONE_RULES = ("speed", "fixed")
#: Steps per exchange the speed zone covers (see the module docstring).
ZONE_MARGIN = 2.0
#: The last degree before the surface carries a force code, not a zone code.
_LAST_DEG = 1.0


def _check_rule(rule: str) -> None:
    if rule not in ZONE_RULES:
        raise ValueError(f"zone rule must be one of {', '.join(ZONE_RULES)}, got {rule!r}")


def zone_depth_deg(
    alpha_star_deg: float,
    betas_deg: Sequence[float],
    rule: str = "speed",
    margin: float = ZONE_MARGIN,
    brake_deg: float = 0.0,
) -> float:
    """The zone's depth ahead of the newest beta in ``betas_deg`` (oldest first), deg.

    Needs at least one beta; with one, the step is 0 (a finger not yet seen moving).
    Only flexion (a positive step) deepens the zone.
    """
    _check_rule(rule)
    if not betas_deg:
        raise ValueError("zone_depth_deg needs at least one beta")
    if rule == "fixed" or len(betas_deg) < 2:
        return float(alpha_star_deg)
    step = max(0.0, float(betas_deg[-1]) - float(betas_deg[-2]))
    gap = braking_gap_deg(step, brake_deg)
    return max(float(alpha_star_deg), margin * step + _LAST_DEG, step + _LAST_DEG + gap)


def braking_gap_deg(step_deg: float, brake_deg: float) -> float:
    """The finger travel a drum needs to stop from the finger's speed and be there first, deg.

    ``brake_deg`` is ``a * T**2`` (deg): the drum's braking deceleration ``a``
    (deg/s², its force limit over its mass) times the exchange period
    squared; 0 leaves the term out. A drum moving ahead of the finger at the
    finger's speed ``v = step / T`` stops in ``v**2 / (2 a)`` while the finger,
    still at ``v``, covers ``v**2 / a``: the surface must be known that much
    earlier, ``step**2 / brake_deg``.
    """
    if not brake_deg > 0.0:
        return 0.0
    return step_deg * step_deg / brake_deg


def zone_entry_latch_deg(
    alpha_star_deg: float,
    betas_deg: Sequence[float],
    rule: str = "speed",
    margin: float = ZONE_MARGIN,
    brake_deg: float = 0.0,
) -> float:
    """Where a zone entry at the newest beta places the surface: the middle of its interval, deg.

    ``betas_deg`` are the last betas sent (oldest first; two or three of them
    make the interval exact, one gives ``(beta + 1, beta + depth]``).
    """
    beta = float(betas_deg[-1])
    hi = beta + zone_depth_deg(alpha_star_deg, betas_deg, rule, margin, brake_deg)
    lo = beta + _LAST_DEG
    if len(betas_deg) >= 2:
        prev = betas_deg[:-1]
        lo = max(
            lo, float(prev[-1]) + zone_depth_deg(alpha_star_deg, prev, rule, margin, brake_deg)
        )
    lo = min(lo, hi)  # an inconsistent history (a lost byte): trust the newest depth
    return (lo + hi) / 2.0
