"""A mechanism on the link: the joint code and the mechanism offer of the pure connections."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import protocol
from protocol import (
    ConnectionState,
    DisplayConnection,
    FingerAngle,
    FingersAgreed,
    FingersOffered,
    FingersRefused,
    Force,
    FrameReply,
    HapticConnection,
    MechanismRefused,
    PreContact,
    ReportFrame,
    Status,
    StatusCode,
    decode_positions,
    encode_positions,
    joint_codes,
    mechanism_slots,
)

HELLO, ACK = 240, 241
MECHANISMS = tuple(protocol.MECHANISM_JOINTS)
ACCEPTED = int(StatusCode.MECHANISM_ACCEPTED)
REFUSED = int(StatusCode.MECHANISM_REFUSED)


def agreed(mechanism: str) -> tuple[HapticConnection, DisplayConnection]:
    h = HapticConnection(mechanism=mechanism)
    d = DisplayConnection(mechanism=mechanism)
    d.receive_data(h.hello(0.0), 0.0)
    ev = h.receive_data(d.data_to_send(), 0.0)
    assert isinstance(ev[-1], FingersAgreed) and ev[-1].fingers == mechanism_slots(mechanism)
    assert h.mechanism == d.mechanism == mechanism
    assert h.fingers == d.fingers == mechanism_slots(mechanism)
    return h, d


# -- the joint code --------------------------------------------------------------------


def test_every_mechanism_has_two_slots_a_joint_and_fits_a_frame() -> None:
    assert {m: mechanism_slots(m) for m in MECHANISMS} == {
        "prismatic": 2, "revolute": 2, "3p": 6, "rrr": 6,
    }  # fmt: skip
    assert max(mechanism_slots(m) for m in MECHANISMS) == protocol.MAX_SLOTS
    assert set(protocol.OFFER_MECHANISMS.values()) == set(MECHANISMS)
    with pytest.raises(ValueError, match="mechanism must be one of"):
        joint_codes("scara")


@pytest.mark.parametrize("unit", ["m", "rad"])
def test_every_position_code_round_trips_and_both_digits_are_betas(unit: str) -> None:
    code = joint_codes("prismatic" if unit == "m" else "revolute")[0]
    for p in range(0, 181 * 181, 7):
        high, low = divmod(p, 181)
        q = code.position(high, low)
        assert code.digits(q) == (high, low)
        assert code.in_range(q)
    assert code.digits(0.0) == divmod(16380, 181)
    assert code.digits(-1e9) == (0, 0) and code.digits(1e9) == (180, 180)  # ends, clamped
    assert not code.in_range(1.01 * code.position_limit) and not code.in_range(math.nan)
    with pytest.raises(ValueError, match="finite"):
        code.digits(math.inf)
    for bad in (-1, 181, 1.5, True, None):
        with pytest.raises(ValueError, match="digit must be 0..180"):
            code.position(bad, 0)  # type: ignore[arg-type]


def test_the_steps_are_the_documented_ones() -> None:
    x, theta = joint_codes("prismatic")[0], joint_codes("revolute")[0]
    assert x.position_step == pytest.approx(1e-5) and x.gap_step == pytest.approx(5e-4)
    assert theta.position_step == pytest.approx(math.radians(0.01))
    assert theta.gap_step == pytest.approx(math.radians(0.2))
    assert x.position_limit == pytest.approx(0.1638)
    assert math.degrees(theta.position_limit) == pytest.approx(163.8)


def test_gap_codes_round_to_the_nearest_step_and_50_means_nothing_in_range() -> None:
    x = joint_codes("3p")[0]
    assert [x.gap_code(d) for d in (-1.0, 0.0, 0.2e-3, 0.26e-3, 10e-3, 24.7e-3, 24.8e-3)] == [
        0, 0, 0, 1, 20, 49, 50,
    ]  # fmt: skip
    assert x.gap_code(math.inf) == 50 and x.gap(50) == math.inf
    assert x.gap(20) == pytest.approx(10e-3)
    with pytest.raises(ValueError, match="nan"):
        x.gap_code(math.nan)
    for bad in (-1, 51, 2.0, True):
        with pytest.raises(ValueError, match="gap code is 0..50"):
            x.gap(bad)  # type: ignore[arg-type]


@settings(max_examples=200, deadline=None)
@given(
    st.sampled_from(MECHANISMS),
    st.lists(st.floats(-0.16, 0.16, allow_nan=False), min_size=3, max_size=3),
)
def test_positions_survive_the_wire_to_half_a_step(mechanism: str, q: list[float]) -> None:
    codes = joint_codes(mechanism)
    q = q[: len(codes)]
    slots = encode_positions(mechanism, q)
    assert len(slots) == mechanism_slots(mechanism) and all(0 <= s <= 180 for s in slots)
    back = decode_positions(mechanism, [FingerAngle(s) for s in slots])
    for c, a, b in zip(codes, q, back, strict=True):
        assert abs(a - b) <= 0.5 * c.position_step + 1e-15
    assert decode_positions(mechanism, slots) == back  # plain bytes too


def test_a_wrong_count_of_positions_or_slots_is_refused() -> None:
    with pytest.raises(ValueError, match="3 joint"):
        encode_positions("rrr", [0.0])
    with pytest.raises(ValueError, match="reports 2 slots"):
        decode_positions("prismatic", [1, 2, 3])


# -- the offer -------------------------------------------------------------------------


@pytest.mark.parametrize("mechanism", MECHANISMS)
def test_the_same_mechanism_is_accepted_and_frames_carry_two_slots_a_joint(mechanism) -> None:
    h = HapticConnection(mechanism=mechanism)
    hello = h.hello(0.0)
    offer = int(protocol.MECHANISM_CODES[mechanism])
    assert list(hello) == [HELLO, int(StatusCode.CODING_ALPHA), offer]
    d = DisplayConnection(mechanism=mechanism)
    ev = d.receive_data(hello, 0.0)
    n = mechanism_slots(mechanism)
    assert ev[-1] == FingersOffered(
        n, n, True, f"haptic_pc offers the {mechanism} mechanism: accepted ({n} slots a frame)"
    )
    assert list(d.data_to_send()) == [ACK, int(StatusCode.CODING_ACCEPTED), ACCEPTED]
    h.receive_data(bytes([ACK, int(StatusCode.CODING_ACCEPTED), ACCEPTED]), 0.01)
    assert h.mechanism == mechanism and h.fingers == n and h.state is ConnectionState.OPEN
    q = [0.01 * (j + 1) for j in range(n // 2)]
    frame = h.send_frame(encode_positions(mechanism, q), 0.02)
    assert len(frame) == n + 2
    (rf,) = d.receive_data(frame, 0.02)
    assert isinstance(rf, ReportFrame)
    step = max(c.position_step for c in joint_codes(mechanism))
    assert decode_positions(mechanism, rf.betas) == pytest.approx(q, abs=0.5 * step)
    replies = [PreContact(7), Force(100), Status(StatusCode.ZONE_OCCUPIED)] * (n // 2)
    replies = replies[:n]
    (fr,) = h.receive_data(d.send_frame(replies, rf.seq), 0.03)
    assert isinstance(fr, FrameReply) and fr.commands == tuple(replies)
    assert fr.betas_deg == encode_positions(mechanism, q)  # the exact report it answers


def test_another_mechanism_is_refused_naming_both_and_haptic_goes_to_error() -> None:
    h, d = HapticConnection(mechanism="rrr"), DisplayConnection(mechanism="3p")
    ev = d.receive_data(h.hello(0.0), 0.0)
    assert ev[-1].accepted is False and ev[-1].offered == 6 and ev[-1].display_fingers == 0
    assert "--mechanism rrr" in ev[-1].message and "--mechanism 3p" in ev[-1].message
    answer = d.data_to_send()
    assert answer[-1] == REFUSED and d.fingers == 1 and d.mechanism is None
    (*_, err) = h.receive_data(answer, 0.01)
    assert isinstance(err, MechanismRefused) and isinstance(err, FingersRefused)
    assert err.remote and "--mechanism rrr" in err.reason
    assert h.state is ConnectionState.ERROR and h.error == err.reason


@pytest.mark.parametrize("display_fingers", [1, 3, None])
def test_a_finger_display_refuses_a_mechanism(display_fingers) -> None:
    h, d = HapticConnection(mechanism="prismatic"), DisplayConnection(fingers=display_fingers)
    ev = d.receive_data(h.hello(0.0), 0.0)
    assert isinstance(ev[-1], FingersOffered) and not ev[-1].accepted
    assert "start vr-pc with --mechanism prismatic" in ev[-1].message
    (*_, err) = h.receive_data(d.data_to_send(), 0.01)
    assert isinstance(err, MechanismRefused) and h.state is ConnectionState.ERROR


def test_a_mechanism_display_refuses_fingers_and_a_one_finger_haptic() -> None:
    h, d = HapticConnection(fingers=3), DisplayConnection(mechanism="rrr")
    ev = d.receive_data(h.hello(0.0), 0.0)
    assert not ev[-1].accepted and "--mechanism rrr" in ev[-1].message
    (*_, err) = h.receive_data(d.data_to_send(), 0.01)
    assert isinstance(err, MechanismRefused) and "shows a mechanism" in err.reason
    # a one-finger haptic_pc: the display refuses at the first byte after the coding;
    # the one-finger side counts the code and goes on as today (it offers nothing)
    h, d = HapticConnection(), DisplayConnection(mechanism="rrr")
    d.receive_data(h.hello(0.0), 0.0)
    h.receive_data(d.data_to_send(), 0.0)
    ev = d.receive_data(h.send(FingerAngle(30), 0.01), 0.01)
    refusal = next(e for e in ev if isinstance(e, FingersOffered))
    assert refusal.offered == 1 and not refusal.accepted and "--mechanism rrr" in refusal.message
    assert d.data_to_send() == bytes([REFUSED])
    assert h.receive_data(bytes([REFUSED]), 0.02) == []
    assert h.state is ConnectionState.OPEN and h.stats.unexpected == 1


def test_an_unanswered_mechanism_offer_is_an_error_not_one_finger() -> None:
    h = HapticConnection(mechanism="revolute")
    h.hello(0.0)
    h.receive_data(bytes([ACK, int(StatusCode.CODING_ACCEPTED)]), 0.01)
    assert not any(isinstance(e, MechanismRefused) for e in h.check(0.5))
    (err,) = [e for e in h.check(1.1) if isinstance(e, MechanismRefused)]
    assert isinstance(err, MechanismRefused) and "unanswered" in err.reason
    assert h.state is ConnectionState.ERROR and h.fingers == 1
    h.receive_data(bytes([ACCEPTED]), 1.2)  # too late: changes nothing
    assert h.state is ConnectionState.ERROR and h.mechanism is None


def test_stray_answers_are_counted_and_ignored() -> None:
    h, d = agreed("rrr")
    before = h.stats.unexpected
    h.receive_data(bytes([ACCEPTED, REFUSED, int(StatusCode.FINGERS_ACCEPTED)]), 5.0)
    assert h.stats.unexpected == before + 3 and h.state is ConnectionState.OPEN
    # a finger answer to a mechanism offer inside the window is noise too
    h = HapticConnection(mechanism="rrr")
    h.hello(0.0)
    h.receive_data(
        bytes([ACK, int(StatusCode.CODING_ACCEPTED), int(StatusCode.FINGERS_ACCEPTED)]), 0.0
    )
    assert not h.fingers_settled and h.stats.unexpected == 1
    # an offer away from the coding is not an offer
    d = DisplayConnection(mechanism="rrr")
    d.receive_data(bytes([int(StatusCode.OFFER_MECHANISM_RRR)]), 0.0)
    assert d.mechanism is None and d.stats.unexpected == 1 and d.data_to_send() == b""


def test_a_restarted_display_learns_the_mechanism_again() -> None:
    h, _ = agreed("3p")
    d = DisplayConnection(mechanism="3p")
    assert d.receive_data(h.send_frame(encode_positions("3p", [0, 0, 0]), 1.0), 1.0) == []
    assert d.data_to_send() == bytes([HELLO])  # frames before a session: it asks for one
    h.receive_data(bytes([HELLO]), 1.01)
    again = h.data_to_send()
    assert again[-1] == int(StatusCode.OFFER_MECHANISM_3P)
    ev = d.receive_data(again, 1.02)
    assert ev[-1].accepted and d.mechanism == "3p" and d.fingers == 6


def test_bad_arguments_are_refused_naming_them() -> None:
    with pytest.raises(ValueError, match="mechanism must be one of"):
        HapticConnection(mechanism="delta")
    with pytest.raises(ValueError, match="fingers must be 1"):
        HapticConnection(mechanism="rrr", fingers=3)
    with pytest.raises(ValueError, match="mechanism must be one of"):
        DisplayConnection(mechanism="RRR")


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(MECHANISMS), st.data())
def test_the_handshake_and_a_frame_do_not_depend_on_how_bytes_are_grouped(mechanism, data) -> None:
    h = HapticConnection(mechanism=mechanism)
    d = DisplayConnection(mechanism=mechanism)
    stream = h.hello(0.0)
    cuts = sorted(data.draw(st.lists(st.integers(0, len(stream)), max_size=4)))
    prev = 0
    for cut in [*cuts, len(stream)]:
        d.receive_data(stream[prev:cut], 0.0)
        prev = cut
    answer = d.data_to_send()
    for b in answer:  # one byte at a time on the other side
        h.receive_data(bytes([b]), 0.0)
    assert h.mechanism == d.mechanism == mechanism
