"""The byte map: every one of the 256 values, in both directions, in one table.

Rules of this module: it is data. Ranges of payload bytes and the reserved
status codes live here and nowhere else; the codec and docs/wire.md's byte map
are derived from it. Nothing here knows about ports, clocks or either app.

Directions:

* *report*: haptic_pc -> vr_pc (finger bend angle beta).
* *command*: vr_pc -> haptic_pc (pre-contact distance alpha or force percent).

Replies and announcements: every command-direction byte is the reply to one
beta report, except the codes in :data:`ANNOUNCEMENTS`. Those (the
``SURFACE_RIGID`` / ``SURFACE_SOFT`` class and, with the local coding, the
surface's K and B right after it) are sent by the display unsolicited —
at the start of a run, whenever the surface's class changes, and again every
second so a lost byte heals — always right *after* the reply of the exchange
they accompany (so the reply itself is never delayed). Whoever pairs replies
with reports (FIFO) must skip them: they answer nothing and are never counted
as a reply.
"""

from __future__ import annotations

import enum

#: Largest pre-contact distance the wire carries, deg. 50 = "nothing in range".
ALPHA_MAX_DEG = 50
#: Largest finger bend angle, deg (fully retracted into the palm).
BETA_MAX_DEG = 180
#: First force byte: F% = byte - FORCE_OFFSET.
FORCE_OFFSET = 51
#: Largest force percentage (100 % = rigid contact, F_max).
FORCE_MAX_PERCENT = 100

REPORT_BETA = range(0, BETA_MAX_DEG + 1)  # 0..180
COMMAND_ALPHA = range(0, ALPHA_MAX_DEG + 1)  # 0..50
COMMAND_FORCE = range(FORCE_OFFSET, FORCE_OFFSET + FORCE_MAX_PERCENT + 1)  # 51..151


