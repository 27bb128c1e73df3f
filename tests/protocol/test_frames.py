"""Several fingers on one link: the negotiated, framed exchange of the pure connections."""

from __future__ import annotations

import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import protocol
from protocol import (
    FRAME_SEQUENCE,
    FRAME_TRANSITIONS,
    AnnouncementFrame,
    ConnectionState,
    DisplayConnection,
    FingerAngle,
    FingersAgreed,
    FingersOffered,
    FingersRefused,
    Force,
    FramePhase,
    FrameReply,
    HandshakeDone,
    HapticConnection,
    Invalid,
    PeerHello,
    PeerStopped,
    PreContact,
    ReportFrame,
    Role,
    Status,
    StatusCode,
    frame_bytes,
)

HELLO, ACK, STOP, KEEP = 240, 241, 242, 243
END = int(StatusCode.FRAME_END)
ANNOUNCE = int(StatusCode.FRAME_ANNOUNCE)
STARTS = [int(c) for c in FRAME_SEQUENCE]
EXCHANGE_COMMANDS = [
    m
    for m in (protocol.decode_command(b) for b in range(256))
    if not isinstance(m, Invalid)
    and (not isinstance(m, Status) or protocol.STATUS_ROLE[m.code] is Role.EXCHANGE)
]
MODES = [Status(c) for c in StatusCode if c.name.startswith("MODE_")]
SURFACES = [Status(StatusCode.SURFACE_RIGID), Status(StatusCode.SURFACE_SOFT)]


def agreed(
    n: int, display_fingers: int | None = None
) -> tuple[HapticConnection, DisplayConnection]:
    h = HapticConnection(fingers=n)
    d = DisplayConnection(fingers=display_fingers)
    d.receive_data(h.hello(0.0), 0.0)
    ev = h.receive_data(d.data_to_send(), 0.0)
    if n > 1:
        assert ev[-1] == FingersAgreed(n, n, f"vr_pc accepts {n} fingers: framed exchange")
    assert h.fingers == d.fingers == n
    return h, d


def feed(conn, data: bytes, cuts: list[int], now_s: float = 0.0) -> list:
    out, prev = [], 0
    for cut in [*cuts, len(data)]:
        out += conn.receive_data(data[prev:cut], now_s)
        prev = cut
    while conn.buffered:
        out += conn.receive_data(b"", now_s)
    return out


# -- negotiation -----------------------------------------------------------------------


def test_one_finger_is_todays_exchange_byte_for_byte() -> None:
    for display_fingers in (1, None):
        h, d = HapticConnection(), DisplayConnection(fingers=display_fingers)
        hello = h.hello(0.0)
        assert list(hello) == [HELLO, int(StatusCode.CODING_ALPHA)]  # no offer
        d.receive_data(hello, 0.0)
        assert list(d.data_to_send()) == [ACK, int(StatusCode.CODING_ACCEPTED)]
        h.receive_data(bytes([ACK, int(StatusCode.CODING_ACCEPTED)]), 0.0)
        assert h.send(FingerAngle(60), 0.0) == bytes([60])
        assert d.receive_data(bytes([60]), 0.0) == [FingerAngle(60)]
        assert d.data_to_send() == b"" and h.fingers == d.fingers == 1
        assert not any(isinstance(e, FingersAgreed) for e in h.check(5.0))
        with pytest.raises(ValueError, match="agreed finger count of 2 or more"):
            h.send_frame([60], 0.0)


@pytest.mark.parametrize("n", range(2, 6))
def test_an_n_finger_pair_agrees_in_the_handshake(n: int) -> None:
    h, d = HapticConnection(fingers=n), DisplayConnection(fingers=None)
    hello = h.hello(0.0)
    assert list(hello) == [HELLO, int(StatusCode.CODING_ALPHA), int(protocol.OFFER_CODES[n])]
    ev = d.receive_data(hello, 0.0)
    assert ev[-1] == FingersOffered(n, n, True, f"haptic_pc offers {n} fingers: accepted")
    answer = d.data_to_send()
    assert list(answer) == [ACK, int(StatusCode.CODING_ACCEPTED), int(StatusCode.FINGERS_ACCEPTED)]
    ev = h.receive_data(answer, 0.01)
    assert ev[0] == HandshakeDone() and isinstance(ev[-1], FingersAgreed)
    assert ev[-1].fingers == n and h.fingers_settled and h.state is ConnectionState.OPEN
    # the repeated hello of a slow start gets the same answers: no second agreement
    d.receive_data(h.hello(0.02), 0.02)
    assert not any(isinstance(e, FingersAgreed) for e in h.receive_data(d.data_to_send(), 0.03))
    assert h.fingers == n


