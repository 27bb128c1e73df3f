"""The pure connection objects: bytes in, events out, however the bytes are grouped."""

from __future__ import annotations

import random
import subprocess
import sys

import pytest

import protocol
from protocol import (
    Announcement,
    CodingAnnounced,
    CodingAnswer,
    ConnectionState,
    DisplayConnection,
    FingerAngle,
    Force,
    HandshakeDone,
    HapticConnection,
    LinkError,
    PeerBack,
    PeerHello,
    PeerSilent,
    PeerStopped,
    PreContact,
    Reply,
    Status,
    StatusCode,
    StrayHello,
)

HELLO, ACK, STOP, KEEP = 240, 241, 242, 243


def feed(conn, data: bytes, splits: list[int], now_s: float = 0.0) -> list:
    """Feed ``data`` cut at ``splits``, then drain what the per-call bound left."""
    out, prev = [], 0
    for cut in [*splits, len(data)]:
        out += conn.receive_data(data[prev:cut], now_s)
        prev = cut
    while conn.buffered:
        out += conn.receive_data(b"", now_s)
    return out


def stats_without_deferral(conn) -> dict:
    d = dict(vars(conn.stats))
    d.pop("deferred_calls")
    d.pop("deferred_bytes")
    return d


def haptic_with_reports(n: int, **kw) -> HapticConnection:
    h = HapticConnection(**kw)
    h.hello(0.0)
    h.receive_data(bytes([ACK]), 0.0)
    for k in range(n):
        h.send(FingerAngle(40 + k % 100), 0.0)
    return h


# -- handshake and coding --------------------------------------------------------------


def test_handshake_follows_the_announced_coding() -> None:
    h, d = HapticConnection(coding="decaff-b"), DisplayConnection(coding="decaff-a")
    assert h.state is ConnectionState.IDLE
    hello = h.hello(0.0)
    assert list(hello) == [HELLO, int(StatusCode.CODING_ZONE)]
    assert h.state is ConnectionState.HANDSHAKING
    ev = d.receive_data(hello, 0.0)
    assert ev == [PeerHello(), CodingAnnounced(StatusCode.CODING_ZONE, "decaff-b", True)]
    assert d.coding == "decaff-b" and d.state is ConnectionState.OPEN
    answer = d.data_to_send()
    assert list(answer) == [ACK, int(StatusCode.CODING_ACCEPTED)] and d.data_to_send() == b""
    assert h.receive_data(answer, 0.01) == [HandshakeDone(), CodingAnswer(True)]
    assert h.state is ConnectionState.OPEN and h.coding_accepted


def test_a_fixed_display_coding_refuses_the_mismatch_and_haptic_goes_to_error() -> None:
    h = HapticConnection(coding="decaff-a")
    d = DisplayConnection(coding="decaff-b", follow_coding=False)
    ev = d.receive_data(h.hello(0.0), 0.0)
    assert ev[1] == CodingAnnounced(StatusCode.CODING_ALPHA, "decaff-a", False)
    assert d.coding == "decaff-b"  # not changed
    ev = h.receive_data(d.data_to_send(), 0.01)
    assert ev[0] == HandshakeDone()
    (err,) = ev[1:]
    assert isinstance(err, LinkError) and err.remote
    assert "refuses" in err.reason and "decaff-a" in err.reason and "--coding" in err.reason
    assert h.state is ConnectionState.ERROR
    # a fault is final: later bytes are counted, never acted on
    h.send(FingerAngle(50), 0.02)
    assert h.receive_data(bytes([10, STOP]), 0.03) == []
    assert h.stats.valid == 4 and h.state is ConnectionState.ERROR
    with pytest.raises(RuntimeError, match="error state"):
        h.hello(0.04)


def test_force_only_controllers_are_accepted_by_either_coding() -> None:
    for coding in ("decaff-a", "decaff-b"):
        h = HapticConnection(coding=None)
        d = DisplayConnection(coding=coding, follow_coding=False)
        assert d.receive_data(h.hello(0.0), 0.0)[1].accepted
        assert d.coding == coding
        h.receive_data(d.data_to_send(), 0.0)
        assert h.coding_accepted and h.state is ConnectionState.OPEN


