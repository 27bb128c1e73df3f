"""The live mechanism view's frame (pure): the pose received, the codes sent, the link state."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import protocol
from vr_pc import mechanism_scene as ms
from vr_pc.mechanism_config import load_mechanism_scene
from vr_pc.mechanism_link import MechanismStatus
from vr_pc.mechanism_live import LIVE_LAYOUT_LINES, live_frame, view_box
from vr_pc.mechanism_responder import MechanismResponder

REPO = Path(__file__).resolve().parents[2]
IDLE = MechanismStatus(
    port="/dev/pts/9", handshaken=False, accepted=False, peer_stopped=False,
    peer_silent=False, lost=None, link_error=None, frames=0, invalid=0, exchange_hz=0.0,
    latency_median_s=None, coding="decaff-a", last=None,
)  # fmt: skip


def _cfg(name):
    return load_mechanism_scene(REPO / "scenes" / f"{name}.toml")


def test_before_any_frame_the_start_pose_and_the_wait_are_shown():
    cfg = _cfg("multidof_rrr_wall")
    frame = live_frame(cfg, IDLE)
    assert frame.tip_m == cfg.geometry.tip(cfg.q0)
    assert frame.zone is None and frame.stop_codes == ()
    lines = [t for t, _ in ms.hud_lines(frame, False)]
    assert lines[-2].startswith("link: waiting for haptic_pc on /dev/pts/9; scene multidof_rrr")
    assert "0 frames answered" in lines[-1] and "reply median -" in lines[-1]
    lo, hi = view_box(cfg)
    tip = frame.tip_m
    assert all(lo[i] + 0.04 < tip[i] < hi[i] - 0.04 for i in range(3))


def test_the_last_reply_sets_the_pose_the_codes_and_the_zone():
    cfg = _cfg("multidof_3p_box")
    q = (0.012, 0.004, 0.0)
    reply = MechanismResponder(cfg, "decaff-b").reply(protocol.encode_positions("3p", q), 0.0)
    st = dataclasses.replace(
        IDLE, handshaken=True, accepted=True, frames=7, exchange_hz=29.0, coding="decaff-b",
        latency_median_s=2e-4, last=reply,
    )  # fmt: skip
    frame = live_frame(cfg, st)
    assert frame.tip_m == (0.012, 0.004, 0.0)
    assert isinstance(frame.zone, ms.CubeZone) and frame.zone.half_m == (cfg.zone_m,) * 3
    assert ms.zone_hit(frame)
    lines = [t for t, _ in ms.hud_lines(frame, True)]
    assert lines[1] == "joints [A|B]: x 12.0 mm [occ|empty]   y 4.0 mm [empty|empty]   " \
        "z 0.0 mm [empty|empty]"  # fmt: skip
    assert lines[-2] == "link: exchanging; scene multidof_3p_box; coding DECAFF-B"
    assert lines[-1] == "29.0 exchanges/s; 7 frames answered; reply median 0.20 ms; 0 invalid bytes"
    layers = ms.build_mechanism_frame(frame, ms.ViewLayout(1000, 660, LIVE_LAYOUT_LINES))
    texts = [s.text for layer in layers for s in layer if isinstance(s, ms.Text)]
    assert lines[-1] in texts


def test_the_link_state_says_what_is_wrong():
    st = dataclasses.replace(IDLE, handshaken=True)
    assert st.state() == "handshake: waiting for the mechanism offer"
    assert dataclasses.replace(st, accepted=True, peer_silent=True).state() == "peer silent"
    assert dataclasses.replace(st, peer_stopped=True).state() == "haptic_pc stopped"
    assert dataclasses.replace(st, link_error="offers 3 fingers").state() == (
        "REFUSED: offers 3 fingers"
    )
    assert dataclasses.replace(st, lost="gone").state() == "LOST: gone"


def test_a_sphere_zone_and_a_force_code_read_as_such():
    cfg = _cfg("multidof_rrr_box")
    assert cfg.zone_kind == "sphere"
    inside = (0.7, -0.35, 0.25)  # some pose: whatever it is, the codes are described
    reply = MechanismResponder(cfg, "decaff-a").reply(protocol.encode_positions("rrr", inside), 0)
    frame = live_frame(cfg, dataclasses.replace(IDLE, coding="decaff-b", last=reply))
    assert isinstance(frame.zone, ms.SphereZone)
    assert len(frame.stop_codes) == 3
    for (a, b), cmd_a, cmd_b in zip(
        frame.stop_codes, reply.commands[::2], reply.commands[1::2], strict=True
    ):
        for text, cmd in ((a, cmd_a), (b, cmd_b)):
            assert text == (f"F{cmd.percent}%" if isinstance(cmd, protocol.Force)
                            else str(cmd.alpha_deg))  # fmt: skip
