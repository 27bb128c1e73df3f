"""``vr-pc --mechanism M`` live: real processes on a socat pair, the haptic side a scripted peer.

``tests/vr_pc/vr_mechanism_peer.py`` plays haptic_pc with ``HapticConnection(mechanism=M)``:
it walks the tip into the scene's wall one report frame at a time and records every reply
frame it pairs. Each reply must be the pure responder's for the positions sent (DECAFF-A and
DECAFF-B are stateless), the gap on the stops facing the wall must shrink to it, and the
stops that resist must be rigid (Force 100) once the tip is inside. Refusals (a hand, a
one-finger haptic_pc, another mechanism) are logged in one line and never answered.
"""

from __future__ import annotations

import csv
import json
import math
import signal
import sys
import time
from pathlib import Path

import pytest

import protocol
from kinematics.rrr import RRRArm, geometric_ik
from shared.app import ExitCode
from vr_pc import cli
from vr_pc import mechanism_scene as ms
from vr_pc import shapes as sh
from vr_pc.mechanism_config import load_mechanism_scene
from vr_pc.mechanism_live import DEFAULT_SIZE, LIVE_LAYOUT_LINES, view_box
from vr_pc.mechanism_log import columns
from vr_pc.mechanism_responder import MechanismResponder

REPO = Path(__file__).resolve().parents[2]
PEER = str(Path(__file__).resolve().parent / "vr_mechanism_peer.py")
FORCE_0, RIGID = protocol.encode_command(protocol.Force(0)), 151
ZONES = {int(protocol.StatusCode.ZONE_EMPTY), int(protocol.StatusCode.ZONE_OCCUPIED)}


def _deg(v):
    return ",".join(f"{x:.4f}" for x in v)


def _rrr_end():
    q0 = tuple(math.radians(v) for v in (40.0, -20.0, 0.0))
    from kinematics.rrr import forward

    p = forward(RRRArm(), q0)
    q, ok = geometric_ik(RRRArm(), (p[0] + 0.03, p[1], p[2]), q0)
    assert ok
    return _deg(math.degrees(v) for v in q)


#: per mechanism: --from and --to (mm or deg) carrying the tip through its bundled wall
WALKS = {
    "prismatic": ("0", "30"),
    "revolute": ("0", "12"),
    "3p": ("0,0,0", "12,12,0"),
    "rrr": ("40,-20,0", None),
}


def _vr(spawn, vrkit, port, *flags, name="vr"):
    vr = spawn([*vrkit.VR, "--port", port, *flags], name=name)
    vr.wait_for_line("READY", timeout_s=30)
    return vr


def _peer(spawn, port, mech, start, end, *flags, name="peer", frames=30):
    return spawn(
        [sys.executable, PEER, "--port", port, "--mechanism", mech, "--from", start, "--to",
         end, "--frames", str(frames), "--timeout", "30", "--reply-timeout", "2", *flags],
        name=name,
    )  # fmt: skip


def _rows(path):
    return [json.loads(line) for line in Path(path).read_text().splitlines()]


pytestmark = pytest.mark.integration


