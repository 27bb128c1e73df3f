"""vr_pc's hand: one contact model per finger, report frames answered slot by slot."""

import csv

import pytest

import protocol
from protocol import HapticConnection, StatusCode
from shared.endpoint import Endpoint
from shared.link import memory_link_pair
from vr_pc.contact_model import ContactModel, ContactParams, Surface
from vr_pc.exchange_log import COLUMNS, FINGER_COLUMNS, ExchangeLog, hand_columns
from vr_pc.hand_flags import parse_surfaces, resolve_hand
from vr_pc.hand_model import HandModel
from vr_pc.responder import Responder

RIGID = 7142.0
SURFACES = (Surface(40, RIGID, 0), Surface(60, 71.42, 0), Surface(80, RIGID, 0))


def _expected(surface: Surface, beta: int, params: ContactParams) -> int:
    """Finger's own reply code for ``beta`` (B = 0: the code depends on beta alone)."""
    return ContactModel(surface, params).update(beta, 0.0).reply_byte


# -- the model ---------------------------------------------------------------------------


def test_each_slot_is_its_own_fingers_model():
    params = ContactParams(announce=False)
    hand = HandModel(SURFACES, params)
    for betas in ((30, 30, 30), (41, 61, 81), (79, 45, 10), (180, 0, 90)):
        states = hand.update(betas, 1.0)
        got = tuple(s.reply_byte for s in states)
        assert got == tuple(_expected(s, b, params) for s, b in zip(SURFACES, betas, strict=True))
    # the same beta gets three different answers: three surfaces, three K
    codes = [s.reply_byte for s in hand.update((61, 61, 61), 2.0)]
    assert len(set(codes)) == 3


def test_velocity_is_each_fingers_own():
    hand = HandModel([Surface(60, 7142, 650)] * 2, ContactParams(announce=False))
    hand.update((50, 50), 0.0)
    a, b = hand.update((62, 50), 0.1)  # finger 1 moved 12 deg, finger 2 stayed
    assert a.velocity_m_per_s > 0 and b.velocity_m_per_s == 0


def test_one_announcement_frame_carries_every_fingers_class():
    hand = HandModel(SURFACES, ContactParams(announce_period_s=1.0))
    first = hand.announcement(hand.update((0, 0, 0), 0.0))
    rigid, soft = StatusCode.SURFACE_RIGID, StatusCode.SURFACE_SOFT
    assert [m.code for m in first] == [rigid, soft, rigid]
    assert hand.announcement(hand.update((1, 1, 1), 0.1)) is None  # none due
    hand.models[1].surface = Surface(60, RIGID, 0)  # finger 2's class changes
    again = hand.announcement(hand.update((2, 2, 2), 0.2))
    assert [m.code for m in again] == [rigid, rigid, rigid]


def test_a_fixed_hand_keeps_its_count_a_following_one_resizes():
    fixed = HandModel(SURFACES)
    assert not fixed.resize(3)
    with pytest.raises(ValueError, match="shows 3 fingers, not 4"):
        fixed.resize(4)
    follow = HandModel(
        SURFACES, surfaces_for=lambda n: [Surface(10 * (i + 1), RIGID, 0) for i in range(n)]
    )
    assert follow.resize(5) and follow.fingers == 5
    assert [s.position_deg for s in follow.surfaces] == [10, 20, 30, 40, 50]
    with pytest.raises(ValueError, match="1..5"):
        follow.resize(6)


def test_coding_and_modes_reach_every_finger():
    hand = HandModel(SURFACES)
    hand.set_coding("decaff-b")
    assert all(m.params.coding == "decaff-b" for m in hand.models)
    modes = [
        protocol.Status(c)
        for c in (StatusCode.MODE_HOLD, StatusCode.MODE_FREE, StatusCode.MODE_SAFE)
    ]
    hand.handle_modes(modes)
    assert [m.haptic_mode for m in hand.models] == ["hold", "free", "safe"]


def test_a_frame_of_the_wrong_size_is_refused():
    with pytest.raises(ValueError, match="3 fingers need 3 betas, got 2"):
        HandModel(SURFACES).update((1, 2), 0.0)


# -- the flags ---------------------------------------------------------------------------

BASE = Surface(60, RIGID, 650)


def test_no_hand_flag_is_todays_one_finger_display():
    assert resolve_hand(fingers=None, surfaces=None, surface_flag_given=True, base=BASE) is None


def test_fingers_alone_puts_every_finger_at_the_surface():
    plan = resolve_hand(fingers=3, surfaces=None, surface_flag_given=False, base=BASE)
    assert plan.fingers == 3 and plan.surfaces == (BASE,) * 3 and plan.surfaces_for is None