class StatusCode(enum.IntEnum):
    """Reserved codes. The value is the byte on the wire.

    Report-direction codes sit in 181..255, command-direction codes in
    152..255; each code is valid only in the directions listed in
    :data:`STATUS_DIRECTIONS`.
    """

    #: Start-up: the sender asks the peer to acknowledge. Repeated until answered,
    #: because pyserial's ``open()`` flushes bytes sent before the peer opened.
    HELLO = 0xF0  # 240
    #: Answer to HELLO.
    HELLO_ACK = 0xF1  # 241
    #: The sender is stopping on purpose (not a link failure).
    STOP = 0xF2  # 242
    #: "I am alive, nothing to say" (keeps the peer's watchdog fed).
    KEEPALIVE = 0xF3  # 243
    #: DECAFF-B: no object inside the bounding zone ahead of the finger.
    ZONE_EMPTY = 0xE0  # 224
    #: DECAFF-B: an object is inside the bounding zone (depth alpha_star).
    ZONE_OCCUPIED = 0xE1  # 225
    #: haptic_pc's controller mode, reported to the display (optional).
    MODE_FREE = 0xC8  # 200: free approach, drum led by the finger
    MODE_HOLD = 0xC9  # 201: drum latched at the surface (position control)
    MODE_FORCE = 0xCA  # 202: PWM force control
    MODE_SAFE = 0xCB  # 203: safe state (watchdog, kill, foot switch released)
    #: haptic_pc's controller announces the pre-contact coding it needs, right
    #: after each HELLO; vr_pc follows it (CODING_ACCEPTED) or refuses it.
    CODING_ALPHA = 0xCC  # 204: analog alpha codes (DECAFF-A)
    CODING_ZONE = 0xCD  # 205: bounding-zone codes (DECAFF-B)
    CODING_FORCE_ONLY = 0xCE  # 206: force codes only; either pre-contact coding (traditional)
    #: vr_pc's answer to a CODING_* announcement.
    CODING_ACCEPTED = 0xE2  # 226
    CODING_REFUSED = 0xE3  # 227
    #: Announcement: the surface ahead is rigid at wire resolution (its 1-deg force
    #: code already saturates F_max): haptic_pc holds it as a position stop.
    SURFACE_RIGID = 0x98  # 152
    #: Announcement: the surface ahead is soft: haptic_pc yields by force control.
    SURFACE_SOFT = 0x99  # 153
    #: Several fingers (see :data:`FRAME_SEQUENCE` and ``protocol._frames``): haptic_pc
    #: offers N fingers right after its coding announcement (N = 1 sends no offer).
    OFFER_FINGERS_2 = 0xD0  # 208
    OFFER_FINGERS_3 = 0xD1  # 209
    OFFER_FINGERS_4 = 0xD2  # 210
    OFFER_FINGERS_5 = 0xD3  # 211
    #: vr_pc's answer to an offer: accepted, or refused because the display shows
    #: k fingers (FINGERS_REFUSED_k; the reason travels in the code).
    #: (Above 180 on purpose: no link-control code shares a value with a beta, so
    #: code that tells link control from payload by value alone stays right.)
    FINGERS_ACCEPTED = 0xBE  # 190
    FINGERS_REFUSED_1 = 0xBF  # 191
    FINGERS_REFUSED_2 = 0xC0  # 192
    FINGERS_REFUSED_3 = 0xC1  # 193
    FINGERS_REFUSED_4 = 0xC2  # 194
    FINGERS_REFUSED_5 = 0xC3  # 195
    #: Frame start of an exchange frame, sequence number n = byte - 212 (0..7), both
    #: directions: a report frame (one beta per finger) or the reply frame that
    #: answers the report frame with the same n (one alpha / force / zone per finger).
    FRAME_0 = 0xD4  # 212
    FRAME_1 = 0xD5  # 213
    FRAME_2 = 0xD6  # 214
    FRAME_3 = 0xD7  # 215
    FRAME_4 = 0xD8  # 216
    FRAME_5 = 0xD9  # 217
    FRAME_6 = 0xDA  # 218
    FRAME_7 = 0xDB  # 219
    #: Frame start of an announcement frame: one announcement per finger (haptic_pc's
    #: MODE_*, vr_pc's SURFACE_*); no reply, no FIFO slot.
    FRAME_ANNOUNCE = 0xDC  # 220
    #: Frame end, both directions: a frame counts only with exactly N slots before it.
    FRAME_END = 0xDD  # 221
    #: haptic_pc announces its exchange period T (whole ms, 1..95) after its coding
    #: (and finger offer) as two codes, PERIOD_HIGH_h then PERIOD_LOW_l: T = 8 h + l.
    #: Only a controller whose display-side rule needs T sends it (DECAFF-B's speed
    #: zone with the drum's braking term); both codes are needed, a lone one is ignored.
    PERIOD_HIGH_0 = 0xE4  # 228
    PERIOD_HIGH_1 = 0xE5
    PERIOD_HIGH_2 = 0xE6
    PERIOD_HIGH_3 = 0xE7
    PERIOD_HIGH_4 = 0xE8
    PERIOD_HIGH_5 = 0xE9
    PERIOD_HIGH_6 = 0xEA
    PERIOD_HIGH_7 = 0xEB
    PERIOD_HIGH_8 = 0xEC
    PERIOD_HIGH_9 = 0xED
    PERIOD_HIGH_10 = 0xEE
    PERIOD_HIGH_11 = 0xEF  # 239
    PERIOD_LOW_0 = 0xB6  # 182
    PERIOD_LOW_1 = 0xB7
    PERIOD_LOW_2 = 0xB8
    PERIOD_LOW_3 = 0xB9
    PERIOD_LOW_4 = 0xBA
    PERIOD_LOW_5 = 0xBB
    PERIOD_LOW_6 = 0xBC
    PERIOD_LOW_7 = 0xBD  # 189
    #: A mechanism beyond one finger joint (see ``protocol._joints``): haptic_pc offers
    #: its mechanism right after its coding, in place of a finger count; each joint then
    #: takes two slots of every frame (position high and low digit up; upper and lower
    #: stop down).
    OFFER_MECHANISM_PRISMATIC = 0xC4  # 196
    OFFER_MECHANISM_REVOLUTE = 0xC5  # 197
    OFFER_MECHANISM_3P = 0xC6  # 198
    OFFER_MECHANISM_RRR = 0xC7  # 199
    #: vr_pc's answer to a mechanism offer (or its refusal of a finger offer, or of no
    #: offer, when it shows a mechanism).
    MECHANISM_ACCEPTED = 0xDE  # 222
    MECHANISM_REFUSED = 0xDF  # 223
    #: The local impedance coding (``protocol._impedance``): haptic_pc renders soft
    #: surfaces itself, F = K x + B x' every control cycle, from the K and B the display
    #: announces; the exchange carries DECAFF-A's alpha and force codes as before.
    CODING_LOCAL = 0xCF  # 207
    #: The display announces the surface's K and B (local coding only): a mark, then
    #: three IMPEDANCE_DIGIT_d codes, level n = 64 d1 + 8 d2 + d3 (0..511) on a log
    #: grid (``protocol.impedance_value``); sent after the surface class, K then B.
    STIFFNESS = 0x9A  # 154
    DAMPING = 0x9B  # 155
    IMPEDANCE_DIGIT_0 = 0x9C  # 156
    IMPEDANCE_DIGIT_1 = 0x9D
    IMPEDANCE_DIGIT_2 = 0x9E
    IMPEDANCE_DIGIT_3 = 0x9F
    IMPEDANCE_DIGIT_4 = 0xA0
    IMPEDANCE_DIGIT_5 = 0xA1
    IMPEDANCE_DIGIT_6 = 0xA2
    IMPEDANCE_DIGIT_7 = 0xA3  # 163


