"""The byte map as a markdown table, derived from the decoder itself.

Walks all 256 values through both decoders and merges runs of the same kind,
so the documentation cannot drift from the code.
"""

from __future__ import annotations

from ._codec import decode_command, decode_report
from ._messages import FingerAngle, Force, Invalid, PreContact, Status
from ._table import (
    FORCE_OFFSET,
    FRAME_SEQUENCE,
    IMPEDANCE_DIGITS,
    PERIOD_HIGH,
    PERIOD_LOW,
    STATUS_MEANING,
    STATUS_ROLE,
    Role,
)

#: Code runs shown as one row: ``FIRST``..``LAST`` and what the byte's position means.
_GROUPS = (
    (
        FRAME_SEQUENCE,
        "exchange frame start, sequence n = byte - {first} (a reply frame echoes its "
        "report frame's n)",
    ),
    (PERIOD_HIGH, "exchange period announcement, first code: h = byte - {first}"),
    (PERIOD_LOW, "its second code: l = byte - {first}; T = 8 h + l ms (1..95)"),
    (
        IMPEDANCE_DIGITS,
        "local coding: a K or B level digit d = byte - {first}, three after their mark "
        "(n = 64 d1 + 8 d2 + d3)",
    ),
)


def _role(msg: object) -> str:
    if isinstance(msg, Invalid):
        return "-"
    if isinstance(msg, Status):
        return STATUS_ROLE[msg.code].value
    return Role.EXCHANGE.value


def _kind(msg: object) -> str:
    if isinstance(msg, FingerAngle):
        return "finger bend beta = byte (deg)"
    if isinstance(msg, PreContact):
        return "pre-contact distance alpha = byte (deg; 50 = nothing in range)"
    if isinstance(msg, Force):
        return f"force F% = byte - {FORCE_OFFSET} (0..100 % of F_max)"
    if isinstance(msg, Status):
        for codes, meaning in _GROUPS:
            if msg.code in codes:
                first, last = codes[0], codes[-1]
                return f"`{first.name}`..`{last.name}`: " + meaning.format(first=int(first))
    if isinstance(msg, Status):
        return f"`{msg.code.name}`: {STATUS_MEANING[msg.code]}"
    assert isinstance(msg, Invalid)
    return "reserved: counted as invalid and ignored"


def _runs(decode) -> list[tuple[int, int, str, str]]:
    runs: list[tuple[int, int, str, str]] = []
    for b in range(256):
        msg = decode(b)
        kind = _kind(msg)
        grouped = not kind.startswith("`") or (
            isinstance(msg, Status) and any(msg.code in codes for codes, _ in _GROUPS)
        )
        if runs and runs[-1][2] == kind and grouped:
            runs[-1] = (runs[-1][0], b, kind, runs[-1][3])
        else:
            runs.append((b, b, kind, _role(msg)))
    return runs


def byte_map_markdown() -> str:
    """Markdown tables of every byte value in both directions."""
    out = []
    for title, decode in (
        ("haptic_pc -> vr_pc (reports)", decode_report),
        ("vr_pc -> haptic_pc (commands)", decode_command),
    ):
        out.append(f"{title}:\n\n| byte | meaning | role |\n|---|---|---|")
        for lo, hi, kind, role in _runs(decode):
            span = f"{lo}" if lo == hi else f"{lo}..{hi}"
            out.append(f"| {span} | {kind} | {role} |")
        out.append("")
    return "\n".join(out)
