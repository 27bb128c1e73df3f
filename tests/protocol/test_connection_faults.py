"""Faults mid-session (issue 26), pure: a stray HELLO, a noise flood, an overrun."""

from __future__ import annotations

import collections
import random

import pytest

import protocol
from protocol import (
    ConnectionState,
    DisplayConnection,
    FingerAngle,
    HapticConnection,
    PeerHello,
    PeerStopped,
    PreContact,
    Reply,
    StatusCode,
    StrayHello,
)

HELLO, ACK, STOP = 240, 241, 242
INVALID = bytes(b for b in range(256) if isinstance(protocol.decode_command(b), protocol.Invalid))


def session(**kw) -> tuple[HapticConnection, DisplayConnection]:
    h, d = HapticConnection(**kw), DisplayConnection()
    d.receive_data(h.hello(0.0), 0.0)
    h.receive_data(d.data_to_send(), 0.0)
    assert h.coding_accepted and h.state is d.state is ConnectionState.OPEN
    return h, d


def exchange(h, d, beta: int, alpha: int, t: float) -> list:
    d.receive_data(h.send(FingerAngle(beta), t), t)
    return h.receive_data(d.send(PreContact(alpha)), t + 0.001)


def test_a_stray_hello_to_an_open_display_is_counted_and_resets_nothing() -> None:
    h, d = session()
    assert exchange(h, d, 55, 5, 0.1) == [Reply(PreContact(5), 55, 0.1)]
    h.send(FingerAngle(56), 0.2)  # its reply is in flight when the stray byte comes
    assert h.receive_data(bytes([HELLO]), 0.201) == []
    answer = h.data_to_send()
    assert list(answer) == [ACK, int(StatusCode.CODING_ALPHA)]  # answered all the same
    # the open display never asked: it does not answer that coding
    assert d.receive_data(answer, 0.202) == [] and d.data_to_send() == b""
    assert d.stats.unexpected == 1
    ev = h.receive_data(d.send(PreContact(4)), 0.203)
    assert ev == [] and h.stats.stale_replies == 1  # the reply in flight: stale
    t = 0.234
    while t < 1.19:  # the exchanges go on, each reply paired with its own report
        assert h.check(t) == []
        assert exchange(h, d, 57, 3, t) == [Reply(PreContact(3), 57, t)]
        t += 0.034
    assert h.check(1.26) == [StrayHello(1)] and h.stats.stray_hellos == 1
    assert PeerHello() not in h.check(2.0) and h.stats.hellos_received == 1


def test_a_restart_is_the_whole_handshake_and_keeps_later_reports() -> None:
    h, _ = session()
    for k in range(5):  # into the void: the old display died
        h.send(FingerAngle(40 + k), 0.1 + 0.034 * k)
    d = DisplayConnection()  # the new one
    d.receive_data(h.send(FingerAngle(50), 1.0), 1.0)
    wire = d.data_to_send() + d.send(PreContact(10))
    assert wire[0] == HELLO
    h.receive_data(wire, 1.001)
    h.send(FingerAngle(51), 1.002)  # sent after its HELLO arrived: the new display answers
    d.receive_data(h.data_to_send(), 1.003)
    assert h.receive_data(d.data_to_send(), 1.004) == [PeerHello()]
    assert [b for b, _ in h.outstanding] == [51]
    d.receive_data(bytes([51]), 1.005)
    assert h.receive_data(d.send(PreContact(9)), 1.006) == [Reply(PreContact(9), 51, 1.002)]
    assert h.check(3.0) and h.stats.stray_hellos == 0


def test_noise_never_delays_a_valid_reply_behind_it() -> None:
    h, _ = session(max_bytes_per_call=64)
    h.send(FingerAngle(60), 0.0)
    rng = random.Random(26)
    noise = bytes(rng.choice(INVALID) for _ in range(20_000))
    ev = h.receive_data(noise + bytes([0]) + noise, 0.001)
    assert ev == [Reply(PreContact(0), 60, 0.0)]  # in the same call, 20,000 bytes behind
    assert h.buffered == 0 and h.stats.deferred_calls == 0
    assert h.stats.invalid == 2 * len(noise)
    assert h.stats.invalid_by_byte == collections.Counter(noise + noise)


def test_the_same_counts_with_a_plugged_in_tally() -> None:
    noise = bytes(random.Random(3).choice(INVALID) for _ in range(5000))
    counts = []
    for tally in (None, lambda data: collections.Counter(data).items()):
        h, _ = session()
        h.tally = tally
        h.receive_data(noise, 0.1)
        counts.append((h.stats.invalid, dict(h.stats.invalid_by_byte)))
    assert counts[0] == counts[1] and counts[0][0] == 5000


def test_an_overrun_drops_the_oldest_keeps_the_newest_and_the_pairing() -> None:
    h, _ = session(max_bytes_per_call=64, max_backlog_bytes=216, max_outstanding=512)
    for k in range(300):
        h.send(FingerAngle(k % 180), 0.0)
    replies = bytes(k % 51 for k in range(300))  # one valid reply per report, in order
    ev = h.receive_data(replies, 0.01)
    st = h.stats
    assert st.overrun_bytes == 300 - 216 and st.overruns == 1
    # each dropped reply took its report's slot: the kept ones pair with their own
    assert [(e.beta_deg, e.command.alpha_deg) for e in ev] == [
        (k % 180, k % 51) for k in range(84, 84 + 64)
    ]
    while h.buffered:
        ev += h.receive_data(b"", 0.011)
    assert [(e.beta_deg, e.command.alpha_deg) for e in ev] == [
        (k % 180, k % 51) for k in range(84, 300)
    ]
    assert not h.outstanding and st.received == 300 + 2  # with the handshake's two


@pytest.mark.parametrize("where", [0, 50, 299])
def test_a_stop_in_an_overrun_is_honoured(where: int) -> None:
    h, _ = session(max_backlog_bytes=100)
    data = bytearray([10] * 300)
    data[where] = STOP
    ev = h.receive_data(bytes(data), 0.5)
    while h.buffered:
        ev += h.receive_data(b"", 0.5)
    assert ev.count(PeerStopped()) == 1 and h.stats.stop_runs == 1


def test_no_bound_no_overrun() -> None:
    h, _ = session(max_bytes_per_call=64)
    h.receive_data(bytes([10] * 5000), 0.1)
    assert h.stats.overrun_bytes == 0 and h.buffered == 5000 - 64


def test_the_endpoint_bounds_the_backlog_by_the_wire_time_of_the_watchdog() -> None:
    from shared.endpoint import Endpoint
    from shared.link import memory_link_pair

    a, b = memory_link_pair()
    ep = Endpoint(b, HapticConnection())
    assert ep.bound_backlog(0.25) == 240  # 0.25 s of a 9600-baud 8N1 wire (1.04 ms a byte)
    assert ep.connection.max_backlog_bytes == 240
    b.baudrate = 115200
    assert ep.bound_backlog(0.25) == 2880
    assert ep.bound_backlog(0.0001) == ep.connection.max_bytes_per_call  # never below one call
