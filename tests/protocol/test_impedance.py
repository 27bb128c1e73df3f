"""The local impedance coding: CODING_LOCAL in the handshake, K and B in reserved codes."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocol import (
    IMPEDANCE_DIGITS,
    IMPEDANCE_LEVELS,
    CodingAnnounced,
    DisplayConnection,
    FingerAngle,
    HapticConnection,
    ImpedanceAssembler,
    Invalid,
    Status,
    StatusCode,
    decode_command,
    decode_report,
    impedance_codes,
    impedance_level,
    impedance_value,
    is_impedance_code,
)
from protocol._connection import Announcement

LOCAL_CODES = {int(StatusCode.STIFFNESS), int(StatusCode.DAMPING)} | {
    int(c) for c in IMPEDANCE_DIGITS
}


@pytest.mark.parametrize("byte", range(256))
def test_every_byte_is_or_is_not_a_local_code(byte: int) -> None:
    assert is_impedance_code(byte) == (byte in LOCAL_CODES)
    if byte in LOCAL_CODES:  # commands only: reports of these values are betas
        assert decode_command(byte) == Status(StatusCode(byte))
        assert decode_report(byte) == FingerAngle(byte)
    assert decode_report(207) == Status(StatusCode.CODING_LOCAL)
    assert decode_command(207) == Invalid(207)


@pytest.mark.parametrize("level", range(IMPEDANCE_LEVELS))
@pytest.mark.parametrize("quantity", ["stiffness", "damping"])
def test_every_level_round_trips(level: int, quantity: str) -> None:
    assert impedance_level(impedance_value(level, quantity), quantity) == level


@given(st.floats(1.0, 1.2e5, allow_nan=False), st.floats(0.01, 1.2e3, allow_nan=False))
def test_a_value_in_range_is_carried_within_1_2_percent(k: float, b: float) -> None:
    a = ImpedanceAssembler()
    out = [a.feed(x) for x in impedance_codes(k, b)]
    assert out[:-1] == [None] * 7 and out[-1] is not None
    assert math.isclose(out[-1].stiffness_n_per_m, k, rel_tol=0.0116)
    assert math.isclose(out[-1].damping_n_s_per_m, b, rel_tol=0.0116)


def test_zero_is_exact_and_above_the_grid_is_the_top() -> None:
    a = ImpedanceAssembler()
    for x in impedance_codes(0.0, 0.0):
        out = a.feed(x)
    assert out.stiffness_n_per_m == 0.0 and out.damping_n_s_per_m == 0.0
    assert impedance_level(1e9, "stiffness") == IMPEDANCE_LEVELS - 1


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, -1.0, "300", None, True])
def test_bad_values_are_refused_by_name(bad) -> None:
    with pytest.raises(ValueError, match="stiffness"):
        impedance_codes(bad, 0.0)
    with pytest.raises(ValueError, match="damping"):
        impedance_codes(300.0, bad)


def test_a_lost_byte_drops_that_quantity_only() -> None:
    a = ImpedanceAssembler()
    codes = impedance_codes(300.0, 5.0)
    # the K mark lost: its digits are dropped, B still arrives, no pair without K
    assert [a.feed(x) for x in codes[1:]] == [None] * 7
    assert a.dropped == 3 and a.damping_n_s_per_m is not None
    out = [a.feed(x) for x in codes]  # the next announcement heals it
    assert out[-1] is not None and out[3] is not None  # K then B each complete the pair
    # a mark cut short by the next mark
    a2 = ImpedanceAssembler()
    for x in codes[:2] + codes[4:]:
        a2.feed(x)
    assert a2.dropped == 2 and a2.stiffness_n_per_m is None
    with pytest.raises(ValueError):
        a2.feed(40)  # not a local code: the caller's bug


def test_the_handshake_announces_and_the_display_follows_the_local_coding() -> None:
    h = HapticConnection(coding="local")
    hello = h.hello(0.0)
    assert hello == bytes((int(StatusCode.HELLO), int(StatusCode.CODING_LOCAL)))
    d = DisplayConnection()
    ev = [e for e in d.receive_data(hello, 0.0) if isinstance(e, CodingAnnounced)]
    assert ev and ev[0].coding == "local" and ev[0].accepted and d.coding == "local"
    fixed = DisplayConnection(coding="decaff-a", follow_coding=False)
    ev = [e for e in fixed.receive_data(hello, 0.0) if isinstance(e, CodingAnnounced)]
    assert ev and not ev[0].accepted


def test_impedance_codes_are_announcements_never_replies() -> None:
    h = HapticConnection(coding="local")
    h.receive_data(bytes((int(StatusCode.HELLO_ACK), int(StatusCode.CODING_ACCEPTED))), 0.0)
    events = h.receive_data(impedance_codes(300.0, 5.0), 0.02)
    assert [type(e) for e in events] == [Announcement] * 8
    assert h.stats.invalid == 0
