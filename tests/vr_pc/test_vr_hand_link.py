"""vr-pc answering N fingers: real processes on a socat pair, the haptic side a framed peer.

``python -m shared.framed_peer --role haptic`` plays haptic_pc: it offers its
finger count, sends report frames (every finger's beta walking all of
0..180, bursts and byte-by-byte trickles mixed) and records every reply
frame it pairs (``--replies``). Each slot must be the contact code of *that*
finger's own surface for *that* finger's beta.
"""

from __future__ import annotations

import csv
import json
import signal
import sys

import pytest

import protocol
from shared.app import ExitCode
from vr_pc.contact_model import ContactModel, ContactParams, Surface

pytestmark = pytest.mark.integration

PEER = ["-m", "shared.framed_peer", "--role", "haptic"]


def _code(surface: Surface, beta: int) -> int:
    """The reply a finger on ``surface`` gets for ``beta`` (B = 0: beta alone decides)."""
    return ContactModel(surface, ContactParams()).update(beta, 0.0).reply_byte


def _vr(spawn, vrkit, port, *flags, name="vr"):
    vr = spawn([*vrkit.VR, "--port", port, "--no-window", *flags], name=name)
    vr.wait_for_line("READY", timeout_s=30)
    return vr


def test_three_fingers_each_slot_from_its_own_surface(socat_pair, spawn, vrkit, tmp_path):
    a, b = socat_pair
    log, replies = tmp_path / "vr.csv", tmp_path / "replies.jsonl"
    surfaces = [Surface(x, k, 0.0) for x, k in ((40, 7142), (60, 71.42), (80, 7142))]
    vr = _vr(
        spawn, vrkit, a, "--surfaces", "40,60:71.42,80", "--stiffness", "7142", "--damping",
        "0", "--log", str(log),
    )  # fmt: skip
    ready = vr.lines[0]
    assert ready.endswith(" fingers=3 surfaces_deg=40,60,80"), ready
    peer = spawn(
        [sys.executable, *PEER, "--port", b, "--fingers", "3", "--frames", "400",
         "--schedule", "mixed", "--replies", str(replies), "--timeout", "20"],
        name="peer",
    )  # fmt: skip
    assert peer.wait(60) == 0, peer.stderr()
    summary = json.loads(peer.lines[-1])
    assert summary["frames"] == 400 and summary["mismatches"] == 0
    assert summary["frames_lost"] == 0 and summary["unpaired_replies"] == 0
    rows = [json.loads(line) for line in replies.read_text().splitlines()]
    assert len(rows) == 400
    seen = set()
    for r in rows:
        want = [_code(s, beta) for s, beta in zip(surfaces, r["betas"], strict=True)]
        assert r["codes"] == want, r
        seen.update(r["codes"])
    assert {20, 50, 51, 151} <= seen  # alpha, out of range, 0 % and 100 % all exercised
    assert any(52 <= c <= 150 for c in seen)  # the soft finger's partial forces
    vr.signal(signal.SIGTERM)
    assert vr.wait(10) == ExitCode.OK
    stats = json.loads(vr.lines[-1][len("STATS ") :])
    assert stats["fingers"] == 3 and stats["report_frames"] == 400 and stats["betas"] == 1200
    assert stats["frames_lost"] == 0 and stats["invalid"] == 0
    assert "haptic_pc offers 3 fingers: accepted" in vr.stderr()
    logged = list(csv.DictReader(log.open()))
    assert len(logged) == 400
    for r, got in zip(rows, logged, strict=True):
        assert got["seq"] == str(r["seq"]) and got["fingers"] == "3"
        for i in range(3):
            assert got[f"beta_byte_{i + 1}"] == str(r["betas"][i])
            assert got[f"reply_byte_{i + 1}"] == str(r["codes"][i])


def test_a_wrong_count_is_refused_with_one_line_at_both_ends(socat_pair, spawn, vrkit):
    a, b = socat_pair
    vr = _vr(spawn, vrkit, a, "--fingers", "2")
    peer = spawn([sys.executable, *PEER, "--port", b, "--fingers", "3"], name="peer")
    assert peer.wait(30) == 4  # framed_peer: the peer refused the finger count
    said = peer.stderr()
    assert (
        "error: vr_pc shows 2 finger(s) and refuses the 3 this haptic_pc drives: start vr-pc "
        "with --fingers 3 (or with one --object, which follows the count), or haptic-pc with "
        "--fingers 2"
    ) in said
    assert vr.proc.poll() is None  # the display waits for a haptic_pc of the right count
    vr.signal(signal.SIGTERM)
    assert vr.wait(10) == ExitCode.OK
    err = vr.stderr()
    line = (
        "vr-pc: error: finger count refused: haptic_pc offers 3 fingers; this display shows 2: "
        "refused (start vr-pc with --fingers 3, or haptic-pc with --fingers 2)"
    )
    assert err.count(line) == 1, err
    assert json.loads(vr.lines[-1][len("STATS ") :])["betas"] == 0  # no frame ever answered


