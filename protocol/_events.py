"""Events a connection emits: what the received bytes mean to the link's state.

Rules of this module: frozen dataclasses named as nouns, nothing else. The
connection objects (:mod:`protocol._connection`) create them; callers act on
them. A plain :class:`~protocol.FingerAngle` is also an event (on vr_pc's
side: a beta to answer).
"""

from __future__ import annotations

from dataclasses import dataclass

from ._messages import FingerAngle, Force, PreContact, Status
from ._table import StatusCode


@dataclass(frozen=True, slots=True)
class HandshakeDone:
    """haptic_pc's side: the peer acknowledged our ``HELLO``."""


@dataclass(frozen=True, slots=True)
class PeerHello:
    """A new session of the peer.

    vr_pc's side: a ``HELLO`` arrived (the acknowledge is queued to send).
    haptic_pc's side: a restarted vr_pc completed the whole handshake (its
    ``HELLO``, our ``HELLO_ACK`` and coding, its ``CODING_ACCEPTED`` within the
    coding window); a lone ``HELLO`` is a :class:`StrayHello` instead.
    """


@dataclass(frozen=True, slots=True)
class StrayHello:
    """haptic_pc's side: a ``HELLO`` mid-session that no handshake followed.

    It was answered (a restarted display needs the answer) but nothing was reset:
    the session, the pairing and the controller's wall stay as they were.
    ``count`` is the run's total so far (``stats.stray_hellos``).
    """

    count: int


@dataclass(frozen=True, slots=True)
class CodingAnnounced:
    """vr_pc's side: haptic_pc's controller announced its coding.

    ``coding`` is ``"decaff-a"``, ``"decaff-b"`` or None (either coding);
    ``accepted`` says what the connection answered.
    """

    code: StatusCode
    coding: str | None
    accepted: bool


@dataclass(frozen=True, slots=True)
class PeriodAnnounced:
    """vr_pc's side: haptic_pc announced its exchange period (whole ms, 1..95).

    Sent by a controller whose display-side rule needs T (DECAFF-B's speed
    zone with the drum's braking term, ``protocol.braking_gap_deg``), right
    after its coding (and finger offer) in the handshake.
    """

    period_ms: int


@dataclass(frozen=True, slots=True)
class CodingAnswer:
    """haptic_pc's side: vr_pc accepted the announced coding (a refusal is a :class:`LinkError`)."""

    accepted: bool


@dataclass(frozen=True, slots=True)
class Reply:
    """haptic_pc's side: a command paired with the report it answers.

    ``beta_deg`` is the finger angle that report carried (whole deg) and
    ``sent_s`` the caller's time when it was sent (s).
    """

    command: PreContact | Force | Status
    beta_deg: int
    sent_s: float


@dataclass(frozen=True, slots=True)
class Announcement:
    """Unsolicited news from the peer (haptic_pc's ``MODE_*``): no reply is due."""

    message: Status


@dataclass(frozen=True, slots=True)
class PeerStopped:
    """The peer sent ``STOP`` (the first of a run of them; repeats are only counted)."""


@dataclass(frozen=True, slots=True)
class PeerSilent:
    """No valid byte for longer than the connection's watchdog (``silent_s``, s)."""

    silent_s: float


@dataclass(frozen=True, slots=True)
class PeerBack:
    """Valid bytes again after a silence of ``silent_s`` (s) longer than the watchdog.

    Every report sent before this moment is stale: replies to them are discarded.
    """

    silent_s: float


@dataclass(frozen=True, slots=True)
class LinkError:
    """The link cannot go on; the connection is in its ``ERROR`` state for good.

    ``remote`` is True when the peer is at fault (it refused our coding),
    False when the link itself is wrong (it echoes our own bytes).
    """

    reason: str
    remote: bool


@dataclass(frozen=True, slots=True)
class FingersOffered:
    """vr_pc's side: how haptic_pc's finger count was answered.

    ``offered`` is what haptic_pc offered (1 when its hello carried no offer: a
    one-finger or an older haptic_pc), ``display_fingers`` what this display
    shows, ``accepted`` the answer sent (a refusal names ``display_fingers`` in
    its code), ``message`` one line for the log.
    """

    offered: int
    display_fingers: int
    accepted: bool
    message: str


@dataclass(frozen=True, slots=True)
class FingersAgreed:
    """haptic_pc's side: the finger count both sides now use (frames when >= 2).

    ``fingers`` is the agreed count, ``offered`` what this side offered; they
    differ when the display never answered the offer (an older, one-finger
    display): then ``fingers`` is 1 and ``message`` says so.
    """

    fingers: int
    offered: int
    message: str


@dataclass(frozen=True, slots=True)
class FingersRefused(LinkError):
    """haptic_pc's side: vr_pc refused the finger count (the connection is in ERROR).

    ``reason`` says what to start instead; ``display_fingers`` is the count the
    display shows (carried in the refusal code).
    """

    offered: int
    display_fingers: int


@dataclass(frozen=True, slots=True)
class MechanismRefused(FingersRefused):
    """haptic_pc's side: vr_pc refused the mechanism offered (the connection is in ERROR).

    ``offered`` is the slot count offered, ``display_fingers`` 0 (the code names no count);
    ``reason`` says what to start instead.
    """


@dataclass(frozen=True, slots=True)
class ReportFrame:
    """vr_pc's side: a complete report frame, one beta per finger, to answer with a
    reply frame carrying the same ``seq``."""

    seq: int
    betas: tuple[FingerAngle, ...]


@dataclass(frozen=True, slots=True)
class FrameReply:
    """haptic_pc's side: a reply frame paired with the report frame it answers.

    ``commands[i]`` answers finger i, whose report carried ``betas_deg[i]``
    (whole deg); ``sent_s`` is when that report frame was sent, ``seq`` its number.
    """

    commands: tuple[PreContact | Force | Status, ...]
    betas_deg: tuple[int, ...]
    sent_s: float
    seq: int


@dataclass(frozen=True, slots=True)
class AnnouncementFrame:
    """Per-finger announcements (haptic_pc's ``MODE_*`` or vr_pc's ``SURFACE_*``), finger i
    in ``messages[i]``: no reply is due."""

    messages: tuple[Status, ...]


Event = (
    HandshakeDone
    | PeerHello
    | StrayHello
    | CodingAnnounced
    | PeriodAnnounced
    | CodingAnswer
    | Reply
    | Announcement
    | PeerStopped
    | PeerSilent
    | PeerBack
    | LinkError
    | FingersOffered
    | FingersAgreed
    | ReportFrame
    | FrameReply
    | AnnouncementFrame
)
