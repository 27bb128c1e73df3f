"""A scripted mechanism display for haptic-pc --mechanism's tests: a real process on a
real serial port that answers every report frame with the scene's rigid surfaces.

It uses the pure :class:`protocol.DisplayConnection` (``mechanism=M``) for what the
bytes mean and computes each answer from the decoded joint positions, as a display
does (:mod:`kinematics.joint_precontact`, the joint codes):

* decaff-a: per stop ``PreContact(gap_code(distance))`` (exact per-joint distances);
  a stop whose distance is 0 while the tip is inside a shape: ``Force(100)`` (rigid);
* decaff-b: per stop the zone flag (the bounding cube of ``zone_mm``);
  ``Force(100)`` on an occupied stop while the tip is inside;
* traditional: the per-joint spring-damper (``K depth + B depth'`` on the display,
  depths from :func:`kinematics.joint_precontact.traditional_depths`), sent as
  ``Force(p)`` on the stop it pushes against (the other ``Force(0)``).

``--fingers N`` makes it a finger display (it refuses the mechanism),
``--mechanism X`` another mechanism's display; ``--stop-after K`` writes STOP in the
same write as the K-th reply frame. Prints ``READY`` once the port is open and one
JSON line at the end: frames answered, the last positions, what it saw.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import protocol
from haptic_pc.bilateral import TraditionalConfig, TraditionalJoint
from kinematics.joint_precontact import analog_precontact, traditional_depths, zone_flags
from protocol import (
    AnnouncementFrame,
    DisplayConnection,
    FingersOffered,
    Force,
    PeerStopped,
    PreContact,
    ReportFrame,
    Status,
    StatusCode,
)
from shared.link import open_link
from simulation.mechanisms.scene import load_multidof


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--port", required=True)
    p.add_argument("--scene", required=True)
    p.add_argument("--controller", choices=("decaff-a", "decaff-b", "traditional"))
    p.add_argument("--mechanism", help="the mechanism shown (default: the scene's)")
    p.add_argument("--fingers", type=int, help="show fingers instead (refuses a mechanism)")
    p.add_argument("--stop-after", type=int, default=0)
    p.add_argument("--timeout", type=float, default=30.0)
    args = p.parse_args(argv)
    scene = load_multidof(args.scene)
    ctl = args.controller or scene.loop.controller
    geom, shapes = scene.geometry, scene.shapes
    if args.fingers:
        conn = DisplayConnection(fingers=args.fingers)
    else:
        conn = DisplayConnection(mechanism=args.mechanism or scene.mechanism)
    mech = scene.mechanism
    codes = protocol.joint_codes(mech)
    n = len(codes)
    trad = TraditionalConfig(
        scene.loop.wall_stiffness_n_per_m,
        scene.loop.wall_damping_n_s_per_m,
        scene.loop.motor_force_max,
    )
    springs = [TraditionalJoint(trad) for _ in range(n)]
    link = open_link(args.port)
    print("READY", args.port, flush=True)
    frames, modes, offered, inside_frames = 0, [], None, 0
    last_q: list[float] = []
    last_t = None
    last_data = time.monotonic()
    stopped = False
    while True:
        data = link.receive(0.05)
        now = time.monotonic()
        if not data:
            if now - last_data > args.timeout:
                break
            continue
        last_data = now
        events = conn.receive_data(data, now)
        while conn.buffered:
            events += conn.receive_data(b"", now)
        out = bytearray(conn.data_to_send())
        for e in events:
            if isinstance(e, ReportFrame):
                q = protocol.decode_positions(mech, e.betas)
                last_q = list(q)
                tip = geom.tip(q)
                inside = min(s.signed_distance_m(tip) for s in shapes) <= 0.0
                inside_frames += inside
                dt = 1.0 / scene.loop.exchange_rate_hz if last_t is None else now - last_t
                last_t = now
                cmds: list = []
                if ctl == "decaff-a":
                    d = analog_precontact(geom, shapes, q)
                    for j in range(n):
                        for dist in (d.upper[j], d.lower[j]):
                            if inside and dist <= 0.0:
                                cmds.append(Force(100))
                            else:
                                cmds.append(PreContact(codes[j].gap_code(dist)))
                elif ctl == "decaff-b":
                    zone, kind = scene.loop.zone_m, scene.loop.zone_kind
                    zu, zl = zone_flags(geom, shapes, q, zone, kind=kind)
                    for j in range(n):
                        for flag in (zu[j], zl[j]):
                            if inside and flag:
                                cmds.append(Force(100))
                            else:
                                code = StatusCode.ZONE_OCCUPIED if flag else StatusCode.ZONE_EMPTY
                                cmds.append(Status(code))
                else:
                    du, dl, _ = traditional_depths(geom, shapes, q)
                    for j in range(n):
                        f = springs[j].step(du[j], dl[j], max(dt, 1e-3)).force
                        pct = min(100, round(100.0 * abs(f) / trad.force_max))
                        if f < 0.0:  # pushes toward lower q: against the upper stop
                            cmds += [Force(pct), Force(0)]
                        else:
                            cmds += [Force(0), Force(pct)]
                out += conn.send_frame(cmds, e.seq)
                frames += 1
                if args.stop_after and frames == args.stop_after:
                    out += bytes((int(StatusCode.STOP),))
                    stopped = True
            elif isinstance(e, AnnouncementFrame):
                modes.append(sorted({int(m.code) for m in e.messages}))
            elif isinstance(e, FingersOffered):
                offered = e.accepted
            elif isinstance(e, PeerStopped):
                stopped = True
        if out:
            link.send_bytes(bytes(out))
        if stopped:
            break
    st = conn.stats
    print(
        json.dumps(
            {
                "frames": frames,
                "accepted": offered,
                "mechanism": conn.mechanism,
                "last_q": [v if math.isfinite(v) else None for v in last_q],
                "inside_frames": inside_frames,
                "mode_frames": modes,
                "invalid": st.invalid,
                "frames_lost": st.frames_lost,
                "stopped": stopped,
            }
        ),
        flush=True,
    )
    link.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