def test_a_display_showing_other_fingers_refuses_and_haptic_goes_to_error() -> None:
    h, d = HapticConnection(fingers=5), DisplayConnection(fingers=3)
    ev = d.receive_data(h.hello(0.0), 0.0)
    assert ev[-1].accepted is False and ev[-1].offered == 5 and ev[-1].display_fingers == 3
    assert "--fingers 5" in ev[-1].message and d.fingers == 1
    answer = d.data_to_send()
    assert answer[-1] == int(StatusCode.FINGERS_REFUSED_3)
    (*_, err) = h.receive_data(answer, 0.01)
    assert isinstance(err, FingersRefused) and isinstance(err, protocol.LinkError)
    assert err.remote and err.offered == 5 and err.display_fingers == 3
    assert "shows 3 finger(s)" in err.reason and "--fingers" in err.reason
    assert h.state is ConnectionState.ERROR and h.error == err.reason
    # a one-finger display of this version refuses the offer too, naming 1
    h, d = HapticConnection(fingers=2), DisplayConnection()
    d.receive_data(h.hello(0.0), 0.0)
    (*_, err) = h.receive_data(d.data_to_send(), 0.0)
    assert isinstance(err, FingersRefused) and err.display_fingers == 1


def test_a_one_finger_haptic_facing_a_display_fixed_at_n_is_refused_by_the_display() -> None:
    h, d = HapticConnection(), DisplayConnection(fingers=3)
    assert d.receive_data(h.hello(0.0), 0.0)[-1] == protocol.CodingAnnounced(
        StatusCode.CODING_ALPHA, "decaff-a", True
    )
    h.receive_data(d.data_to_send(), 0.0)
    # the next byte shows there was no offer: the display refuses, saying why
    ev = d.receive_data(h.send(FingerAngle(30), 0.01), 0.01)
    refusal = next(e for e in ev if isinstance(e, FingersOffered))
    assert refusal.offered == 1 and refusal.display_fingers == 3 and not refusal.accepted
    assert "--fingers 3" in refusal.message
    # the one-finger haptic_pc (like an older one) counts the code and goes on as today
    assert h.receive_data(d.data_to_send(), 0.02) == []
    assert h.state is ConnectionState.OPEN and h.stats.unexpected == 1


def test_an_older_display_never_answers_the_offer_one_finger_then() -> None:
    """An older vr_pc counts the offer byte as invalid and answers only hello and coding."""
    h = HapticConnection(fingers=4)
    h.hello(0.0)
    ev = h.receive_data(bytes([ACK, int(StatusCode.CODING_ACCEPTED)]), 0.01)
    assert not any(isinstance(e, FingersAgreed) for e in ev) and not h.fingers_settled
    assert not any(isinstance(e, FingersAgreed) for e in h.check(0.5))
    (agreed_1,) = h.check(1.1)
    assert agreed_1.fingers == 1 and agreed_1.offered == 4 and "unanswered" in agreed_1.message
    assert h.fingers == 1 and h.check(2.0) == []
    # a late acceptance changes nothing
    h.receive_data(bytes([int(StatusCode.FINGERS_ACCEPTED)]), 2.0)
    assert h.fingers == 1 and h.stats.unexpected == 1
    assert h.send(FingerAngle(70), 2.1) == bytes([70])  # the one-byte exchange


def test_haptic_started_first_its_early_hellos_lost_or_cut() -> None:
    """haptic_pc runs first: the display opens in the middle of a repeated hello."""
    h, d = HapticConnection(fingers=3), DisplayConnection(fingers=None)
    hello = h.hello(0.0)
    d.receive_data(hello[2:], 0.0)  # only the tail of one hello: the bare offer
    assert d.fingers == 1 and d.stats.unexpected == 1 and d.data_to_send() == b""
    h.hello(0.1)
    d.receive_data(hello, 0.1)
    ev = h.receive_data(d.data_to_send(), 0.1)
    assert isinstance(ev[-1], FingersAgreed) and h.fingers == d.fingers == 3


