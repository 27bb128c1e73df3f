"""Frames for several fingers: the assembler's rule table and the frame bytes.

Rules of this module: pure data and one small state machine, no I/O, no clock.
A frame is::

    start  slot_1 .. slot_N  FRAME_END

``start`` is ``FRAME_0`` .. ``FRAME_7`` for an exchange frame (its sequence
number n; a reply frame carries the n of the report frame it answers) or
``FRAME_ANNOUNCE`` for an announcement frame. Each slot is one byte of the
existing per-finger code, finger i in slot i: an exchange frame holds
``EXCHANGE`` bytes (beta out; alpha / force / zone back), an announcement frame
``ANNOUNCEMENT`` bytes (haptic_pc's ``MODE_*``, vr_pc's ``SURFACE_*``). Link
control bytes (``HELLO``, ``KEEPALIVE``, ...) are not slots: they may stand
anywhere, inside a frame too, and the frame goes on around them; ``STOP``
ends the frame in progress (discarded: the sender stopped mid-frame).

A frame is delivered only at its ``FRAME_END`` with exactly N slots since its
start, every slot of the frame's kind. So a lost, duplicated or inserted byte,
a byte corrupted into a start, an end, a foreign or an invalid code, a lost
start or a lost end all discard the frame (counted by reason) and the next
start begins a clean one: nothing is ever delivered with a byte in another
finger's slot. What the end code buys over a start code alone: a duplicated
slot byte (``S b1 b1 b2 .. bN-1 | bN``) would otherwise fill N slots with
finger 2's byte in finger 3's slot, and only the *next* start could tell.
A slot corrupted into another valid byte of the same kind is not detected
(it is not misattributed either): exactly the exposure of the one-byte link.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from ._table import FRAME_SEQUENCE, MAX_FINGERS, MAX_SLOTS, Role, StatusCode

__all__ = [
    "FRAME_TRANSITIONS",
    "ByteClass",
    "FrameAssembler",
    "FrameDone",
    "FramePhase",
    "frame_bytes",
    "frame_overhead_bytes",
]

#: Bytes a frame adds to its N slots (its start and its end).
frame_overhead_bytes = 2

_SEQ_OF = {int(code): n for n, code in enumerate(FRAME_SEQUENCE)}
_ANNOUNCE = int(StatusCode.FRAME_ANNOUNCE)
_END = int(StatusCode.FRAME_END)


def frame_bytes(fingers: int) -> int:
    """Bytes one report (or its reply) takes on the wire for ``fingers`` fingers.

    One finger keeps the unframed one-byte exchange (1 byte); N >= 2 fingers take
    a start, N slots and an end (N + 2 bytes).
    """
    check_fingers("fingers", fingers)
    return 1 if fingers == 1 else fingers + frame_overhead_bytes


def check_fingers(name: str, fingers: object) -> int:
    if isinstance(fingers, bool) or not isinstance(fingers, int):
        raise ValueError(f"{name} must be a whole number 1..{MAX_FINGERS}, got {fingers!r}")
    if not 1 <= fingers <= MAX_FINGERS:
        raise ValueError(f"{name} must be in 1..{MAX_FINGERS}, got {fingers}")
    return fingers


class FramePhase(enum.Enum):
    BETWEEN = "between frames"
    FILLING = "filling slots"
    FULL = "all slots filled, awaiting FRAME_END"


class ByteClass(enum.Enum):
    START = "frame start"
    END = "frame end"
    SLOT = "slot byte of the frame's kind (outside a frame: any slot byte)"
    FOREIGN = "slot byte of the other kind"
    INVALID = "byte invalid in its direction"
    STOP = "STOP"


class _Act(enum.Enum):
    BEGIN = "begin a frame"
    RESTART = "discard the frame, begin a new one"
    ADD = "fill the next slot"
    DELIVER = "deliver the frame"
    DISCARD = "discard the frame"
    STRAY = "count a slot or end byte outside any frame"
    NOTHING = "nothing"


_B, _F, _U = FramePhase.BETWEEN, FramePhase.FILLING, FramePhase.FULL
_C = ByteClass

#: ``FRAME_TRANSITIONS[(phase, class)] -> (next phase, action, discard reason)``.
#: (FILLING, SLOT) moves to FULL when the N-th slot is filled.
FRAME_TRANSITIONS: dict[tuple[FramePhase, ByteClass], tuple[FramePhase, _Act, str]] = {
    (_B, _C.START): (_F, _Act.BEGIN, ""),
    (_B, _C.END): (_B, _Act.STRAY, ""),
    (_B, _C.SLOT): (_B, _Act.STRAY, ""),
    (_B, _C.FOREIGN): (_B, _Act.STRAY, ""),
    (_B, _C.INVALID): (_B, _Act.NOTHING, ""),
    (_B, _C.STOP): (_B, _Act.NOTHING, ""),
    (_F, _C.START): (_F, _Act.RESTART, "cut by a frame start"),
    (_F, _C.END): (_B, _Act.DISCARD, "frame end before N slots"),
    (_F, _C.SLOT): (_F, _Act.ADD, ""),
    (_F, _C.FOREIGN): (_B, _Act.DISCARD, "slot byte of the other kind"),
    (_F, _C.INVALID): (_B, _Act.DISCARD, "invalid byte in the frame"),
    (_F, _C.STOP): (_B, _Act.DISCARD, "STOP inside the frame"),
    (_U, _C.START): (_F, _Act.RESTART, "no frame end"),
    (_U, _C.END): (_B, _Act.DELIVER, ""),
    (_U, _C.SLOT): (_B, _Act.DISCARD, "more than N slots"),
    (_U, _C.FOREIGN): (_B, _Act.DISCARD, "more than N slots"),
    (_U, _C.INVALID): (_B, _Act.DISCARD, "invalid byte in the frame"),
    (_U, _C.STOP): (_B, _Act.DISCARD, "STOP inside the frame"),
}


@dataclass(frozen=True, slots=True)
class FrameDone:
    """A complete frame: ``seq`` (0..7, or None for an announcement frame) and its slots."""

    seq: int | None
    slots: tuple[int, ...]


class FrameAssembler:
    """Turns a byte stream into complete frames, per :data:`FRAME_TRANSITIONS`.

    ``push(byte, role)`` takes each byte that is not link control (and
    ``STOP``, which ends the frame in progress), with its role (None: invalid
    in its direction), and returns a :class:`FrameDone` when a frame
    completes. ``counters`` (the connection's stats) gets ``frames_discarded``,
    ``frame_discards[reason]`` and ``out_of_frame`` (slot and end bytes outside
    any frame) incremented, and ``stray_runs`` once per run of such bytes that
    does not follow a discard (a frame whose start was lost): so
    ``frames_discarded + stray_runs`` counts every frame the stream lost.
    """

    def __init__(self, fingers: int, counters) -> None:
        # slots a frame holds: fingers (1..5), or two a joint for a mechanism (up to 6)
        if (
            isinstance(fingers, bool)
            or not isinstance(fingers, int)
            or not 1 <= fingers <= MAX_SLOTS
        ):
            raise ValueError(f"a frame holds 1..{MAX_SLOTS} slots, got {fingers!r}")
        self.fingers = fingers
        self.phase = FramePhase.BETWEEN
        self.counters = counters
        self._after_loss = False
        self._seq: int | None = None
        self._kind: Role = Role.EXCHANGE
        self._slots: list[int] = []

    def _classify(self, byte: int, role: Role | None) -> ByteClass:
        if role is None:
            return ByteClass.INVALID
        if role is Role.FRAME:
            return ByteClass.END if byte == _END else ByteClass.START
        if role is Role.LINK:  # only STOP reaches the assembler
            return ByteClass.STOP
        if self.phase is FramePhase.BETWEEN or role is self._kind:
            return ByteClass.SLOT
        return ByteClass.FOREIGN

    def push(self, byte: int, role: Role | None) -> FrameDone | None:
        phase, act, reason = FRAME_TRANSITIONS[(self.phase, self._classify(byte, role))]
        self.phase = phase
        if act is _Act.ADD:
            self._slots.append(byte)
            if len(self._slots) == self.fingers:
                self.phase = FramePhase.FULL
            return None
        if reason:
            self.counters.frames_discarded += 1
            self.counters.frame_discards[reason] += 1
            self._after_loss = True
        if act in (_Act.BEGIN, _Act.RESTART):
            self._after_loss = False
            self._slots = []
            self._seq = _SEQ_OF.get(byte)
            self._kind = Role.ANNOUNCEMENT if byte == _ANNOUNCE else Role.EXCHANGE
        elif act is _Act.STRAY:
            self.counters.out_of_frame += 1
            if not self._after_loss:
                self.counters.stray_runs += 1
                self._after_loss = True
        elif act is _Act.DELIVER:
            self._after_loss = False
            return FrameDone(self._seq, tuple(self._slots))
        return None


def encode_frame(start: StatusCode, slots: list[int] | tuple[int, ...]) -> bytes:
    """The bytes of one frame: ``start``, the slot bytes, ``FRAME_END``."""
    return bytes((int(start), *slots, _END))