@pytest.mark.parametrize("mech", list(WALKS))
def test_vr_pc_answers_a_tip_walking_into_the_wall_in_every_coding(
    mech, socat_pair, spawn, vrkit, tmp_path
):
    a, b = socat_pair
    log, stats = tmp_path / "vr.csv", tmp_path / "vr.json"
    vr = _vr(spawn, vrkit, a, "--mechanism", mech, "--no-window", "--log", str(log),
             "--stats-json", str(stats))  # fmt: skip
    ready = vr.lines[0]
    assert f" mechanism={mech} scene=multidof_{mech}_wall " in ready, ready
    cfg = load_mechanism_scene(REPO / "scenes" / f"multidof_{mech}_wall.toml")
    start, end = WALKS[mech]
    end = end or _rrr_end()
    sessions = {"decaff-a": [], "decaff-b": [], "either": []}
    total = 0
    for coding in sessions:
        rep = tmp_path / f"{coding}.jsonl"
        extra = ["--trickle"] if coding == "decaff-a" and mech == "prismatic" else []
        peer = _peer(spawn, b, mech, start, end, "--coding", coding, "--hold", "5",
                     "--replies", str(rep), *extra, name=f"peer-{coding}")  # fmt: skip
        assert peer.wait(60) == 0, peer.stderr()
        summary = json.loads(peer.lines[-1])
        assert summary["agreed"] == mech and summary["replies"] == summary["frames"] == 35
        assert summary["stale"] == summary["unpaired"] == summary["invalid"] == 0
        sessions[coding] = _rows(rep)
        total += 35
    n = 2 * len(protocol.joint_codes(mech))
    # DECAFF-A and B: exactly the pure responder's codes for the positions sent
    for coding in ("decaff-a", "decaff-b"):
        pure = MechanismResponder(cfg, coding)
        for r in sessions[coding]:
            want = pure.reply(protocol.encode_positions(mech, r["q"]), 0.0).codes
            assert r["codes"] == list(want), (coding, r)
    a_rows = sessions["decaff-a"]
    facing = [i for i, c in enumerate(a_rows[0]["codes"]) if c < 50]
    assert facing, a_rows[0]
    for i in facing:  # the gap toward the wall shrinks to it, then the stop is rigid
        gaps = [0 if r["codes"][i] == RIGID else r["codes"][i] for r in a_rows]
        assert all(y <= x + 1 for x, y in zip(gaps, gaps[1:], strict=False)), gaps
        assert gaps[0] > 10 and gaps[-1] == 0
    assert RIGID in a_rows[-1]["codes"]
    b_codes = {c for r in sessions["decaff-b"] for c in r["codes"]}
    assert b_codes <= ZONES | {RIGID} and int(protocol.StatusCode.ZONE_OCCUPIED) in b_codes
    assert RIGID in sessions["decaff-b"][-1]["codes"]
    # traditional (haptic_pc announces either coding): force codes only, 0 % while free
    t_rows = sessions["either"]
    assert all(51 <= c <= 151 for r in t_rows for c in r["codes"])
    assert t_rows[0]["codes"] == [FORCE_0] * n
    assert max(c for c in t_rows[-1]["codes"]) > FORCE_0
    vr.signal(signal.SIGTERM)
    assert vr.wait(10) == ExitCode.OK
    st = json.loads(stats.read_text())
    assert st["mechanism"] == mech and st["scene"] == f"multidof_{mech}_wall"
    assert st["report_frames"] == st["replies"] == st["reply_frames_sent"] == total
    assert st["betas"] == total * n and st["invalid"] == 0 and st["unanswered_refused"] == 0
    assert st["nonfinite"] == 0 and st["coding"] == "traditional"
    err = vr.stderr()
    assert err.count(f"haptic_pc offers the {mech} mechanism: accepted") == 3
    assert "coding traditional, as haptic_pc's controller needs" in err
    rows = list(csv.DictReader(log.open()))
    assert len(rows) == total and tuple(rows[0]) == columns(mech)
    sent = [r for s in sessions.values() for r in s]
    names = [j.name for j in protocol.joint_codes(mech)]
    for got, r in zip(rows, sent, strict=True):
        assert [float(got[f"q_{nm}"]) for nm in names] == pytest.approx(r["q"], abs=2e-4)
        codes = [int(got[f"code_{nm}_{side}"]) for nm in names for side in ("upper", "lower")]
        assert codes == r["codes"]
    assert [r["coding"] for r in rows[:35]] == ["decaff-a"] * 35
    inside = [float(r["distance_m"]) < 0 for r in rows[:35]]
    assert inside[-1] and not inside[0]


def test_refusals_are_one_line_each_and_never_answered(socat_pair, spawn, vrkit, tmp_path):
    a, b = socat_pair
    stats = tmp_path / "vr.json"
    vr = _vr(spawn, vrkit, a, "--mechanism", "prismatic", "--no-window",
             "--stats-json", str(stats))  # fmt: skip
    # a hand
    hand = spawn([sys.executable, "-m", "shared.framed_peer", "--port", b, "--role", "haptic",
                  "--fingers", "3", "--frames", "5", "--timeout", "10"], name="hand")  # fmt: skip
    assert hand.wait(30) != 0
    assert "refuses the 3 fingers" in hand.lines[-1]
    # another mechanism
    other = _peer(spawn, b, "rrr", "40,-20,0", "40,-10,0", name="rrr")
    assert other.wait(30) == 3
    assert "start vr-pc with --mechanism rrr" in json.loads(other.lines[-1])["refused"]
    # a one-finger haptic_pc: its betas get nothing back but the refusal
    peer = vrkit.Peer(b)
    try:
        peer.handshake()
        for beta in (30, 40, 50, 60):
            peer.link.send(beta)
        back = peer.receive_all(0.6)
        assert all(not isinstance(protocol.decode_command(x), protocol.PreContact | protocol.Force)
                   for x in back), list(back)  # fmt: skip
        peer.link.send(int(protocol.StatusCode.STOP))
    finally:
        peer.close()
    # the right mechanism after all that: answered
    good = _peer(spawn, b, "prismatic", "0", "30", "--frames", "10", name="good", frames=10)
    assert good.wait(30) == 0, good.stderr()
    assert json.loads(good.lines[-1])["replies"] == 10
    vr.signal(signal.SIGTERM)
    assert vr.wait(10) == ExitCode.OK
    err = vr.stderr()
    lines = [ln for ln in err.splitlines() if "error:" in ln]
    assert any("haptic_pc offers 3 fingers; this display shows the prismatic mechanism: refused"
               in ln for ln in lines), err  # fmt: skip
    assert any("haptic_pc offers the rrr mechanism; this display shows the prismatic mechanism"
               in ln for ln in lines), err  # fmt: skip
    assert any("haptic_pc drives one finger" in ln for ln in lines), err
    st = json.loads(stats.read_text())
    assert st["report_frames"] == 10 and st["unanswered_refused"] >= 4


