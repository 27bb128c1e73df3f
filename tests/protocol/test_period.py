"""The exchange-period announcement: two reserved codes after the coding (zone braking)."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

import protocol
from protocol import (
    PERIOD_HIGH,
    PERIOD_LOW,
    PERIOD_MAX_MS,
    DisplayConnection,
    HapticConnection,
    PeriodAnnounced,
    StatusCode,
    period_codes,
)

HELLO, ZONE = int(StatusCode.HELLO), int(StatusCode.CODING_ZONE)


def periods(events) -> list[int]:
    return [e.period_ms for e in events if isinstance(e, PeriodAnnounced)]


@pytest.mark.parametrize("ms", range(1, PERIOD_MAX_MS + 1))
def test_every_period_round_trips_through_the_handshake(ms: int) -> None:
    hello = HapticConnection(coding="decaff-b", exchange_period_ms=ms).hello(0.0)
    assert hello[:2] == bytes((HELLO, ZONE)) and hello[2:] == period_codes(ms)
    d = DisplayConnection()
    assert periods(d.receive_data(hello, 0.0)) == [ms]
    assert d.peer_period_ms == ms and d.stats.invalid == 0 and d.stats.unexpected == 0


@pytest.mark.parametrize("fingers", [2, 3, 5])
def test_the_period_follows_the_finger_offer(fingers: int) -> None:
    h = HapticConnection(coding="decaff-b", exchange_period_ms=10, fingers=fingers)
    d = DisplayConnection(fingers=None)
    events = d.receive_data(h.hello(0.0), 0.0)
    assert periods(events) == [10] and d.fingers == fingers


def test_no_period_means_todays_handshake_byte_for_byte() -> None:
    assert HapticConnection(coding="decaff-b").hello(0.0) == bytes((HELLO, ZONE))
    d = DisplayConnection()
    assert periods(d.receive_data(bytes((HELLO, ZONE, 40)), 0.0)) == []
    assert d.peer_period_ms is None


@pytest.mark.parametrize("bad", [0, PERIOD_MAX_MS + 1, -3, 2.5, True, "34"])
def test_a_period_the_codes_cannot_carry_is_refused_by_name(bad) -> None:
    with pytest.raises(ValueError, match="exchange period"):
        period_codes(bad)
    with pytest.raises(ValueError, match="exchange period"):
        HapticConnection(exchange_period_ms=bad)


def _display_after(data: bytes) -> tuple[DisplayConnection, list]:
    d = DisplayConnection()
    events = d.receive_data(data, 0.0)
    return d, events


@pytest.mark.parametrize("ms", [10, 34, 91])
def test_a_lost_or_stray_code_never_sets_a_period(ms: int) -> None:
    hi, lo = period_codes(ms)
    # the first code lost: the second alone is ignored and counted
    d, ev = _display_after(bytes((HELLO, ZONE, lo, 40)))
    assert periods(ev) == [] and d.peer_period_ms is None and d.stats.unexpected == 1
    # the second lost: the first alone sets nothing; the next beta is a beta
    d, ev = _display_after(bytes((HELLO, ZONE, hi, 40)))
    assert periods(ev) == [] and d.peer_period_ms is None
    assert [e for e in ev if isinstance(e, protocol.FingerAngle)] == [protocol.FingerAngle(40)]
    # a beta between the two: the window is over, nothing is taken
    d, ev = _display_after(bytes((HELLO, ZONE, hi, 40, lo)))
    assert periods(ev) == [] and d.peer_period_ms is None
    # outside the handshake (noise later in the run): ignored, counted
    d, ev = _display_after(bytes((HELLO, ZONE, 40, 41, hi, lo, 42)))
    assert periods(ev) == [] and d.peer_period_ms is None and d.stats.unexpected == 2
    # the codes in the wrong order
    d, ev = _display_after(bytes((HELLO, ZONE, lo, hi)))
    assert periods(ev) == [] and d.peer_period_ms is None


def test_period_zero_is_not_a_period() -> None:
    d, ev = _display_after(bytes((HELLO, ZONE, int(PERIOD_HIGH[0]), int(PERIOD_LOW[0]))))
    assert periods(ev) == [] and d.peer_period_ms is None and d.stats.unexpected == 1


def test_a_restarted_display_learns_the_period_again() -> None:
    h = HapticConnection(coding="decaff-b", exchange_period_ms=34)
    d1 = DisplayConnection()
    d1.receive_data(h.hello(0.0), 0.0)
    h.receive_data(d1.data_to_send(), 0.0)  # HELLO_ACK, CODING_ACCEPTED: open
    d2 = DisplayConnection()  # vr_pc restarted: it asks for a session itself
    d2.receive_data(bytes((40,)), 0.1)
    h.receive_data(d2.data_to_send(), 0.1)  # its HELLO
    assert periods(d2.receive_data(h.data_to_send(), 0.1)) == [34]


@given(st.binary(max_size=64))
def test_period_codes_in_random_bytes_are_handled_the_same_however_grouped(data) -> None:
    whole = DisplayConnection()
    a = periods(whole.receive_data(bytes((HELLO, ZONE)) + data, 0.0))
    split = DisplayConnection()
    b = periods(split.receive_data(bytes((HELLO, ZONE)), 0.0))
    for x in data:
        b += periods(split.receive_data(bytes((x,)), 0.0))
    assert a == b and whole.peer_period_ms == split.peer_period_ms
    assert all(1 <= p <= PERIOD_MAX_MS for p in a) and len(a) <= 1