def test_a_restarted_display_learns_the_finger_count_again() -> None:
    h, _ = agreed(3)
    d = DisplayConnection(fingers=None)  # a new vr_pc while haptic_pc runs framed
    frame = h.send_frame([10, 20, 30], 1.0)
    assert d.receive_data(frame, 1.0) == []  # frames before a session: not acted on
    assert d.stats.unexpected == 5 and d.data_to_send() == bytes([HELLO])
    ev = h.receive_data(bytes([HELLO]), 1.01)
    assert PeerHello() not in ev and len(h.outstanding_frames) == 1  # not yet a session
    again = h.data_to_send()
    assert list(again) == [ACK, int(StatusCode.CODING_ALPHA), int(protocol.OFFER_CODES[3])]
    ev = d.receive_data(again, 1.02)
    assert isinstance(ev[-1], FingersOffered) and ev[-1].accepted and d.fingers == 3
    # its coding answer completes the handshake: the frame the old display never saw goes
    assert PeerHello() in h.receive_data(d.data_to_send(), 1.025)
    assert not h.outstanding_frames and h.fingers == 3
    ev = d.receive_data(h.send_frame([11, 21, 31], 1.03), 1.03)
    assert ev == [ReportFrame(1, (FingerAngle(11), FingerAngle(21), FingerAngle(31)))]


def test_a_one_finger_haptic_after_a_framed_one_resets_a_following_display() -> None:
    h, d = agreed(2)
    h1 = HapticConnection()
    d.receive_data(h1.hello(5.0), 5.0)
    ev = d.receive_data(bytes([50]), 5.1)
    assert ev[0] == FingersOffered(1, 1, True, "haptic_pc offers no frames: one finger, unframed")
    assert ev[1:] == [FingerAngle(50)] and d.fingers == 1


@pytest.mark.parametrize("bad", [0, 6, -1, True, 2.0, "3", None])
def test_a_bad_finger_count_is_refused_naming_the_argument(bad) -> None:
    with pytest.raises(ValueError, match="fingers"):
        HapticConnection(fingers=bad)
    if bad is not None:
        with pytest.raises(ValueError, match="fingers"):
            DisplayConnection(fingers=bad)


def test_sending_a_frame_of_the_wrong_shape_is_the_callers_bug() -> None:
    h, d = agreed(3)
    with pytest.raises(ValueError, match="3 agreed, got 2"):
        h.send_frame([1, 2], 0.0)
    with pytest.raises(ValueError, match="finite"):
        h.send_frame([1, 2, float("nan")], 0.0)
    with pytest.raises(ValueError, match="not an exchange code"):
        d.send_frame([PreContact(3), Status(StatusCode.SURFACE_RIGID), Force(1)], 0)
    with pytest.raises(ValueError, match="frame number"):
        d.send_frame([PreContact(3)] * 3, 8)
    with pytest.raises(ValueError, match="not an announcement"):
        h.send_announcement_frame([MODES[0], MODES[1], PreContact(1)])
    assert h.stats.frames_sent == 0 and not h.outstanding_frames  # nothing half-sent
    # with frames agreed, a lone beta, reply or announcement would be a stray byte
    for bad in (FingerAngle(3), 40.0, MODES[0]):
        with pytest.raises(ValueError, match="travels in a frame"):
            h.send(bad, 0.0)
    for bad in (PreContact(3), SURFACES[0]):
        with pytest.raises(ValueError, match="travels in a frame"):
            d.send(bad)
    assert h.send(Status(StatusCode.STOP), 0.0) == bytes([STOP])  # link control: as ever
    assert d.send(Status(StatusCode.KEEPALIVE)) == bytes([KEEP])
    assert not h.outstanding and h.stats.reports_sent == 0


# -- round trips -----------------------------------------------------------------------