class Direction(enum.Enum):
    REPORT = "haptic_pc -> vr_pc"
    COMMAND = "vr_pc -> haptic_pc"


_BOTH = frozenset({Direction.REPORT, Direction.COMMAND})

#: Where each status code may appear.
STATUS_DIRECTIONS: dict[StatusCode, frozenset[Direction]] = {
    StatusCode.HELLO: _BOTH,
    StatusCode.HELLO_ACK: _BOTH,
    StatusCode.STOP: _BOTH,
    StatusCode.KEEPALIVE: _BOTH,
    StatusCode.ZONE_EMPTY: frozenset({Direction.COMMAND}),
    StatusCode.ZONE_OCCUPIED: frozenset({Direction.COMMAND}),
    StatusCode.MODE_FREE: frozenset({Direction.REPORT}),
    StatusCode.MODE_HOLD: frozenset({Direction.REPORT}),
    StatusCode.MODE_FORCE: frozenset({Direction.REPORT}),
    StatusCode.MODE_SAFE: frozenset({Direction.REPORT}),
    StatusCode.CODING_ALPHA: frozenset({Direction.REPORT}),
    StatusCode.CODING_ZONE: frozenset({Direction.REPORT}),
    StatusCode.CODING_FORCE_ONLY: frozenset({Direction.REPORT}),
    StatusCode.CODING_ACCEPTED: frozenset({Direction.COMMAND}),
    StatusCode.CODING_REFUSED: frozenset({Direction.COMMAND}),
    StatusCode.SURFACE_RIGID: frozenset({Direction.COMMAND}),
    StatusCode.SURFACE_SOFT: frozenset({Direction.COMMAND}),
    **{c: frozenset({Direction.REPORT}) for c in StatusCode if c.name.startswith("OFFER_")},
    **{c: frozenset({Direction.COMMAND}) for c in StatusCode if c.name.startswith("FINGERS_")},
    **{c: frozenset({Direction.COMMAND}) for c in StatusCode if c.name.startswith("MECHANISM_")},
    **{code: _BOTH for code in StatusCode if code.name.startswith("FRAME_")},
    **{c: frozenset({Direction.REPORT}) for c in StatusCode if c.name.startswith("PERIOD_")},
    StatusCode.CODING_LOCAL: frozenset({Direction.REPORT}),
    **{
        c: frozenset({Direction.COMMAND})
        for c in StatusCode
        if c.name.startswith(("STIFFNESS", "DAMPING", "IMPEDANCE_"))
    },
}


