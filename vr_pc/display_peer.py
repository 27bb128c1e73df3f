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

Several fingers: given a :class:`~vr_pc.hand_model.HandModel` of N >= 2, the
peer's connection starts with N fingers agreed (as if haptic_pc's offer of N
had been accepted), and each complete report frame is answered by the reply
frame (slot i from finger i's model) and, when due, the surface-class
announcement frame, exactly as :class:`~vr_pc.responder.Responder` answers
on a real link; haptic_pc's per-finger ``MODE_*`` frames reach each finger.
The bytes of a frame before its end are answered by nothing (the frame is
not complete yet).
"""

from __future__ import annotations

import dataclasses

from protocol import (
    CODING_CODES,
    OFFER_CODES,
    Announcement,
    AnnouncementFrame,
    CodingAnnounced,
    DisplayConnection,
    FingerAngle,
    PeerBack,
    PeerStopped,
    PeriodAnnounced,
    ReportFrame,
    StatusCode,
)

from .contact_model import ContactModel
from .hand_model import HandModel

__all__ = ["DisplayPeer"]


class DisplayPeer:
    """``peer(byte, t_s) -> bytes to send back`` for :func:`lockstep.run_lockstep`.

    Args:
        model: the contact model that answers each beta, or a hand (one model
            per finger: report frames, see the module docstring).
        watchdog_s: the display's own link watchdog, s (as vr-pc's).
    """

    def __init__(self, model: ContactModel | HandModel, *, watchdog_s: float = 0.5) -> None:
        self.hand = model if isinstance(model, HandModel) else HandModel.of(model)
        self.model = self.hand.models[0]
        n = self.hand.fingers
        self.connection = DisplayConnection(
            coding=self.model.params.coding, watchdog_s=watchdog_s, fingers=n
        )
        # the handshake the lockstep assumes done: its HELLO_ACK (and for a hand, the
        # coding and finger-count answers) go nowhere
        hello = [int(StatusCode.HELLO)]
        if n > 1:
            hello += [int(CODING_CODES[self.model.params.coding]), int(OFFER_CODES[n])]
        self.connection.receive_data(bytes(hello), 0.0)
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
                answers += state.impedance  # the local coding's K and B, after the class
            elif isinstance(ev, ReportFrame):
                conn = self.connection
                states = self.hand.update([b.beta_deg for b in ev.betas], t_s)
                answers += conn.send_frame([s.command for s in states], ev.seq)
                slots = self.hand.announcement(states)
                if slots is not None:  # after the reply frame: never instead of it
                    answers += conn.send_announcement_frame(slots)
            elif isinstance(ev, AnnouncementFrame):
                self.hand.handle_modes(ev.messages)  # haptic_pc's MODE_* per finger
            elif isinstance(ev, Announcement):
                self.model.handle_status(ev.message.code)  # haptic_pc's MODE_*
            elif isinstance(ev, (PeerStopped, PeerBack)):
                self.hand.reset()  # the next beta is not differenced across the pause
            elif isinstance(ev, CodingAnnounced) and ev.accepted and ev.coding is not None:
                self.hand.params = dataclasses.replace(self.hand.params, coding=ev.coding)
            elif isinstance(ev, PeriodAnnounced):
                self.hand.params = self.hand.params.with_exchange_period(ev.period_ms)
        return tuple(self.connection.data_to_send()) + tuple(answers)
