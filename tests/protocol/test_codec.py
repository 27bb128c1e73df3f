"""The codec over every byte value, both directions, and its contract edges."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest
from hypothesis import given
from hypothesis import strategies as st

import protocol
from protocol import (
    STATUS_DIRECTIONS,
    Direction,
    FingerAngle,
    Force,
    Invalid,
    PreContact,
    Status,
    StatusCode,
    command_for_contact,
    decode_command,
    decode_report,
    encode_command,
    encode_report,
)

REPORT_CODES = {int(c) for c, d in STATUS_DIRECTIONS.items() if Direction.REPORT in d}
COMMAND_CODES = {int(c) for c, d in STATUS_DIRECTIONS.items() if Direction.COMMAND in d}


@pytest.mark.parametrize("byte", range(256))
def test_every_report_byte(byte: int) -> None:
    msg = decode_report(byte)
    if byte <= 180:
        assert msg == FingerAngle(byte)
        assert encode_report(msg) == byte
        assert encode_report(float(byte)) == byte
    elif byte in REPORT_CODES:
        assert msg == Status(StatusCode(byte))
        assert encode_report(msg) == byte
    else:
        assert msg == Invalid(byte)


@pytest.mark.parametrize("byte", range(256))
def test_every_command_byte(byte: int) -> None:
    msg = decode_command(byte)
    if byte <= 50:
        assert msg == PreContact(byte)
    elif byte <= 151:
        assert msg == Force(byte - 51)
    elif byte in COMMAND_CODES:
        assert msg == Status(StatusCode(byte))
    else:
        assert msg == Invalid(byte)
        with pytest.raises(ValueError):
            encode_command(msg)
        return
    assert encode_command(msg) == byte


def test_byte_map_counts() -> None:
    reports = [decode_report(b) for b in range(256)]
    commands = [decode_command(b) for b in range(256)]
    assert sum(isinstance(m, FingerAngle) for m in reports) == 181
    assert sum(isinstance(m, PreContact) for m in commands) == 51
    assert sum(isinstance(m, Force) for m in commands) == 101
    # the hello/ack/stop pair and DECAFF-B's zone codes exist where the issue asks
    for code in (StatusCode.HELLO, StatusCode.HELLO_ACK, StatusCode.STOP):
        assert decode_report(int(code)) == Status(code)
        assert decode_command(int(code)) == Status(code)
    for code in (StatusCode.ZONE_EMPTY, StatusCode.ZONE_OCCUPIED):
        assert decode_command(int(code)) == Status(code)
        assert decode_report(int(code)) == Invalid(int(code))


@pytest.mark.parametrize("bad", [-1, 256, 1000, -(2**40), 3.0, "7", None, True, b"\x01"])
def test_decoding_anything_but_a_byte_raises_value_error(bad) -> None:
    with pytest.raises(ValueError):
        decode_report(bad)
    with pytest.raises(ValueError):
        decode_command(bad)


@pytest.mark.parametrize(
    ("beta", "byte"),
    [
        (0.0, 0),
        (0.49, 0),
        (0.5, 1),
        (59.5, 60),
        (60.49999, 60),
        (-3.0, 0),
        (-0.5, 0),
        (180.0, 180),
        (180.4, 180),
        (250.0, 180),
        (1e300, 180),
        (-1e300, 0),
        (7, 7),
    ],
)
def test_encode_report_rounds_half_up_and_clamps(beta: float, byte: int) -> None:
    assert encode_report(beta) == byte


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_encode_report_rejects_non_finite(bad: float) -> None:
    with pytest.raises(ValueError, match="finite"):
        encode_report(bad)


@pytest.mark.parametrize("bad", ["60", None, True, [60]])
def test_encode_report_rejects_non_numbers(bad) -> None:
    with pytest.raises(ValueError):
        encode_report(bad)


def test_status_in_wrong_direction_cannot_be_encoded() -> None:
    with pytest.raises(ValueError):
        encode_report(Status(StatusCode.ZONE_OCCUPIED))
    with pytest.raises(ValueError):
        encode_command(Status(StatusCode.MODE_HOLD))


@pytest.mark.parametrize(
    ("factory", "bad"),
    [
        (PreContact, 51),
        (PreContact, -1),
        (PreContact, 2.0),
        (Force, 101),
        (Force, -1),
        (Force, True),
        (FingerAngle, 181),
        (FingerAngle, 1.5),
        (Status, 240),
    ],
)
def test_messages_validate_their_payload(factory, bad) -> None:
    with pytest.raises(ValueError):
        factory(bad)


@pytest.mark.parametrize(
    ("alpha", "force", "expected"),
    [
        (50.0, 0.0, PreContact(50)),
        (80.0, 0.0, PreContact(50)),  # nothing in range
        (12.4, 0.0, PreContact(12)),
        (12.5, 0.0, PreContact(13)),
        (1.0, 0.0, PreContact(1)),  # at least 1 deg away: still alpha
        (0.999, 0.0, Force(0)),  # closer than 1 deg: the force code
        (0.0, 42.4, Force(42)),
        (-3.0, 42.5, Force(43)),
        (-3.0, 180.0, Force(100)),  # clamped: rigid
        (-3.0, -5.0, Force(0)),
    ],
)
def test_command_for_contact_rule(alpha: float, force: float, expected) -> None:
    assert command_for_contact(alpha, force) == expected


@pytest.mark.parametrize("bad", [(math.nan, 0.0), (0.0, math.nan), (math.inf, 0.0)])
def test_command_for_contact_rejects_non_finite(bad) -> None:
    with pytest.raises(ValueError):
        command_for_contact(*bad)


@given(st.integers(0, 255))
def test_round_trip_report(byte: int) -> None:
    msg = decode_report(byte)
    if not isinstance(msg, Invalid):
        assert encode_report(msg) == byte


@given(st.integers(0, 255))
def test_round_trip_command(byte: int) -> None:
    msg = decode_command(byte)
    if not isinstance(msg, Invalid):
        assert encode_command(msg) == byte


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_encode_report_is_nearest_clamped(beta: float) -> None:
    b = encode_report(beta)
    assert 0 <= b <= 180
    if 0 <= beta <= 180:
        assert abs(b - beta) <= 0.5


@given(st.floats(-200, 200), st.floats(-1e6, 1e6))
def test_command_for_contact_always_encodable(alpha: float, force: float) -> None:
    msg = command_for_contact(alpha, force)
    byte = encode_command(msg)
    assert decode_command(byte) == msg
    assert isinstance(msg, PreContact) == (alpha >= 1.0)
    if isinstance(msg, PreContact):
        assert abs(msg.alpha_deg - min(alpha, 50)) <= 0.5


def test_importing_protocol_loads_no_io_or_numerics() -> None:
    code = (
        "import sys, protocol; protocol.byte_map_markdown();"
        "mods = ('serial', 'pyglet', 'numpy', 'socket', 'threading');"
        "bad = [m for m in mods if m in sys.modules];"
        "print(','.join(bad))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"protocol imported {out.stdout.strip()}"


def test_readme_documents_the_full_byte_map() -> None:
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "docs" / "wire.md").read_text()
    assert protocol.byte_map_markdown() in readme, (
        "docs/wire.md's byte map is stale: python -m protocol"
    )