def test_loop_url_echo_is_an_error_not_a_handshake() -> None:
    """loop:// returns every byte sent: our own HELLO and coding come back."""
    h = HapticConnection()
    ev = h.receive_data(h.hello(0.0), 0.001)
    assert len(ev) == 1 and isinstance(ev[0], LinkError) and not ev[0].remote
    assert "returns what haptic_pc sends" in ev[0].reason
    assert h.state is ConnectionState.ERROR and h.stats.acks_received == 0
    # the same two bytes split across two calls
    h = HapticConnection()
    hello = h.hello(0.0)
    assert h.receive_data(hello[:1], 0.0) == []
    assert isinstance(h.receive_data(hello[1:], 0.0)[0], LinkError)


def test_stray_control_bytes_after_the_handshake_do_not_end_the_run() -> None:
    h = haptic_with_reports(0)
    h.receive_data(bytes([int(StatusCode.CODING_ACCEPTED)]), 0.0)
    # a noisy line later on: HELLO, a refusal, a duplicate acknowledge
    ev = h.receive_data(bytes([HELLO, int(StatusCode.CODING_REFUSED), ACK]), 5.0)
    # the HELLO may be a restarted peer asking for a session: answered, never fatal,
    # but no new session until its CODING_ACCEPTED (a refusal is noise here)
    assert ev == [PeerBack(5.0)] and h.state is ConnectionState.OPEN
    assert h.stats.unexpected == 1 and h.stats.hellos_received == 1
    assert list(h.data_to_send()) == [ACK, int(StatusCode.CODING_ALPHA)]
    assert StrayHello(1) not in h.check(5.9)  # the coding window is still open
    assert StrayHello(1) in h.check(6.01) and h.stats.stray_hellos == 1
    assert h.check(7.0) == []  # counted once
    d = DisplayConnection()
    # a coding announcement not right after a HELLO is out of place
    assert d.receive_data(bytes([60, int(StatusCode.CODING_ZONE)]), 0.0) == [FingerAngle(60)]
    assert d.coding == "decaff-a" and d.stats.unexpected == 1
    assert d.data_to_send() == bytes([HELLO])  # (a beta with no session: vr_pc asks for one)


# -- STOP ------------------------------------------------------------------------------


@pytest.mark.parametrize("data", [b"\xf2", b"\xf2\x32", b"\x32\xf2", b"\x32\xf2\x32\x32"])
def test_stop_is_honoured_however_it_is_grouped(data: bytes) -> None:
    for cut in range(len(data) + 1):
        h = haptic_with_reports(4)
        ev = feed(h, data, [cut])
        assert ev.count(PeerStopped()) == 1, (data, cut)
        d = DisplayConnection()
        assert feed(d, data, [cut]).count(PeerStopped()) == 1


def test_a_run_of_stops_is_one_event_and_every_stop_is_counted() -> None:
    d = DisplayConnection()
    ev = d.receive_data(bytes([STOP] * 50 + [KEEP] + [STOP] * 5), 0.0)
    assert ev == [PeerStopped()]
    assert d.stats.stops_received == 55 and d.stats.stop_runs == 1
    assert d.receive_data(bytes([60, STOP]), 0.1) == [FingerAngle(60), PeerStopped()]
    assert d.stats.stop_runs == 2


# -- pairing ---------------------------------------------------------------------------


def test_a_backlog_of_replies_is_paired_with_the_reports_it_answers() -> None:
    """The freeze of issue 11: replies arrive in one read; each gets its own beta."""
    h = haptic_with_reports(0, watchdog_s=0.25)
    betas = [40, 45, 50, 55, 58]
    for k, b in enumerate(betas):
        h.send(FingerAngle(b), 0.034 * k)
    replies = bytes(60 - b for b in betas)  # alpha = surface - beta
    ev = h.receive_data(replies, 0.2)
    assert [(e.beta_deg, e.command) for e in ev] == [(b, PreContact(60 - b)) for b in betas]
    assert all(e.beta_deg + e.command.alpha_deg == 60 for e in ev)
    assert not h.outstanding and h.stats.replies == 5


