"""The responder thread over an in-memory link: every beta answered, status bytes handled."""

import time

import protocol
from protocol import StatusCode
from shared.endpoint import Endpoint
from shared.link import memory_link_pair
from vr_pc.contact_model import ContactModel, ContactParams, Surface
from vr_pc.display_state import Trace
from vr_pc.responder import Responder


def _pair(surface=None, params=None, trace=None):
    """Without the surface-class announcements unless ``params`` asks (see the last test)."""
    vr_link, hp_link = memory_link_pair(("vr", "haptic"))
    model = ContactModel(surface or Surface(60, 7142, 0), params or ContactParams(announce=False))
    responder = Responder(Endpoint(vr_link, protocol.decode_report), model, trace=trace)
    haptic = Endpoint(hp_link, protocol.decode_command, auto_ack=False)
    _hello(responder, hp_link)
    return responder, haptic, hp_link


def _hello(responder, link) -> None:
    """The start of a session (else vr_pc asks for one with a HELLO of its own)."""
    link.send(int(StatusCode.HELLO))
    responder.service(0.5)
    assert link.receive(0.5) == bytes([int(StatusCode.HELLO_ACK)])


def _reply(link, timeout_s=2.0) -> bytes:
    deadline = time.monotonic() + timeout_s
    out = b""
    while not out and time.monotonic() < deadline:
        out = link.receive(0.05)
    return out


def test_handshake_then_each_beta_answered_at_once():
    trace = Trace()
    responder, haptic, link = _pair(trace=trace)
    responder.start()
    try:
        haptic.initiate_handshake(timeout_s=2)
        expected = {40: 20, 59: 1, 60: 51, 61: 151, 90: 151, 0: 50}
        for beta, reply in expected.items():
            link.send(beta)
            assert _reply(link) == bytes([reply]), beta
        st = responder.status()
        assert st.handshaken and st.betas == len(expected) and st.lost is None
        assert responder.latency().count == len(expected)
        assert trace.samples == len(expected)
    finally:
        responder.stop()
    assert responder.finished.is_set()


def test_hello_is_acknowledged_once_not_twice():
    responder, _, link = _pair()
    link.send(int(StatusCode.HELLO))
    responder.service(0.5)
    assert link.receive(0.1) == bytes([int(StatusCode.HELLO_ACK)])
    assert link.receive(0.05) == b""


def test_a_burst_gets_one_reply_per_beta_in_order():
    responder, _, link = _pair()
    for b in (50, 55, 60, 65):
        link.send(b)
    assert responder.service(0.5) == 4
    assert link.receive(0.1) == bytes([10, 5, 51, 151])


def test_status_and_invalid_bytes_get_no_reply():
    responder, _, link = _pair()
    for code in (StatusCode.MODE_HOLD, StatusCode.KEEPALIVE, StatusCode.STOP):
        link.send(int(code))
    link.send(190)  # reserved: invalid, counted
    link.send(int(StatusCode.ZONE_EMPTY))  # a command code arriving as a report: invalid
    responder.service(0.5)
    assert link.receive(0.05) == b""
    st = responder.status()
    assert st.haptic_mode == "hold" and st.peer_stopped and st.invalid == 2
    assert responder.endpoint.stats.invalid_by_byte == {190: 1, int(StatusCode.ZONE_EMPTY): 1}
    link.send(45)
    responder.service(0.5)
    assert link.receive(0.1) == bytes([15])
    assert not responder.status().peer_stopped


def test_surface_changed_from_another_thread_applies_to_the_next_beta():
    responder, _, link = _pair()
    link.send(50)
    responder.service(0.5)
    assert link.receive(0.1) == bytes([10])
    responder.model.surface = Surface(70, 7142, 0)
    link.send(50)
    responder.service(0.5)
    assert link.receive(0.1) == bytes([20])


def test_decaff_b_replies():
    responder, _, link = _pair(params=ContactParams(coding="decaff-b", announce=False))
    for b in (30, 55, 61):
        link.send(b)
    responder.service(0.5)
    assert link.receive(0.1) == bytes(
        [int(StatusCode.ZONE_EMPTY), int(StatusCode.ZONE_OCCUPIED), 151]
    )