# -- the command line (in-process: nothing opens before the flags are checked) -------------


def test_help_names_the_mechanism_mode(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "--mechanism {prismatic,revolute,3p,rrr}" in out
    assert "multidof_M_wall" in out and "1000x660" in out


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--mechanism", "rrr", "--fingers", "3"], "--fingers 3 does not go with --mechanism"),
        (["--mechanism", "rrr", "--surface", "40"], "--surface is the finger's"),
        (["--mechanism", "3p", "--surfaces", "40,50"], "--surfaces is the finger's"),
        (["--mechanism", "3p", "--object", "cylinder:30"], "--object is the finger's"),
        (["--mechanism", "3p", "--menu"], "--menu is the finger's"),
        (["--scene", "multidof_3p_box", "--fingers", "2"], "--fingers 2 does not go with --scene"),
        (["--mechanism", "rrr", "--scene", "multidof_3p_box"], "is for the 3p mechanism"),
        (["--mechanism", "rrr", "--scene", "factorial_Khi_Bhi_S29"], "not a multi-DOF scene"),
        (["--mechanism", "rrr", "--scene", "/nonexistent.toml"], "no such file"),
        (["--mechanism", "scara"], "invalid choice: 'scara'"),
        (["--mechanism", "rrr", "--stiffness", "nan"], "--stiffness"),
    ],
)
def test_bad_mechanism_flags_are_one_line_exit_2(capsys, argv, says):
    assert cli.main(["--port", "/nonexistent/tty", "--no-window", *argv]) == ExitCode.CONFIG
    err = capsys.readouterr().err.strip()
    assert says in err and len(err.splitlines()) == 1, err


def test_a_bad_scene_file_names_the_file_and_key(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[scene]\nname = "b"\nmechanism = "rrr"\n[start]\nq_deg = [1, 2]\n')
    assert cli.main(["--port", "/nonexistent/tty", "--no-window", "--scene", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith(f"{bad}: start.q_deg = [1, 2]: expected a list of 3 numbers"), err


# -- the live view, pixels -------------------------------------------------------------------


@pytest.mark.gl
def test_the_live_view_shows_the_pose_received_and_the_zone_hit(
    socat_pair, spawn, vrkit, tmp_path
):
    a, b = socat_pair
    shot = tmp_path / "live.png"
    vr = _vr(spawn, vrkit, a, "--scene", "multidof_3p_box", "--headless", "--screenshot",
             str(shot), "--screenshot-every", "0.2")  # fmt: skip
    assert " window=headless" in vr.lines[0] and " coding=decaff-b" in vr.lines[0]
    peer = _peer(spawn, b, "3p", "0,0,0", "10,4,0", "--coding", "decaff-b", frames=10)
    assert peer.wait(30) == 0, peer.stderr()
    saved = vr.stderr().count("screenshot saved")
    deadline = time.monotonic() + 20
    while vr.stderr().count("screenshot saved") < saved + 2:  # two frames after the last pose
        assert time.monotonic() < deadline, vr.stderr()
        time.sleep(0.05)
    png = vrkit.read_png(shot)
    assert (png.width, png.height) == DEFAULT_SIZE
    cfg = load_mechanism_scene(REPO / "scenes" / "multidof_3p_box.toml")
    layout = ms.ViewLayout(*DEFAULT_SIZE, hud_lines=LIVE_LAYOUT_LINES)
    lo, hi = view_box(cfg)
    tip = (0.010, 0.004, 0.0)  # the last pose received: 10 mm short of the box at x = 15 mm
    for view in ms.projections(lo, hi, layout):
        x, y = view.to_px(tip)
        assert vrkit.close_to(png.rgb(x, y), sh.TIP_FREE), (view.name, png.rgb(x, y))
        # the cube's left edge (x - 10 mm), in the hit colour: the box is inside the zone
        ex, ey = view.uv_to_px(tip[0] - cfg.zone_m, view.uv(tip)[1])
        assert any(vrkit.close_to(png.rgb(ex + dx, ey), ms.ZONE_HIT, tol=12)
                   for dx in (-1, 0, 1)), (view.name, png.rgb(ex, ey))  # fmt: skip
        # the box's fill beyond its face at x = 15 mm
        fx, fy = view.uv_to_px(0.027, view.uv(tip)[1])
        assert vrkit.close_to(png.rgb(fx, fy), sh.RIGID), (view.name, png.rgb(fx, fy))
    hx, hy, hw, hh = layout.hud_rect
    assert hh > ms.ViewLayout().hud_rect[3]  # room for the link lines
    inked = sum(
        vrkit.close_to(png.rgb(x, y), sh.TEXT, tol=40)
        for x in range(int(hx), int(hx + hw), 2) for y in range(int(hy), int(hy + hh), 2)
    )  # fmt: skip
    assert inked > 200
    vrkit.keep_screenshot(shot, "vr_pc_mechanism_live_3p_box.png")
    vr.signal(signal.SIGTERM)
    assert vr.wait(10) == ExitCode.OK