def test_replies_older_than_the_watchdog_are_discarded_and_counted() -> None:
    h = haptic_with_reports(0, watchdog_s=0.25)
    for k in range(10):
        h.send(FingerAngle(40 + k), 0.034 * k)  # sent 0 .. 0.306 s
    for t in (0.0, 0.1, 0.2, 0.3):
        h.receive_data(bytes([KEEP]), t)  # the peer is alive: no silence
    # at 0.33 s the first replies answer reports up to 0.33 s old
    ev = h.receive_data(bytes([20] * 10), 0.33)
    kept = [e.beta_deg for e in ev if isinstance(e, Reply)]
    assert kept == [40 + k for k in range(10) if 0.33 - 0.034 * k <= 0.25] == list(range(43, 50))
    assert h.stats.stale_replies == 3 and not h.outstanding
    # the same replies after a silence longer than the watchdog: every one is stale
    h2 = haptic_with_reports(0, watchdog_s=0.25)
    for k in range(10):
        h2.send(FingerAngle(40 + k), 0.034 * k)
    h2.receive_data(bytes([KEEP]), 0.0)
    ev = h2.receive_data(bytes([20] * 10), 0.33)
    assert ev == [PeerBack(pytest.approx(0.33))] and h2.stats.stale_replies == 10


def test_after_a_silence_only_replies_to_fresh_reports_pass() -> None:
    h = haptic_with_reports(0, watchdog_s=0.25)
    h.send(FingerAngle(40), 0.0)
    assert isinstance(h.receive_data(bytes([20]), 0.01)[0], Reply)
    h.send(FingerAngle(41), 0.1)  # its reply comes after 0.5 s of silence
    ev = h.receive_data(bytes([19]), 0.51)
    assert ev == [PeerBack(pytest.approx(0.5))] and h.stats.stale_replies == 1
    h.send(FingerAngle(42), 0.52)
    assert h.receive_data(bytes([18]), 0.53) == [Reply(PreContact(18), 42, 0.52)]


def test_a_reply_with_no_report_outstanding_is_discarded_and_counted() -> None:
    h = haptic_with_reports(0)
    assert h.receive_data(bytes([10, 60, 224]), 0.0) == []
    assert h.stats.unpaired_replies == 3 and h.stats.valid == 4  # with the ack


def test_announcements_and_link_codes_take_no_fifo_slot() -> None:
    h = haptic_with_reports(0)
    for msg in (Status(StatusCode.MODE_HOLD), Status(StatusCode.KEEPALIVE), FingerAngle(61)):
        h.send(msg, 0.0)
    assert list(h.outstanding) == [(61, 0.0)]
    d = DisplayConnection()
    ev = d.receive_data(bytes([int(StatusCode.MODE_FORCE), KEEP, 61]), 0.0)
    assert ev == [Announcement(Status(StatusCode.MODE_FORCE)), FingerAngle(61)]
    # the roles are data: every status code has one, and the byte map shows it
    assert set(protocol.STATUS_ROLE) == set(StatusCode)
    assert "| announcement |" in protocol.byte_map_markdown()


def test_a_full_fifo_drops_the_oldest_report_and_counts_it() -> None:
    h = haptic_with_reports(0, max_outstanding=3)
    for b in (10, 11, 12, 13):
        h.send(FingerAngle(b), 0.0)
    assert [b for b, _ in h.outstanding] == [11, 12, 13]
    assert h.stats.unanswered_dropped == 1


# -- watchdog --------------------------------------------------------------------------


def test_display_watchdog_says_peer_silent_once_then_back() -> None:
    d = DisplayConnection(watchdog_s=0.5)
    assert d.check(10.0) == []  # nothing heard yet: not silent, waiting
    d.receive_data(bytes([60]), 0.0)
    assert d.check(0.4) == []
    assert d.check(0.6) == [PeerSilent(pytest.approx(0.6))]
    assert d.check(5.0) == []  # said once
    assert d.receive_data(bytes([61]), 6.0) == [PeerBack(pytest.approx(6.0)), FingerAngle(61)]
    assert d.check(6.1) == [] and d.stats.silences == 1


