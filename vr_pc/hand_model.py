"""Several fingers on one display: one contact model per finger.

Rules of this module: pure (no pyglet, no port, no clock: arrival times come
in). Finger i (0-based here, "finger i+1" to a user) has its own
:class:`~vr_pc.contact_model.ContactModel`: its own surface (position, K, B),
its own velocity estimate and zone history, its own surface-class
announcement. What the fingers share is the contact parameters of the one
device (F_max, r, alpha_max, the zone) and the coding, because haptic_pc's
one controller announces one coding for the hand.

A report frame (one beta per finger) is answered by :meth:`HandModel.update`:
slot i of the reply is finger i's model's command for finger i's beta, never
another's. Announcements travel in frames too (a frame has a slot for every
finger): when any finger's model has a surface-class announcement due, the
frame :meth:`HandModel.announcement` returns carries every finger's current
class (``SURFACE_RIGID`` / ``SURFACE_SOFT``), so a finger whose class did not
change simply repeats it.

The finger count is fixed (the display shows N fingers: an offer of another
count is refused by the connection) or, when the surfaces come from one
object (a grasp), follows haptic_pc's offer: :meth:`HandModel.resize` builds
the N fingers' surfaces from ``surfaces_for(N)``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

from protocol import MAX_FINGERS, Status, StatusCode

from .contact_model import ContactModel, ContactParams, ContactState, Surface

__all__ = ["HandModel", "SurfacesFor"]

#: Builds the N fingers' surfaces for a hand of N fingers (a grasp object's rule).
SurfacesFor = Callable[[int], Sequence[Surface]]


def _check_count(n: object) -> int:
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_FINGERS:
        raise ValueError(f"a hand has 1..{MAX_FINGERS} fingers, got {n!r}")
    return n


class HandModel:
    """N contact models, finger i answering slot i.

    Args:
        surfaces: finger i's surface in ``surfaces[i]`` (1..5 of them).
        params: the contact parameters every finger shares (its coding too).
        surfaces_for: when given, the hand follows haptic_pc's finger count:
            :meth:`resize` asks it for the surfaces of N fingers. None: the
            count is ``len(surfaces)`` for good.

    :attr:`models` is replaced as a whole (a tuple), never changed in place,
    so another thread (the renderer) always reads one consistent hand.
    """

    def __init__(
        self,
        surfaces: Sequence[Surface],
        params: ContactParams | None = None,
        *,
        surfaces_for: SurfacesFor | None = None,
    ) -> None:
        _check_count(len(surfaces))
        self._params = params if params is not None else ContactParams()
        self.surfaces_for = surfaces_for
        self.models: tuple[ContactModel, ...] = tuple(
            ContactModel(s, self._params) for s in surfaces
        )

    @classmethod
    def of(cls, model: ContactModel) -> HandModel:
        """A one-finger hand around an existing model (it keeps that very object)."""
        hand = cls((model.surface,), model.params)
        hand.models = (model,)
        return hand

    @property
    def fingers(self) -> int:
        return len(self.models)

    @property
    def follows(self) -> bool:
        """The finger count follows haptic_pc's offer (one object for the hand)."""
        return self.surfaces_for is not None

    @property
    def params(self) -> ContactParams:
        return self._params

    @params.setter
    def params(self, params: ContactParams) -> None:
        self._params = params
        for m in self.models:
            m.params = params

    def set_coding(self, coding: str) -> None:
        """Every finger uses ``coding`` (haptic_pc's controller announced it)."""
        self.params = dataclasses.replace(self._params, coding=coding)

    @property
    def surfaces(self) -> tuple[Surface, ...]:
        return tuple(m.surface for m in self.models)

    def set_surfaces(self, surfaces: Sequence[Surface]) -> None:
        """Replace every finger's surface (same count); the next frame uses them."""
        if len(surfaces) != self.fingers:
            raise ValueError(
                f"{self.fingers} fingers need {self.fingers} surfaces, got {len(surfaces)}"
            )
        for m, s in zip(self.models, surfaces, strict=True):
            m.surface = s

    def resize(self, fingers: int) -> bool:
        """Show ``fingers`` fingers (a following hand); True when the count changed.

        A hand that does not follow keeps its count and raises ValueError for
        another one (the connection refuses such an offer before it gets here).
        """
        n = _check_count(fingers)
        if n == self.fingers:
            return False
        if self.surfaces_for is None:
            raise ValueError(f"this hand shows {self.fingers} fingers, not {n}")
        surfaces = tuple(self.surfaces_for(n))
        if len(surfaces) != n:
            raise ValueError(f"surfaces_for({n}) gave {len(surfaces)} surfaces")
        self.models = tuple(ContactModel(s, self._params) for s in surfaces)
        return True

    def reset(self) -> None:
        """Forget every finger's velocity, zone history and last announcement."""
        for m in self.models:
            m.reset()

    def update(self, betas_deg: Sequence[int], t_s: float) -> tuple[ContactState, ...]:
        """Finger i's contact state for ``betas_deg[i]`` (whole deg), all arriving at ``t_s``."""
        models = self.models
        if len(betas_deg) != len(models):
            raise ValueError(
                f"{len(models)} fingers need {len(models)} betas, got {len(betas_deg)}"
            )
        return tuple(m.update(b, t_s) for m, b in zip(models, betas_deg, strict=True))

    @staticmethod
    def announcement(states: Sequence[ContactState]) -> tuple[Status, ...] | None:
        """The announcement frame's slots when any finger has one due, else None."""
        if all(s.announcement is None for s in states):
            return None
        return tuple(
            Status(StatusCode.SURFACE_RIGID if s.rigid else StatusCode.SURFACE_SOFT) for s in states
        )

    def handle_modes(self, messages: Sequence[Status]) -> None:
        """haptic_pc's per-finger ``MODE_*`` announcement frame: finger i's in slot i."""
        for m, msg in zip(self.models, messages, strict=False):
            m.handle_status(msg.code)
