"""The display machine in the same process as haptic_pc: a lockstep peer.

Rules of this module: pure (no port, no thread, no clock; time comes in with
each byte). It is what :class:`~vr_pc.responder.Responder` does on a real
link, without the I/O: every byte goes through vr_pc's own
:class:`protocol.DisplayConnection`, which alone decodes the handshake,
``STOP``, keep-alives, coding and period announcements and invalid bytes; each beta it
passes on is answered by the :class:`~vr_pc.contact_model.ContactModel`,
followed by the model's surface-class announcement when one is due.

The lockstep runs model a link whose handshake is already done (as the
lockstep's haptic side is), so the connection starts ``OPEN`` as if a
``HELLO`` had been acknowledged before the first cycle.
"""

from __future__ import annotations

import dataclasses

from protocol import (
    Announcement,
    CodingAnnounced,
    DisplayConnection,
    FingerAngle,
    PeerBack,
    PeerStopped,
    PeriodAnnounced,
    StatusCode,
)

from .contact_model import ContactModel

__all__ = ["DisplayPeer"]


class DisplayPeer:
    """``peer(byte, t_s) -> bytes to send back`` for :func:`lockstep.run_lockstep`.

    Args:
        model: the contact model that answers each beta.
        watchdog_s: the display's own link watchdog, s (as vr-pc's).
    """

    def __init__(self, model: ContactModel, *, watchdog_s: float = 0.5) -> None:
        self.model = model
        self.connection = DisplayConnection(coding=model.params.coding, watchdog_s=watchdog_s)
        # the handshake the lockstep assumes done: its HELLO_ACK goes nowhere
        self.connection.receive_data(bytes((int(StatusCode.HELLO),)), 0.0)
        self.connection.data_to_send()

    @property
    def invalid_bytes(self) -> int:
        """Report bytes that were not valid (counted by the connection, never answered)."""
        return self.connection.stats.invalid

    def __call__(self, byte: int, t_s: float) -> tuple[int, ...]:
        answers: list[int] = []
        for ev in self.connection.receive_data(bytes((byte,)), t_s):
            if isinstance(ev, FingerAngle):
                state = self.model.update(ev.beta_deg, t_s)
                answers.append(state.reply_byte)
                if state.announcement is not None:  # after the reply: never instead of it
                    answers.append(state.announcement)
            elif isinstance(ev, Announcement):
                self.model.handle_status(ev.message.code)  # haptic_pc's MODE_*
            elif isinstance(ev, (PeerStopped, PeerBack)):
                self.model.reset()  # the next beta is not differenced across the pause
            elif isinstance(ev, CodingAnnounced) and ev.accepted and ev.coding is not None:
                self.model.params = dataclasses.replace(self.model.params, coding=ev.coding)
            elif isinstance(ev, PeriodAnnounced):
                self.model.params = self.model.params.with_exchange_period(ev.period_ms)
        return tuple(self.connection.data_to_send()) + tuple(answers)