@settings(max_examples=300, deadline=None)
@given(
    n=st.integers(2, 5),
    data=st.data(),
)
def test_frames_round_trip_for_every_n(n: int, data) -> None:
    h, d = agreed(n)
    betas = data.draw(st.lists(st.integers(0, 180), min_size=n, max_size=n))
    commands = data.draw(st.lists(st.sampled_from(EXCHANGE_COMMANDS), min_size=n, max_size=n))
    wire = h.send_frame(betas, 0.0)
    assert len(wire) == frame_bytes(n) == n + 2
    (rep,) = d.receive_data(wire, 0.0)
    assert rep.betas == tuple(FingerAngle(b) for b in betas)
    back = d.send_frame(commands, rep.seq)
    (reply,) = h.receive_data(back, 0.001)
    assert reply == FrameReply(tuple(commands), tuple(betas), 0.0, rep.seq)
    modes = data.draw(st.lists(st.sampled_from(MODES), min_size=n, max_size=n))
    assert d.receive_data(h.send_announcement_frame(modes), 0.0) == [
        AnnouncementFrame(tuple(modes))
    ]
    classes = data.draw(st.lists(st.sampled_from(SURFACES), min_size=n, max_size=n))
    assert h.receive_data(d.send_announcement_frame(classes), 0.0) == [
        AnnouncementFrame(tuple(classes))
    ]
    assert h.stats.frames_lost == d.stats.frames_lost == 0


@pytest.mark.parametrize("n", range(1, 6))
def test_every_code_in_every_slot(n: int) -> None:
    """Each valid per-finger code, in each finger's slot, arrives in that finger's slot."""
    h, d = agreed(n)
    for slot in range(n):
        for beta in range(181):
            betas = [(beta + 7 * k) % 181 if k != slot else beta for k in range(n)]
            if n == 1:
                wire = h.send(FingerAngle(beta), 0.0)
                assert d.receive_data(wire, 0.0) == [FingerAngle(beta)]
                (r,) = h.receive_data(d.send(PreContact(beta % 51)), 0.0)
                assert r.beta_deg == beta
                continue
            (rep,) = d.receive_data(h.send_frame(betas, 0.0), 0.0)
            assert [b.beta_deg for b in rep.betas] == betas
            h.outstanding_frames.clear()
        for cmd in EXCHANGE_COMMANDS:
            if n == 1:
                h.send(FingerAngle(1), 0.0)
                (r,) = h.receive_data(d.send(cmd), 0.0)
                assert r.command == cmd
                continue
            h.send_frame([1] * n, 0.0)
            others = [EXCHANGE_COMMANDS[(k * 31) % len(EXCHANGE_COMMANDS)] for k in range(n)]
            cmds = [cmd if k == slot else others[k] for k in range(n)]
            seq = h.outstanding_frames[-1][0]
            (r,) = h.receive_data(d.send_frame(cmds, seq), 0.0)
            assert list(r.commands) == cmds
    assert h.stats.frames_lost == d.stats.frames_lost == 0


# -- losses and corruption --------------------------------------------------------------


def damaged(frame: bytes, foreign: int):
    """Every single-byte fault at every position of ``frame``: (name, position, bytes)."""
    for p in range(len(frame)):
        yield "drop", p, frame[:p] + frame[p + 1 :]
        yield "dup", p, frame[:p] + frame[p : p + 1] + frame[p:]
        for name, b in [
            *(("start", s) for s in [*STARTS, ANNOUNCE]),
            ("end", END),
            ("foreign", foreign),
            ("invalid", 250),
            ("keepalive", KEEP),
        ]:
            if frame[p] != b:
                yield name, p, frame[:p] + bytes([b]) + frame[p + 1 :]