def test_a_one_finger_display_refuses_a_hand_and_a_hand_refuses_one_finger(
    socat_pair, spawn, vrkit
):
    a, b = socat_pair
    vr = _vr(spawn, vrkit, a)  # today's vr-pc: one finger
    peer = spawn([sys.executable, *PEER, "--port", b, "--fingers", "4"], name="peer")
    assert peer.wait(30) == 4
    assert "vr_pc shows 1 finger(s) and refuses the 4" in peer.stderr()
    vr.stop()
    vr = _vr(spawn, vrkit, a, "--fingers", "3", name="vr3")
    one = vrkit.Peer(b)  # a one-finger haptic_pc: HELLO, coding, no offer
    try:
        one.handshake()
        one.link.send(40)  # its first beta says there was no offer: refused, not answered
        assert protocol.StatusCode.FINGERS_REFUSED_3 in one.receive_all(0.5)
        one.link.send(41)
        assert one.receive_all(0.3) == b""
    finally:
        one.close()
    vr.signal(signal.SIGTERM)
    assert vr.wait(10) == ExitCode.OK
    assert "haptic_pc drives one finger (its hello carried no offer); this display shows 3" in (
        vr.stderr()
    )
    assert json.loads(vr.lines[-1][len("STATS ") :])["unanswered_refused"] == 2


def test_one_finger_stays_the_single_byte_exchange(socat_pair, spawn, vrkit):
    """``--fingers 1`` is today's display: one byte out, one byte back, no frame."""
    a, b = socat_pair
    vr = _vr(spawn, vrkit, a, "--fingers", "1", "--surface", "60", "--damping", "0")
    assert vr.lines[0].endswith(" fingers=1 surfaces_deg=60")
    peer = vrkit.Peer(b)
    try:
        peer.handshake()
        for beta, code in ((40, 20), (59, 1), (60, 51), (61, 151), (0, 50)):
            assert peer.exchange(beta) == code, beta
    finally:
        peer.close()
    vr.signal(signal.SIGTERM)
    assert vr.wait(10) == ExitCode.OK
    stats = json.loads(vr.lines[-1][len("STATS ") :])
    assert stats["betas"] == 5 and stats["report_frames"] == 0 and stats["fingers"] == 1


def test_one_object_follows_the_offered_count(socat_pair, spawn, vrkit, tmp_path):
    """``--object`` without ``--fingers``: a 4-finger haptic_pc is accepted, each finger's
    surface where that finger first touches the cylinder."""
    from vr_pc.grasp import parse_object, surface_angles_deg

    a, b = socat_pair
    replies = tmp_path / "replies.jsonl"
    vr = _vr(spawn, vrkit, a, "--object", "cylinder:30", "--damping", "0", "--log",
             str(tmp_path / "vr.csv"))  # fmt: skip
    assert " fingers=follow " in vr.lines[0]
    angles = surface_angles_deg(parse_object("cylinder:30"), 4)
    surfaces = [Surface(x, 7142, 0.0) for x in angles]
    peer = spawn(
        [sys.executable, *PEER, "--port", b, "--fingers", "4", "--frames", "200",
         "--replies", str(replies), "--timeout", "20"],
        name="peer",
    )  # fmt: skip
    assert peer.wait(60) == 0, peer.stderr()
    rows = [json.loads(line) for line in replies.read_text().splitlines()]
    assert len(rows) == 200
    for r in rows:
        assert r["codes"] == [_code(s, x) for s, x in zip(surfaces, r["betas"], strict=True)], r
    vr.signal(signal.SIGTERM)
    assert vr.wait(10) == ExitCode.OK
    assert "the hand now shows 4 finger(s), from its object" in vr.stderr()
    header = (tmp_path / "vr.csv").read_text().splitlines()[0].split(",")
    assert header[-1] == "announcement_byte_5"  # a following hand logs five groups