# -- grouping and the per-call bound ----------------------------------------------------


def _session_bytes() -> tuple[bytes, bytes]:
    """A session as each side receives it: handshake, exchanges, noise, STOP."""
    to_haptic = bytes(
        [ACK, int(StatusCode.CODING_ACCEPTED), 20, 19, 181, 151, 60, STOP, STOP, 10, 255]
    )
    to_display = bytes([HELLO, int(StatusCode.CODING_ALPHA), 40, 41, 200, 190, 42, KEEP])
    return to_haptic, to_display + bytes([STOP, STOP, 43, 250])


def _fresh_haptic() -> HapticConnection:
    h = HapticConnection(max_bytes_per_call=3)
    h.hello(0.0)
    for b in (40, 41, 42, 43, 44):
        h.send(FingerAngle(b), 0.0)
    return h


def test_the_same_events_whole_one_byte_at_a_time_and_split_anywhere() -> None:
    to_haptic, to_display = _session_bytes()
    for make, data in ((_fresh_haptic, to_haptic), (DisplayConnection, to_display)):
        ref = make()
        whole = feed(ref, data, [])
        assert whole, "the session must produce events"
        one = make()
        assert feed(one, data, list(range(1, len(data)))) == whole
        for a in range(len(data) + 1):
            for b in range(a, len(data) + 1):
                c = make()
                assert feed(c, data, [a, b]) == whole, (a, b)
                assert stats_without_deferral(c) == stats_without_deferral(ref)


def test_the_per_call_bound_defers_in_order_and_counts() -> None:
    h = haptic_with_reports(10, max_bytes_per_call=4)
    ev = h.receive_data(bytes(range(10)), 0.0)
    assert [e.command for e in ev] == [PreContact(a) for a in range(4)]
    assert h.buffered == 6 and h.stats.deferred_calls == 1 and h.stats.deferred_bytes == 6
    ev = h.receive_data(b"", 0.0) + h.receive_data(b"", 0.0)
    assert [e.command.alpha_deg for e in ev] == list(range(4, 10)) and h.buffered == 0
    assert h.stats.received == 11  # with the ack


def test_fuzz_a_million_random_bytes_same_decisions_however_grouped() -> None:
    """1,000,000 random bytes into each side, whole and cut at random places."""
    rng = random.Random(11)
    data = rng.randbytes(1_000_000)
    for side, decode in ((HapticConnection, protocol.decode_command),
                         (DisplayConnection, protocol.decode_report)):  # fmt: skip
        invalid = sum(data.count(bytes([b])) for b in range(256)
                      if isinstance(decode(b), protocol.Invalid))  # fmt: skip
        results = []
        for cuts in ([], sorted(rng.sample(range(1, len(data)), 20_000))):
            conn = side(max_bytes_per_call=512)
            if side is HapticConnection:
                conn.hello(0.0)
                conn.receive_data(bytes([ACK, int(StatusCode.CODING_ACCEPTED)]), 0.0)
                for k in range(200_000):  # reports outstanding, for pairing
                    conn.outstanding.append((k % 181, 0.0))
            ev = feed(conn, data, cuts)
            results.append((ev, stats_without_deferral(conn)))
            assert conn.stats.invalid == invalid, side  # every invalid byte counted
            assert conn.stats.received == len(data) + (2 if side is HapticConnection else 0)
            assert conn.state is not ConnectionState.ERROR
        assert results[0] == results[1], side
        ev, st = results[0]
        # STOP honoured wherever it fell: one event per run of them
        assert ev.count(PeerStopped()) == st["stop_runs"] > 1000
        if side is HapticConnection:
            # the controller only ever sees valid, paired commands
            assert all(isinstance(e.command, (PreContact, Force, Status)) for e in ev
                       if isinstance(e, Reply))  # fmt: skip


