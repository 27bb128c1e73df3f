"""The one-byte DECAFF wire protocol, pure: bytes in, messages out.

haptic_pc -> vr_pc ("reports"): 0..180 finger bend beta (deg), reserved
codes above. vr_pc -> haptic_pc ("commands"): 0..50 pre-contact distance
alpha (deg), 51..151 force percent + 51, reserved codes above. With one
finger every byte stands alone: no framing. Several fingers (2..5, negotiated
in the handshake) travel in frames (start, one byte per finger, end; see
:mod:`protocol._frames`). See :mod:`protocol._table`
for the whole byte map and ``python -m protocol`` to print it.

The link's state (handshake, STOP, keep-alive, invalid counts, self-echo,
the pairing of each reply with the report it answers) lives in one object
per side, :class:`HapticConnection` and :class:`DisplayConnection`: bytes in,
events out; messages in, bytes out; time passed in as an argument.

This package imports nothing but the standard library: no serial port, no
clock, no numpy, no pyglet.
"""

from ._byte_map import byte_map_markdown
from ._codec import (
    SWITCH_OVER_DEG,
    command_for_contact,
    decode_command,
    decode_report,
    encode_command,
    encode_report,
    round_half_up,
)
from ._connection import (
    TRANSITIONS,
    ConnectionState,
    ConnectionStats,
    DisplayConnection,
    HapticConnection,
    Side,
)
from ._cost import TABLE_BAUDS, cost_table_markdown, exchange_ceiling_hz
from ._events import (
    Announcement,
    AnnouncementFrame,
    CodingAnnounced,
    CodingAnswer,
    Event,
    FingersAgreed,
    FingersOffered,
    FingersRefused,
    FrameReply,
    HandshakeDone,
    LinkError,
    PeerBack,
    PeerHello,
    PeerSilent,
    PeerStopped,
    PeriodAnnounced,
    Reply,
    ReportFrame,
)
from ._frames import FRAME_TRANSITIONS, FrameAssembler, FramePhase, frame_bytes
from ._messages import Command, FingerAngle, Force, Invalid, PreContact, Report, Status
from ._table import (
    ALPHA_MAX_DEG,
    ANNOUNCEMENTS,
    BETA_MAX_DEG,
    CODING_CODES,
    CODING_NAMES,
    FORCE_MAX_PERCENT,
    FORCE_OFFSET,
    FRAME_SEQUENCE,
    MAX_FINGERS,
    OFFER_CODES,
    OFFER_FINGERS,
    PERIOD_HIGH,
    PERIOD_LOW,
    PERIOD_MAX_MS,
    REFUSED_CODES,
    REFUSED_FINGERS,
    STATUS_DIRECTIONS,
    STATUS_ROLE,
    Direction,
    Role,
    StatusCode,
    period_codes,
)
from ._zone import (
    ZONE_MARGIN,
    ZONE_RULES,
    braking_gap_deg,
    zone_depth_deg,
    zone_entry_latch_deg,
)

__all__ = [
    "CODING_CODES",
    "CODING_NAMES",
    "STATUS_ROLE",
    "TRANSITIONS",
    "Announcement",
    "TABLE_BAUDS",
    "cost_table_markdown",
    "exchange_ceiling_hz",
    "AnnouncementFrame",
    "FRAME_SEQUENCE",
    "FRAME_TRANSITIONS",
    "FingersAgreed",
    "FingersOffered",
    "FingersRefused",
    "FrameAssembler",
    "FramePhase",
    "FrameReply",
    "MAX_FINGERS",
    "OFFER_CODES",
    "OFFER_FINGERS",
    "REFUSED_CODES",
    "REFUSED_FINGERS",
    "ReportFrame",
    "frame_bytes",
    "CodingAnnounced",
    "CodingAnswer",
    "ConnectionState",
    "ConnectionStats",
    "DisplayConnection",
    "Event",
    "HandshakeDone",
    "HapticConnection",
    "LinkError",
    "PeerBack",
    "PeerHello",
    "PeerSilent",
    "PeerStopped",
    "PeriodAnnounced",
    "PERIOD_HIGH",
    "PERIOD_LOW",
    "PERIOD_MAX_MS",
    "period_codes",
    "Reply",
    "Role",
    "Side",
    "ALPHA_MAX_DEG",
    "ANNOUNCEMENTS",
    "BETA_MAX_DEG",
    "FORCE_MAX_PERCENT",
    "FORCE_OFFSET",
    "STATUS_DIRECTIONS",
    "SWITCH_OVER_DEG",
    "ZONE_MARGIN",
    "ZONE_RULES",
    "Command",
    "Direction",
    "FingerAngle",
    "Force",
    "Invalid",
    "PreContact",
    "Report",
    "Status",
    "StatusCode",
    "byte_map_markdown",
    "command_for_contact",
    "decode_command",
    "decode_report",
    "encode_command",
    "encode_report",
    "braking_gap_deg",
    "zone_depth_deg",
    "zone_entry_latch_deg",
    "round_half_up",
]