def test_surfaces_give_each_finger_its_angle_with_the_shared_k_and_b():
    plan = resolve_hand(fingers=None, surfaces="40, 60,80.5", surface_flag_given=False, base=BASE)
    assert plan.fingers == 3
    assert [s.position_deg for s in plan.surfaces] == [40, 60, 80.5]
    assert all(s.stiffness_n_per_m == RIGID and s.damping_n_s_per_m == 650 for s in plan.surfaces)


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"fingers": 2, "surfaces": "40,60,80"}, "--fingers 2 but --surfaces gives 3"),
        ({"fingers": 0}, "--fingers must be a whole number 1..5"),
        ({"fingers": 6}, "--fingers must be a whole number 1..5"),
        ({"surfaces": "40,nan"}, "finger 2's angle 'nan' must be a finite number 0..180 deg"),
        ({"surfaces": "40,60:inf"}, "finger 2's K 'inf' must be a finite number 0..1e+07 N/m"),
        ({"surfaces": "40:1:-1"}, "finger 1's B '-1' must be a finite number 0..100000 N·s/m"),
        ({"surfaces": "40:1:2:3"}, "finger 1's '40:1:2:3' is not ANGLE[:K[:B]]"),
        ({"surfaces": "40,x"}, "finger 2's angle 'x' is not a number"),
        ({"surfaces": "181"}, "finger 1's angle '181' must be"),
        ({"surfaces": "1,2,3,4,5,6"}, "1..5 angles"),
        ({"surfaces": ""}, "finger 1's angle '' is not a number"),
        ({"surfaces": "40,60", "surface_flag_given": True}, "drop it when --surfaces"),
    ],
)
def test_bad_hand_flags_are_one_line_naming_the_flag(kw, message):
    args = {"fingers": None, "surfaces": None, "surface_flag_given": False, "base": BASE} | kw
    with pytest.raises(ValueError) as exc:
        resolve_hand(**args)
    assert message in str(exc.value) and "\n" not in str(exc.value)


def test_parse_surfaces_reads_every_valid_angle_and_own_k_b():
    assert parse_surfaces("0,180,90.25") == (
        (0.0, None, None),
        (180.0, None, None),
        (90.25, None, None),
    )
    assert parse_surfaces("60:71.42, 80:7142:0") == ((60.0, 71.42, None), (80.0, 7142.0, 0.0))


def test_a_finger_given_its_own_k_and_b_keeps_them():
    plan = resolve_hand(
        fingers=3, surfaces="40,60:71.42,80:1:2", surface_flag_given=False, base=BASE
    )
    assert plan.surfaces == (Surface(40, RIGID, 650), Surface(60, 71.42, 650), Surface(80, 1, 2))


# -- the exchange log --------------------------------------------------------------------


def test_one_finger_log_keeps_todays_columns(tmp_path):
    log = ExchangeLog(tmp_path / "one.csv", 0.0)
    log.add(0.5, ContactModel(BASE).update(40, 0.5))
    log.close()
    rows = list(csv.reader((tmp_path / "one.csv").open()))
    assert tuple(rows[0]) == COLUMNS and rows[1][1] == "40" and rows[1][8] == "20"


def test_hand_log_has_one_numbered_group_per_finger(tmp_path):
    path = tmp_path / "hand.csv"
    log = ExchangeLog(path, 1.0, hand=3)
    hand = HandModel(SURFACES, ContactParams(announce=False))
    log.add_frame(1.25, 4, hand.update((30, 61, 81), 1.25))
    log.close()
    rows = list(csv.DictReader(path.open()))
    assert tuple(rows[0]) == hand_columns(3)
    r = rows[0]
    assert (r["t_s"], r["fingers"], r["seq"]) == ("0.25", "3", "4")
    for i, (s, b) in enumerate(zip(SURFACES, (30, 61, 81), strict=True), 1):
        assert r[f"beta_byte_{i}"] == str(b)
        assert r[f"reply_byte_{i}"] == str(_expected(s, b, ContactParams(announce=False)))


def test_following_hand_log_leaves_missing_fingers_empty(tmp_path):
    path = tmp_path / "follow.csv"
    log = ExchangeLog(path, 0.0, hand=5)
    log.add_frame(0.0, 0, HandModel(SURFACES[:2]).update((1, 2), 0.0))
    log.close()
    header, row = list(csv.reader(path.open()))
    assert len(header) == 3 + 5 * len(FINGER_COLUMNS) == len(row)
    assert row[1] == "2" and all(c == "" for c in row[3 + 2 * len(FINGER_COLUMNS) :])


# -- the responder -----------------------------------------------------------------------


def _framed(fingers, hand, display_fingers):
    vr_link, hp_link = memory_link_pair(("vr", "haptic"))
    conn = protocol.DisplayConnection(fingers=display_fingers)
    responder = Responder(Endpoint(vr_link, conn), hand)
    haptic = HapticConnection(fingers=fingers, coding="decaff-a")
    hp_link.send_bytes(haptic.hello(0.0))
    responder.service(0.5)
    events = haptic.receive_data(hp_link.receive(0.5), 0.01)
    return responder, haptic, hp_link, events


def _answers(responder, haptic, link, betas):
    link.send_bytes(haptic.send_frame(betas, 0.02))
    assert responder.service(0.5) == 1
    out = []
    for _ in range(20):
        data = link.receive(0.05)
        out += haptic.receive_data(data, 0.03)
        if any(isinstance(e, protocol.FrameReply) for e in out) and not data:
            break
    return out