class Role(enum.Enum):
    """What a byte is to the link's state (:mod:`protocol._connection` is driven by this).

    * ``EXCHANGE``: a report that asks for exactly one reply (a beta), or a
      reply to one (alpha, force, a DECAFF-B zone code). Replies are paired
      with reports first-in first-out.
    * ``ANNOUNCEMENT``: unsolicited news (haptic_pc's mode, vr_pc's surface
      class); no reply, no FIFO slot.
    * ``LINK``: link control (hello, acknowledge, stop, keep-alive, coding,
      the finger-count offer and its answer, the exchange period).
    * ``FRAME``: frame start and end (several fingers only): they delimit the
      per-finger slots, each slot holding one ``EXCHANGE`` or ``ANNOUNCEMENT``
      byte of the per-finger code.
    """

    EXCHANGE = "exchange"
    ANNOUNCEMENT = "announcement"
    LINK = "link control"
    FRAME = "frame"


#: The role of each status code (payload bytes, beta / alpha / force, are EXCHANGE).
STATUS_ROLE: dict[StatusCode, Role] = {
    StatusCode.HELLO: Role.LINK,
    StatusCode.HELLO_ACK: Role.LINK,
    StatusCode.STOP: Role.LINK,
    StatusCode.KEEPALIVE: Role.LINK,
    StatusCode.ZONE_EMPTY: Role.EXCHANGE,
    StatusCode.ZONE_OCCUPIED: Role.EXCHANGE,
    StatusCode.MODE_FREE: Role.ANNOUNCEMENT,
    StatusCode.MODE_HOLD: Role.ANNOUNCEMENT,
    StatusCode.MODE_FORCE: Role.ANNOUNCEMENT,
    StatusCode.MODE_SAFE: Role.ANNOUNCEMENT,
    StatusCode.CODING_ALPHA: Role.LINK,
    StatusCode.CODING_ZONE: Role.LINK,
    StatusCode.CODING_FORCE_ONLY: Role.LINK,
    StatusCode.CODING_ACCEPTED: Role.LINK,
    StatusCode.CODING_REFUSED: Role.LINK,
    StatusCode.SURFACE_RIGID: Role.ANNOUNCEMENT,
    StatusCode.SURFACE_SOFT: Role.ANNOUNCEMENT,
    **{
        code: Role.LINK
        for code in StatusCode
        if code.name.startswith(("OFFER_", "FINGERS_", "MECHANISM_"))
    },
    **{code: Role.FRAME for code in StatusCode if code.name.startswith("FRAME_")},
    **{code: Role.LINK for code in StatusCode if code.name.startswith("PERIOD_")},
    StatusCode.CODING_LOCAL: Role.LINK,
    **{
        code: Role.ANNOUNCEMENT
        for code in StatusCode
        if code.name.startswith(("STIFFNESS", "DAMPING", "IMPEDANCE_"))
    },
}

#: The coding announcement for each controller coding name (None: either coding).
CODING_CODES: dict[str | None, StatusCode] = {
    "decaff-a": StatusCode.CODING_ALPHA,
    "decaff-b": StatusCode.CODING_ZONE,
    "local": StatusCode.CODING_LOCAL,
    None: StatusCode.CODING_FORCE_ONLY,
}
#: The reverse: the coding a CODING_* code asks for (None: either).
CODING_NAMES: dict[StatusCode, str | None] = {code: name for name, code in CODING_CODES.items()}