def test_protocol_is_still_pure() -> None:
    code = (
        "import sys, protocol; bad = {'serial', 'numpy', 'pyglet', 'threading', "
        "'socket', 'select'} & set(sys.modules); print(sorted(bad))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_a_display_restarted_after_a_lone_hello_gets_its_own_window() -> None:
    """A lone HELLO (a probe, noise), the link silent, then a restarted vr_pc whose
    CODING_ACCEPTED lands more than the coding window after that first HELLO: the
    silence ended the old HELLO's window (a stray), so the new display's HELLO opens its
    own, its answer makes the new session and the gap's reports are dropped. Before,
    the first HELLO's window closed under the new display: no session, the gap's
    reports stayed outstanding and every later reply paired with one of them, stale."""
    h = haptic_with_reports(0)
    h.receive_data(bytes([int(StatusCode.CODING_ACCEPTED)]), 0.0)
    h.receive_data(bytes([HELLO]), 0.10)  # the probe; it closes without a coding answer
    h.data_to_send()
    t = 0.10
    while t < 0.9:  # the gap: reports nobody answers
        t += 0.034
        h.send(FingerAngle(40), t)
        assert not any(isinstance(e, PeerHello) for e in h.check(t))
    d = DisplayConnection()  # the new vr_pc: a beta without a session, so it says HELLO
    d.receive_data(h.send(FingerAngle(40), 0.94), 0.94)
    # the probe's HELLO counted as a stray when the silence ended its window
    assert h.receive_data(d.data_to_send(), 0.95) == [StrayHello(1), PeerBack(0.85)]
    d.receive_data(h.data_to_send(), 0.96)
    assert h.check(1.15) == []  # past the probe's window, inside the new display's
    assert h.receive_data(d.data_to_send(), 1.2) == [PeerHello()]
    assert not h.outstanding and h.stats.unanswered_dropped > 20
    d.receive_data(h.send(FingerAngle(41), 1.23), 1.23)
    d.data_to_send()
    assert h.receive_data(d.send(PreContact(9)), 1.24) == [Reply(PreContact(9), 41, 1.23)]


def test_a_restarted_display_asks_for_a_session_and_old_reports_are_forgotten() -> None:
    """vr_pc restarted while haptic_pc runs: the reports it never saw get no reply."""
    h = haptic_with_reports(0)
    h.receive_data(bytes([int(StatusCode.CODING_ACCEPTED)]), 0.0)
    for k in range(8):
        h.send(FingerAngle(30 + k), 0.01 * k)  # into the void: nobody reads them
    d = DisplayConnection()  # the new vr_pc, opened after those were sent
    beta = h.send(FingerAngle(50), 0.1)
    assert d.receive_data(beta, 0.1) == [FingerAngle(50)]
    wire = d.data_to_send() + d.send(PreContact(10))  # HELLO first, then the reply
    assert wire[0] == HELLO
    ev = h.receive_data(wire, 0.101)
    # the HELLO alone resets nothing; the reply in flight with it is stale
    assert ev == [] and h.stats.stale_replies == 1 and len(h.outstanding) == 8
    assert d.receive_data(h.data_to_send(), 0.102) == [HandshakeDone(),
        CodingAnnounced(StatusCode.CODING_ALPHA, "decaff-a", True)]  # fmt: skip
    assert d.state is ConnectionState.OPEN
    # its CODING_ACCEPTED completes the handshake: a new session, and every report
    # sent before its HELLO came is forgotten (the old display never answers them)
    assert h.receive_data(d.data_to_send(), 0.103) == [PeerHello()]
    assert not h.outstanding and h.stats.unanswered_dropped == 8
    # from here on each reply pairs with its own report
    d.receive_data(h.send(FingerAngle(51), 0.134), 0.134)
    d.data_to_send()
    assert h.receive_data(d.send(PreContact(9)), 0.135) == [Reply(PreContact(9), 51, 0.134)]
    assert h.check(2.0) == [PeerSilent(pytest.approx(1.865))]  # no stray HELLO counted
    assert h.stats.stray_hellos == 0