def test_velocity_uses_arrival_times_from_the_clock():
    ticks = iter([0.0, 0.0, 1 / 29, 1 / 29])  # arrival, done, arrival, done
    vr_link, hp_link = memory_link_pair()
    model = ContactModel(Surface(60, 0, 650), ContactParams(announce=False))
    responder = Responder(
        Endpoint(vr_link, protocol.decode_report, auto_ack=False), model, clock=lambda: next(ticks)
    )
    hp_link.send(60)
    responder.service(0.5)
    hp_link.send(61)
    responder.service(0.5)
    assert model.last.damping_force_n > 26  # one degree per exchange at 29 Hz, B = 650
    assert hp_link.receive(0.1) == bytes([51, 151])


def test_link_lost_ends_the_thread_and_says_why():
    responder, _, link = _pair()
    responder.start()
    link.close()
    assert responder.finished.wait(2.0)
    assert responder.lost is not None and "closed" in responder.lost
    assert responder.status().lost == responder.lost
    assert responder.error is None


def test_exchange_rate_and_latency_summary():
    responder, _, link = _pair()
    for _ in range(20):
        link.send(40)
        responder.service(0.5)
        link.receive(0.1)
        time.sleep(0.002)
    assert responder.exchange_hz() > 0
    lat = responder.latency()
    assert lat.count == 20 and lat.n == 20
    assert lat.median_s <= lat.p99_s <= lat.max_s
    assert len(responder.latencies_s()) == 20


# -- issue 11: the link's state on vr_pc's side ------------------------------------------


def _clocked_pair(params=None, **conn):
    now = [100.0]
    vr_link, hp_link = memory_link_pair(("vr", "haptic"))
    model = ContactModel(Surface(60, 7142, 0), params or ContactParams(announce=False))
    connection = protocol.DisplayConnection(coding=model.params.coding, **conn)
    ep = Endpoint(vr_link, connection, clock=lambda: now[0])
    return Responder(ep, model), hp_link, now


def test_a_silent_peer_is_said_in_the_readout_and_the_log_once(caplog):
    """Issue 11, item 8: vr-pc ran on for seconds after haptic-pc was SIGKILLed."""
    from vr_pc.scene import link_line

    responder, link, now = _clocked_pair(watchdog_s=0.5)
    link.send(int(StatusCode.HELLO))
    link.send(40)
    responder.service(0.5)
    assert not responder.status().peer_silent
    with caplog.at_level("INFO", logger="vr_pc.responder"):
        now[0] += 0.6
        for _ in range(5):
            responder.service(0.0)
        st = responder.status()
        assert st.peer_silent
        assert link_line(st)[0].startswith("peer silent")
        assert sum("peer silent" in r.message for r in caplog.records) == 1
        link.receive(0.05)
        link.send(41)
        responder.service(0.5)
    assert not responder.status().peer_silent
    assert any("peer back" in r.message for r in caplog.records)
    assert link.receive(0.1) == bytes([19])  # and it answers again


def test_a_run_of_stops_is_logged_once(caplog):
    """Issue 11, item 8: one log line per STOP byte."""
    responder, link, _ = _clocked_pair()
    with caplog.at_level("INFO", logger="vr_pc.responder"):
        for _ in range(40):
            link.send(int(StatusCode.STOP))
        while responder.endpoint.connection.buffered or not responder.endpoint.stats.received:
            responder.service(0.2)
        responder.service(0.0)
    assert responder.endpoint.stats.stops_received == 40
    assert sum("sent STOP" in r.message for r in caplog.records) == 1
    assert responder.status().peer_stopped


def test_stop_in_one_read_with_a_beta_is_honoured():
    """Issue 11, item 2: ``\\xf2\\x32`` in one write was ignored."""
    responder, link, _ = _clocked_pair()
    link.send(0xF2)
    link.send(0x32)  # beta 50 right after STOP, in the same read
    responder.service(0.5)
    assert responder.endpoint.stats.stop_runs == 1
    assert link.receive(0.1) == bytes([10])  # the beta is answered (the peer resumed)