#: vr_pc's codes sent unsolicited (announcements), never as the reply to a report.
ANNOUNCEMENTS: frozenset[StatusCode] = frozenset(
    code
    for code, role in STATUS_ROLE.items()
    if role is Role.ANNOUNCEMENT and Direction.COMMAND in STATUS_DIRECTIONS[code]
)

STATUS_MEANING: dict[StatusCode, str] = {
    StatusCode.HELLO: "start-up hello, repeated until acknowledged",
    StatusCode.HELLO_ACK: "acknowledges a hello",
    StatusCode.STOP: "sender stops on purpose",
    StatusCode.KEEPALIVE: "keep-alive, no payload",
    StatusCode.ZONE_EMPTY: "DECAFF-B: bounding zone empty",
    StatusCode.ZONE_OCCUPIED: "DECAFF-B: object in bounding zone",
    StatusCode.MODE_FREE: "controller mode: free approach",
    StatusCode.MODE_HOLD: "controller mode: drum held at surface",
    StatusCode.MODE_FORCE: "controller mode: PWM force control",
    StatusCode.MODE_SAFE: "controller mode: safe state",
    StatusCode.CODING_ALPHA: "controller needs the analog alpha coding (DECAFF-A)",
    StatusCode.CODING_ZONE: "controller needs the bounding-zone coding (DECAFF-B)",
    StatusCode.CODING_FORCE_ONLY: "controller uses force codes only (either coding)",
    StatusCode.CODING_ACCEPTED: "display follows the announced coding",
    StatusCode.CODING_REFUSED: "display refuses the announced coding",
    StatusCode.SURFACE_RIGID: "surface ahead rigid at 1-deg resolution (held as a stop)",
    StatusCode.SURFACE_SOFT: "surface ahead soft (force control after contact)",
    **{
        code: f"offers {code.name[-1]} fingers (framed exchange)"
        for code in StatusCode
        if code.name.startswith("OFFER_FINGERS_")
    },
    StatusCode.FINGERS_ACCEPTED: "accepts the offered finger count",
    **{
        code: f"refuses the offer: the display shows {code.name[-1]} finger(s)"
        for code in StatusCode
        if code.name.startswith("FINGERS_REFUSED_")
    },
    **{
        code: f"frame start, sequence {code.name[-1]} (a reply frame echoes it)"
        for code in StatusCode
        if code.name[:-1] == "FRAME_" and code.name[-1].isdigit()
    },
    **{
        code: f"offers the {code.name[len('OFFER_MECHANISM_') :].lower()} mechanism "
        "(framed, two slots a joint)"
        for code in StatusCode
        if code.name.startswith("OFFER_MECHANISM_")
    },
    StatusCode.MECHANISM_ACCEPTED: "accepts the offered mechanism",
    StatusCode.MECHANISM_REFUSED: "refuses the offer: the display shows another mechanism "
    "or fingers",
    StatusCode.FRAME_ANNOUNCE: "frame start: one announcement per finger",
    StatusCode.FRAME_END: "frame end (exactly N slots since the start)",
    **{
        code: "exchange period T = 8 h + l ms, first code: h = byte - 228"
        for code in StatusCode
        if code.name.startswith("PERIOD_HIGH_")
    },
    **{
        code: "exchange period T = 8 h + l ms, second code: l = byte - 182"
        for code in StatusCode
        if code.name.startswith("PERIOD_LOW_")
    },
    StatusCode.CODING_LOCAL: "controller renders soft surfaces itself from the announced K "
    "and B (alpha codes as DECAFF-A)",
    StatusCode.STIFFNESS: "local coding: the surface's stiffness K follows in three digits",
    StatusCode.DAMPING: "local coding: the surface's damping B follows in three digits",
    **{
        code: "K or B level digit d = byte - 156 (n = 64 d1 + 8 d2 + d3)"
        for code in StatusCode
        if code.name.startswith("IMPEDANCE_DIGIT_")
    },
}

