"""The hand's flags (``--fingers``, ``--surfaces``, ``--object``) resolved into one plan.

Rules of this module: pure (no pyglet, no port). The one-finger flags and
defaults are untouched: without any of these flags vr-pc is today's
one-finger display (:func:`resolve_hand` returns None).

=====================================  ==========================================
flags                                  the hand
=====================================  ==========================================
(none)                                 one finger, ``--surface`` (today)
``--fingers N``                        N fingers, each at ``--surface``
``--surfaces A1,A2,...``               one finger per angle (deg), finger 1 first;
                                       ``A:K`` or ``A:K:B`` gives that finger its
                                       own stiffness (N/m) and damping (N·s/m)
``--fingers N --surfaces A1,..,AN``    the same; the counts must agree
``--object SHAPE:R_MM[@X,Y]``          follows haptic_pc's offer (1..5): each
                                       finger's surface from the object
``--fingers N --object ...``           exactly N fingers, surfaces from the object
=====================================  ==========================================

Every finger shares ``--stiffness``, ``--damping`` (unless ``--surfaces`` gives
a finger its own) and the contact options.
``--surfaces`` and ``--object`` exclude each other and ``--surface``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from protocol import MAX_FINGERS

from .contact_model import (
    DAMPING_MAX_N_S_PER_M,
    STIFFNESS_MAX_N_PER_M,
    SURFACE_MAX_DEG,
    SURFACE_MIN_DEG,
    Surface,
)
from .grasp import GraspObject, surface_angles_deg
from .hand_model import SurfacesFor

__all__ = ["HandPlan", "parse_surfaces", "resolve_hand"]


@dataclass(frozen=True, slots=True)
class HandPlan:
    """What the display shows.

    Attributes:
        fingers: the count it shows (the connection refuses any other offer),
            or None to follow haptic_pc's offer (one object for the hand).
        surfaces: the fingers' surfaces before any offer, finger 1 first.
        surfaces_for: for a following hand, the surfaces of N fingers.
        source: what set the surfaces, for the log (``"--surface"``, ...).
        grasp: the object, when one sets the surfaces (the hand view draws it).
    """

    fingers: int | None
    surfaces: tuple[Surface, ...]
    surfaces_for: SurfacesFor | None
    source: str
    grasp: GraspObject | None = None

    @property
    def log_groups(self) -> int:
        """Finger column groups of the exchange log (see :mod:`vr_pc.exchange_log`)."""
        return MAX_FINGERS if self.fingers is None else self.fingers

    def describe(self) -> str:
        """One line for the log: count and each finger's surface."""
        count = "follows haptic_pc's offer" if self.fingers is None else f"{self.fingers} fingers"
        where = ", ".join(f"{s.position_deg:g}" for s in self.surfaces)
        return f"hand: {count}; surfaces ({self.source}) {where} deg"


#: Each ``--surfaces`` item's fields: (name, unit, lo, hi).
_FIELDS = (
    ("angle", "deg", SURFACE_MIN_DEG, SURFACE_MAX_DEG),
    ("K", "N/m", 0.0, STIFFNESS_MAX_N_PER_M),
    ("B", "N·s/m", 0.0, DAMPING_MAX_N_S_PER_M),
)


def parse_surfaces(text: str) -> tuple[tuple[float, float | None, float | None], ...]:
    """``"40,60:71.42,80:7142:0"`` -> per finger (angle deg, K N/m or None, B N·s/m or None).

    Raises ValueError naming ``--surfaces``, the finger and the field.
    """
    parts = [p.strip() for p in text.split(",")]
    if not 1 <= len(parts) <= MAX_FINGERS:
        raise ValueError(
            f"--surfaces takes 1..{MAX_FINGERS} angles separated by commas, got {len(parts)}"
        )
    out = []
    for i, part in enumerate(parts, 1):
        fields = part.split(":")
        if len(fields) > len(_FIELDS):
            raise ValueError(f"--surfaces: finger {i}'s {part!r} is not ANGLE[:K[:B]]")
        values: list[float | None] = [None, None, None]
        for j, (raw, (name, unit, lo, hi)) in enumerate(zip(fields, _FIELDS, strict=False)):
            raw = raw.strip()
            try:
                x = float(raw)
            except ValueError:
                raise ValueError(
                    f"--surfaces: finger {i}'s {name} {raw!r} is not a number"
                ) from None
            if not math.isfinite(x) or not lo <= x <= hi:
                raise ValueError(
                    f"--surfaces: finger {i}'s {name} {raw!r} must be a finite number "
                    f"{lo:g}..{hi:g} {unit}"
                )
            values[j] = x
        out.append((values[0], values[1], values[2]))
    return tuple(out)  # type: ignore[return-value]


def resolve_hand(
    *,
    fingers: int | None,
    surfaces: str | None,
    surface_flag_given: bool,
    base: Surface,
    grasp: GraspObject | None = None,
) -> HandPlan | None:
    """The plan for these flags, or None for today's one-finger display.

    Args:
        fingers: ``--fingers`` (None when not given).
        surfaces: ``--surfaces`` text (None when not given).
        surface_flag_given: ``--surface`` was given.
        base: the one-finger surface (defaults < scene < flags): its K and B
            go to every finger, its position to every finger of ``--fingers N``.
        grasp: ``--object``'s object (its angles: :func:`vr_pc.grasp.surface_angles_deg`),
            or None.

    Raises ValueError with a one-line message naming the flags (a
    :class:`~vr_pc.grasp.GraspError` for an object a finger cannot grasp).
    """
    if fingers is not None and not (isinstance(fingers, int) and 1 <= fingers <= MAX_FINGERS):
        raise ValueError(f"--fingers must be a whole number 1..{MAX_FINGERS}, got {fingers!r}")
    if surfaces is not None and grasp is not None:
        raise ValueError("--surfaces and --object exclude each other: give one")
    if surface_flag_given and (surfaces is not None or grasp is not None):
        which = "--surfaces" if surfaces is not None else "--object"
        raise ValueError(f"--surface is the one-finger surface: drop it when {which} is given")

    def at(angles: Sequence[float]) -> tuple[Surface, ...]:
        return tuple(Surface(a, base.stiffness_n_per_m, base.damping_n_s_per_m) for a in angles)

    if grasp is not None:
        n = fingers
        first = at(surface_angles_deg(grasp, n if n is not None else MAX_FINGERS))
        src = f"--object {grasp.describe()}"
        if n is not None:
            return HandPlan(n, first, None, src, grasp)
        return HandPlan(None, first, lambda k: at(surface_angles_deg(grasp, k)), src, grasp)
    if surfaces is not None:
        items = parse_surfaces(surfaces)
        if fingers is not None and fingers != len(items):
            raise ValueError(
                f"--fingers {fingers} but --surfaces gives {len(items)} angle(s): "
                "one angle per finger"
            )
        own = tuple(
            Surface(
                a,
                base.stiffness_n_per_m if k is None else k,
                base.damping_n_s_per_m if b is None else b,
            )
            for a, k, b in items
        )
        return HandPlan(len(items), own, None, "--surfaces")
    if fingers is None:
        return None
    return HandPlan(fingers, (base,) * fingers, None, "--surface")