@pytest.mark.parametrize("n", range(2, 6))
def test_a_report_frame_cut_or_corrupted_anywhere_resynchronises_within_one_frame(n: int) -> None:
    h0, _ = agreed(n)
    f1, f2, f3 = ([10 * k + i for i in range(n)] for k in (1, 2, 3))
    w1, w2, w3 = (h0.send_frame(f, 0.0) for f in (f1, f2, f3))
    cases = 0
    for name, p, bad in damaged(w2, int(StatusCode.MODE_FREE)):
        cases += 1
        _, d = agreed(n)
        ev = d.receive_data(w1 + bad + w3, 0.0)
        got = [[b.beta_deg for b in e.betas] for e in ev if isinstance(e, ReportFrame)]
        # harmless: a repeated start or end, or the start turned into another number
        # (the display still acts on the right betas; its reply goes unpaired)
        harmless = (name == "dup" and p in (0, n + 1)) or (
            name == "start" and p == 0 and bad[0] in STARTS
        )
        assert got == ([f1, f2, f3] if harmless else [f1, f3]), (name, p)
        if not harmless:
            assert d.stats.frames_lost >= 1, (name, p)  # the loss is counted
        assert d.state is ConnectionState.OPEN
    assert cases == (n + 2) * (2 + len(STARTS) + 5) - 2  # (END and start are not faults)


@pytest.mark.parametrize("n", range(2, 6))
def test_a_reply_frame_cut_or_corrupted_anywhere_keeps_the_pairing(n: int) -> None:
    """Lockstep exchanges: the damaged reply is lost, counted; the next pairs by number."""
    h0, d0 = agreed(n)
    template = d0.send_frame([PreContact(i) for i in range(n)], 1)
    for name, p, _ in damaged(template, int(StatusCode.SURFACE_SOFT)):
        h, d = agreed(n)
        got = []
        for k in range(3):
            betas = [20 * k + i for i in range(n)]
            (rep,) = d.receive_data(h.send_frame(betas, 0.0), 0.0)
            wire = d.send_frame([PreContact((b + i) % 51) for i, b in enumerate(betas)], rep.seq)
            if k == 1:
                wire = dict(
                    ((nm, q), w) for nm, q, w in damaged(wire, int(StatusCode.SURFACE_SOFT))
                ).get((name, p), wire)
            for e in h.receive_data(wire, 0.0):
                if isinstance(e, FrameReply):
                    got.append(e)
                    # each finger's reply goes with that finger's own beta of the same frame
                    want = [PreContact((b + i) % 51) for i, b in enumerate(e.betas_deg)]
                    assert list(e.commands) == want, (name, p)
        firsts = [e.betas_deg[0] for e in got]
        harmless = name == "dup" and p in (0, n + 1)
        assert firsts == ([0, 20, 40] if harmless else [0, 40]), (name, p)
        if not harmless:
            assert h.stats.frames_lost + h.stats.unpaired_replies >= 1, (name, p)
        assert not h.outstanding_frames  # the lost one's report was dropped, counted


@pytest.mark.parametrize("n", range(2, 6))
def test_a_slot_corrupted_into_another_valid_code_is_that_fingers_own_error(n: int) -> None:
    """Not detected (no check byte): the exposure of the one-byte link, never misattributed."""
    h, d = agreed(n)
    for p in range(1, n + 1):
        wire = bytearray(h.send_frame([90] * n, 0.0))
        wire[p] = 91
        (rep,) = d.receive_data(bytes(wire), 0.0)
        assert [b.beta_deg for b in rep.betas] == [91 if i == p - 1 else 90 for i in range(n)]


def test_the_rule_table_covers_every_phase_and_byte_class() -> None:
    phases = {p for p, _ in FRAME_TRANSITIONS}
    assert phases == set(FramePhase)
    assert len(FRAME_TRANSITIONS) == len(FramePhase) * len(protocol._frames.ByteClass)