#: Most fingers a framed exchange carries.
MAX_FINGERS = 5
#: Most slots a frame carries (a three-joint mechanism: two a joint).
MAX_SLOTS = 6
#: The mechanism each offer code carries, and the reverse.
OFFER_MECHANISMS: dict[StatusCode, str] = {
    code: code.name[len("OFFER_MECHANISM_") :].lower()
    for code in StatusCode
    if code.name.startswith("OFFER_MECHANISM_")
}
MECHANISM_CODES: dict[str, StatusCode] = {m: code for code, m in OFFER_MECHANISMS.items()}
#: The finger count each offer code carries, and the reverse.
OFFER_FINGERS: dict[StatusCode, int] = {
    code: int(code.name[-1]) for code in StatusCode if code.name.startswith("OFFER_FINGERS_")
}
OFFER_CODES: dict[int, StatusCode] = {n: code for code, n in OFFER_FINGERS.items()}
#: The display's finger count each refusal carries (its reason), and the reverse.
REFUSED_FINGERS: dict[StatusCode, int] = {
    code: int(code.name[-1]) for code in StatusCode if code.name.startswith("FINGERS_REFUSED_")
}
REFUSED_CODES: dict[int, StatusCode] = {n: code for code, n in REFUSED_FINGERS.items()}
#: Exchange-frame start codes in sequence order (a frame's number n is its index).
FRAME_SEQUENCE: tuple[StatusCode, ...] = tuple(
    sorted(
        (c for c in StatusCode if c.name[:-1] == "FRAME_" and c.name[-1].isdigit()),
        key=int,
    )
)


#: The exchange-period announcement's two code ranges (h, then l: T = 8 h + l ms).
PERIOD_HIGH: tuple[StatusCode, ...] = tuple(
    sorted((c for c in StatusCode if c.name.startswith("PERIOD_HIGH_")), key=int)
)
PERIOD_LOW: tuple[StatusCode, ...] = tuple(
    sorted((c for c in StatusCode if c.name.startswith("PERIOD_LOW_")), key=int)
)
#: Longest exchange period the announcement carries, ms (S down to 10.5 Hz).
PERIOD_MAX_MS = len(PERIOD_HIGH) * len(PERIOD_LOW) - 1


def period_codes(period_ms: int) -> bytes:
    """The two bytes announcing an exchange period of ``period_ms`` (whole ms, 1..95)."""
    if isinstance(period_ms, bool) or not isinstance(period_ms, int):
        raise ValueError(f"the exchange period must be whole ms, got {period_ms!r}")
    if not 1 <= period_ms <= PERIOD_MAX_MS:
        raise ValueError(
            f"the exchange period announcement carries 1..{PERIOD_MAX_MS} ms, got {period_ms}"
        )
    h, low = divmod(period_ms, len(PERIOD_LOW))
    return bytes((int(PERIOD_HIGH[h]), int(PERIOD_LOW[low])))


def _check_table() -> None:
    for code in StatusCode:
        if STATUS_ROLE.get(code) is Role.LINK and code in REPORT_BETA:
            raise AssertionError(f"{code!r}: a link-control code must not share a beta's value")
        dirs = STATUS_DIRECTIONS[code]
        if Direction.REPORT in dirs and code in REPORT_BETA:
            raise AssertionError(f"{code!r} collides with beta bytes")
        if Direction.COMMAND in dirs and (code in COMMAND_ALPHA or code in COMMAND_FORCE):
            raise AssertionError(f"{code!r} collides with command payload bytes")
        if not 0 <= code <= 255:
            raise AssertionError(f"{code!r} is not a byte")
        if code not in STATUS_MEANING:
            raise AssertionError(f"{code!r} has no meaning")
        if code not in STATUS_ROLE:
            raise AssertionError(f"{code!r} has no role")


_check_table()


#: The local coding's level digits in order (digit d is ``IMPEDANCE_DIGITS[d]``).
IMPEDANCE_DIGITS: tuple[StatusCode, ...] = tuple(
    sorted((c for c in StatusCode if c.name.startswith("IMPEDANCE_DIGIT_")), key=int)
)