def test_vr_pc_follows_the_announced_coding():
    responder, link, _ = _clocked_pair()
    link.send(int(StatusCode.HELLO))
    link.send(int(StatusCode.CODING_ZONE))
    responder.service(0.5)
    assert link.receive(0.1) == bytes([int(StatusCode.HELLO_ACK), int(StatusCode.CODING_ACCEPTED)])
    assert responder.model.params.coding == "decaff-b" and responder.coding_locked_to == "decaff-b"
    link.send(30)
    responder.service(0.5)
    assert link.receive(0.1) == bytes([int(StatusCode.ZONE_EMPTY)])


def test_a_force_only_controller_is_shown_as_such():
    """Traditional announces force codes only: the readout must not claim DECAFF-A."""
    responder, link, _ = _clocked_pair()
    assert not responder.status().peer_force_only
    link.send(int(StatusCode.HELLO))
    link.send(int(StatusCode.CODING_FORCE_ONLY))
    responder.service(0.5)
    assert link.receive(0.1) == bytes([int(StatusCode.HELLO_ACK), int(StatusCode.CODING_ACCEPTED)])
    assert responder.status().peer_force_only and responder.coding_locked_to is None


def test_vr_pc_with_a_fixed_coding_refuses_a_mismatch_and_says_so(caplog):
    responder, link, _ = _clocked_pair(follow_coding=False)
    with caplog.at_level("ERROR", logger="vr_pc.responder"):
        link.send(int(StatusCode.HELLO))
        link.send(int(StatusCode.CODING_ZONE))
        responder.service(0.5)
    assert link.receive(0.1) == bytes([int(StatusCode.HELLO_ACK), int(StatusCode.CODING_REFUSED)])
    assert responder.model.params.coding == "decaff-a"
    assert "refused" in responder.status().link_error
    (rec,) = [r for r in caplog.records if "needs the decaff-b coding" in r.message]
    assert "--coding decaff-a" in rec.message


def test_surface_class_is_announced_after_the_reply_never_instead_of_it():
    responder, _, link = _pair(params=ContactParams())
    link.send(40)
    assert responder.service(0.5) == 1
    assert link.receive(0.1) == bytes([20, int(StatusCode.SURFACE_RIGID)])  # reply first
    link.send(41)
    assert responder.service(0.5) == 1
    assert link.receive(0.1) == bytes([19])  # announced once, not with every reply
    responder.model.surface = Surface(60, 71.42, 0)  # the class changes: announced again
    link.send(42)
    assert responder.service(0.5) == 1
    assert link.receive(0.1) == bytes([18, int(StatusCode.SURFACE_SOFT)])


def test_the_display_laws_limit_cycle_is_said_once(caplog):
    """Issue 24: under the source's codings vr_pc renders a soft surface at the exchange;
    at the measured rate the exact model's verdict is said once in the log (and STATS)."""
    responder, link, now = _clocked_pair()
    responder._clock = lambda: now[0]  # arrivals on the same fake clock
    responder.model.surface = Surface(60, 300, 0)
    link.send(int(StatusCode.HELLO))
    responder.service(0.5)
    with caplog.at_level("INFO", logger="vr_pc.responder"):
        for i in range(60):  # 29.4 Hz, in front of the surface
            now[0] += 0.034
            link.send(30 + i % 3)
            responder.service(0.5)
            link.receive(0.01)
        _join_display_law()  # the verdict is computed beside the responder thread
    said = [r.message for r in caplog.records if "rendering:" in r.message]
    assert len(said) == 1 and "limit-cycles" in said[0] and "29.4 Hz" in said[0], said
    assert responder.rendering.rendered_as == "display" and responder.rendering.rho > 1.0
    # a surface the display's law renders stably is not flagged
    quiet, link2, now2 = _clocked_pair()
    quiet._clock = lambda: now2[0]
    quiet.model.surface = Surface(60, 30, 0)
    link2.send(int(StatusCode.HELLO))
    quiet.service(0.5)
    for i in range(60):
        now2[0] += 0.034
        link2.send(30 + i % 3)
        quiet.service(0.5)
        link2.receive(0.01)
    _join_display_law()
    assert quiet.rendering is None


def _join_display_law() -> None:
    import threading

    for t in threading.enumerate():
        if t.name == "vr_pc-display-law":
            t.join(10.0)