def test_link_control_inside_a_frame_stop_at_once() -> None:
    h, d = agreed(3)
    w = h.send_frame([1, 2, 3], 0.0)
    # KEEPALIVE and HELLO inside a frame: handled, the frame goes on around them
    ev = d.receive_data(w[:2] + bytes([KEEP, HELLO]) + w[2:], 0.0)
    assert ev[0] == PeerHello() and ev[-1].betas == (FingerAngle(1), FingerAngle(2), FingerAngle(3))
    assert d.stats.keepalives_received == 1 and d.stats.frames_lost == 0
    # STOP inside a frame: honoured at once, the frame in progress is discarded
    w2, w3 = h.send_frame([4, 5, 6], 0.0), h.send_frame([7, 8, 9], 0.0)
    for cut in range(1, len(w2)):
        d2 = DisplayConnection(fingers=3)
        d2.receive_data(HapticConnection(fingers=3).hello(0.0), 0.0)
        ev = d2.receive_data(w2[:cut], 0.0) + d2.receive_data(bytes([STOP]), 0.0)
        assert ev == [PeerStopped()] and d2.state is ConnectionState.STOPPED
        ev = d2.receive_data(w2[cut:] + w3, 0.0)
        assert [e.betas for e in ev if isinstance(e, ReportFrame)] == [
            (FingerAngle(7), FingerAngle(8), FingerAngle(9))
        ]
        assert d2.stats.frame_discards["STOP inside the frame"] == 1
        assert d2.state is ConnectionState.OPEN  # the next exchange reopens, as today
    # the haptic side too: a STOP inside a reply frame
    ev = h.receive_data(bytes([STARTS[1], 3, STOP, 4, 5, END]), 0.0)
    assert ev == [PeerStopped()] and h.stats.frame_discards["STOP inside the frame"] == 1


def test_a_backlog_of_reply_frames_in_one_read_pairs_each_with_its_report() -> None:
    h, d = agreed(2)
    wire = b""
    for k in range(12):  # more than the 8 sequence numbers: they wrap
        (rep,) = d.receive_data(h.send_frame([k, 100 + k], 0.0), 0.0)
        wire += d.send_frame([PreContact(k % 51), Force(k)], rep.seq)
    ev = h.receive_data(wire, 0.01)
    assert [(e.betas_deg, e.commands) for e in ev] == [
        ((k, 100 + k), (PreContact(k % 51), Force(k))) for k in range(12)
    ]
    # a lost reply frame: the next one pairs by its number, the lost one is counted
    for k in range(3):
        h.send_frame([k, k], 0.1)
    seqs = [s for s, _, _ in h.outstanding_frames]
    ev = h.receive_data(d.send_frame([PreContact(9), PreContact(9)], seqs[1]), 0.11)
    assert ev[0].betas_deg == (1, 1) and h.stats.unanswered_dropped == 1
    assert [s for s, _, _ in h.outstanding_frames] == seqs[2:]


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 5))
def test_the_same_frames_and_counts_however_a_damaged_stream_is_grouped(seed: int, n: int) -> None:
    rng = random.Random(seed)
    h, _ = agreed(n)
    stream = bytearray()
    for _ in range(60):
        w = bytearray(h.send_frame([rng.randrange(181) for _ in range(n)], 0.0))
        if rng.random() < 0.3:
            p = rng.randrange(len(w))
            op = rng.choice(("drop", "dup", "flip"))
            if op == "drop":
                del w[p]
            elif op == "dup":
                w.insert(p, w[p])
            else:
                w[p] = rng.randrange(256)
        stream += w
    data = bytes(stream)
    results = []
    for cuts in ([], sorted(rng.sample(range(1, len(data)), 40)), list(range(1, len(data)))):
        d = DisplayConnection(fingers=n)
        d.receive_data(HapticConnection(fingers=n).hello(0.0), 0.0)
        ev = feed(d, data, cuts)
        s = dict(vars(d.stats))
        s.pop("deferred_calls"), s.pop("deferred_bytes")
        results.append((ev, s))
    assert results[0] == results[1] == results[2]


def test_the_readme_carries_the_cost_table_and_the_ceilings_add_up() -> None:
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "docs" / "wire.md").read_text()
    assert protocol.cost_table_markdown() in readme, "docs/wire.md's cost table is stale"
    # one finger: today's 2.08 ms per exchange at 9600 baud; N fingers: 2 (N + 2) bytes
    assert protocol.exchange_ceiling_hz(1, 9600) == pytest.approx(480.0)
    for n in range(2, 6):
        for baud in protocol.TABLE_BAUDS:
            lock = protocol.exchange_ceiling_hz(n, baud)
            assert lock == pytest.approx(baud / (10 * 2 * (n + 2)))
            assert protocol.exchange_ceiling_hz(n, baud, pipelined=True) == pytest.approx(2 * lock)
    for bad in (0, -9600, float("inf"), float("nan"), True, "9600"):
        with pytest.raises(ValueError, match="baud"):
            protocol.exchange_ceiling_hz(2, bad)