def test_a_report_frame_gets_one_reply_frame_slot_by_slot():
    params = ContactParams()
    responder, haptic, link, events = _framed(3, HandModel(SURFACES, params), 3)
    assert any(isinstance(e, protocol.FingersAgreed) and e.fingers == 3 for e in events)
    out = _answers(responder, haptic, link, (41, 61, 81))
    (reply,) = [e for e in out if isinstance(e, protocol.FrameReply)]
    want = tuple(_expected(s, b, params) for s, b in zip(SURFACES, (41, 61, 81), strict=True))
    assert tuple(protocol.encode_command(c) for c in reply.commands) == want
    assert reply.betas_deg == (41, 61, 81)
    (ann,) = [e for e in out if isinstance(e, protocol.AnnouncementFrame)]
    assert [m.code for m in ann.messages] == [
        StatusCode.SURFACE_RIGID, StatusCode.SURFACE_SOFT, StatusCode.SURFACE_RIGID
    ]  # fmt: skip
    assert responder.frames == 1 and responder.betas == 3


def test_a_refused_count_is_said_and_shown(caplog):
    with caplog.at_level("ERROR", logger="vr_pc.responder"):
        responder, haptic, _, events = _framed(3, HandModel(SURFACES[:2]), 2)
    refused = [e for e in events if isinstance(e, protocol.FingersRefused)]
    assert refused and "start vr-pc with --fingers 3" in refused[0].reason
    assert "this display shows 2: refused" in responder.link_error
    assert "finger count refused" in caplog.text


def test_a_following_hand_takes_the_offered_count():
    hand = HandModel(SURFACES[:1], surfaces_for=lambda n: SURFACES[:n] if n <= 3 else [BASE] * n)
    responder, haptic, link, events = _framed(3, hand, None)
    assert responder.hand.fingers == 3 and responder.link_error is None
    out = _answers(responder, haptic, link, (41, 61, 81))
    assert [e for e in out if isinstance(e, protocol.FrameReply)]


def test_a_refused_sessions_reports_are_never_answered_until_a_new_hello():
    responder, haptic, link, _ = _framed(3, HandModel(SURFACES[:2]), 2)
    link.send_bytes(bytes((40,)))  # a beta of the refused session
    responder.service(0.2)
    assert link.receive(0.1) == b"" and responder.unanswered_refused == 1
    two = HapticConnection(fingers=2, coding="decaff-a")  # haptic_pc restarted right
    link.send_bytes(two.hello(0.0))
    responder.service(0.5)
    events = two.receive_data(link.receive(0.5), 0.01)
    assert any(isinstance(e, protocol.FingersAgreed) and e.fingers == 2 for e in events)
    assert not responder.refused and responder.link_error is None
    link.send_bytes(two.send_frame((41, 61), 0.02))
    assert responder.service(0.5) == 1


def test_a_following_hand_facing_one_finger_answers_it_as_finger_1():
    hand = HandModel(SURFACES, surfaces_for=lambda n: SURFACES[:n])
    responder, haptic, link, events = _framed(1, hand, None)
    assert not any(isinstance(e, protocol.FingersRefused) for e in events)
    link.send_bytes(haptic.send(protocol.FingerAngle(30), 0.02))
    assert responder.service(0.5) == 1
    assert responder.hand.fingers == 1
    assert link.receive(0.5)[:1] == bytes((_expected(SURFACES[0], 30, ContactParams()),))


def test_the_lockstep_display_peer_answers_frames_like_the_responder():
    from vr_pc.display_peer import DisplayPeer

    params = ContactParams()
    peer = DisplayPeer(HandModel(SURFACES, params))
    haptic = HapticConnection(fingers=3, coding="decaff-a")
    haptic.hello(0.0)
    # the peer's side of the handshake is done; the haptic side learns it from these
    haptic.receive_data(
        bytes((StatusCode.HELLO_ACK, StatusCode.CODING_ACCEPTED, StatusCode.FINGERS_ACCEPTED)),
        0.0,
    )
    assert haptic.fingers == 3
    out = b""
    for i, b in enumerate(haptic.send_frame((41, 61, 81), 0.01)):
        answer = bytes(peer(b, 0.01))
        assert answer == b"" or i == 4  # nothing before the frame's end
        out += answer
    events = haptic.receive_data(out, 0.02)
    (reply,) = [e for e in events if isinstance(e, protocol.FrameReply)]
    want = [_expected(s, b, params) for s, b in zip(SURFACES, (41, 61, 81), strict=True)]
    assert [protocol.encode_command(c) for c in reply.commands] == want
    assert any(isinstance(e, protocol.AnnouncementFrame) for e in events)


def test_a_one_finger_display_answers_every_beta_even_after_refusing_an_offer():
    """Today's display, byte for byte: a random stream's offer must not silence it."""
    responder, haptic, link, events = _framed(3, HandModel(SURFACES[:1]), 1)
    assert any(isinstance(e, protocol.FingersRefused) for e in events)
    link.send_bytes(bytes((40,)))
    assert responder.service(0.5) == 1 and not responder.refused
    assert link.receive(0.5)[:1] == bytes((_expected(SURFACES[0], 40, ContactParams()),))
