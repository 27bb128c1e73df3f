"""``vr-pc``: the display machine's program.

Opens the serial port, answers every finger angle haptic_pc sends with a
pre-contact distance or a contact force (on its own thread), and shows the
virtual finger and surface in a pyglet window (or headless, or no window).

Output: logs go to stderr; stdout carries the line ``READY vr_pc port=...
pid=... surface_deg=... stiffness_n_per_m=... damping_n_s_per_m=...
coding=... window=...``, printed once the port is open and the responder is
answering, so scripts and tests wait for it (never a sleep), and at the end
one ``STATS {json}`` line (also written to ``--stats-json FILE``). The menu,
when asked for, talks on stderr too.

Everything else a program needs (the exit-code table, ``--version``,
logging, run length, stats, real-time priority, signals, the garbage
collector) is the shell both programs share, :mod:`shared.app`.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import logging
import os
import sys
import threading
import time
from collections.abc import Sequence

import protocol
from shared import app
from shared.endpoint import Endpoint
from shared.link import DEFAULT_BAUD, LinkLost, PortUnavailable, open_link
from shared.ranges import FlagRanges, OneLineParser, Range
from shared.scene_files import resolve_scene
from shared.spec import DEVICE

from . import live_controls
from .contact_model import (
    CODINGS,
    DAMPING_MAX_N_S_PER_M,
    F_MAX_MAX_N,
    FINGERTIP_LENGTH_MAX_M,
    FINGERTIP_LENGTH_MIN_M,
    STIFFNESS_MAX_N_PER_M,
    SURFACE_MAX_DEG,
    SURFACE_MIN_DEG,
    ContactModel,
    ContactParams,
    ContactState,
    Surface,
)
from .display_state import LinkStatus, Trace, TraceBucket
from .exchange_log import ExchangeLog, ExchangeLogError
from .grasp import DEFAULT_CENTRE_MM, HAND, finger_frame_circle, parse_object
from .hand_flags import HandPlan, resolve_hand
from .hand_model import HandModel
from .hand_scene import HandFinger, HandFrame, HandLayout, build_hand_frame
from .mechanism_config import (
    MECHANISMS,
    MechanismConfig,
    MechanismSceneError,
    default_scene_name,
    is_mechanism_scene,
    load_mechanism_scene,
    read_table,
)
from .menu import (
    MenuAborted,
    SceneFileError,
    Settings,
    ask_hand,
    load_scene_file,
    run_menu,
    summary,
)
from .responder import Responder
from .scene import Frame, Layout, build_frame

__all__ = ["FLAG_RANGES", "build_parser", "main", "resolve_settings"]

log = logging.getLogger("vr_pc")

#: The Python interpreter's thread switch interval while vr-pc runs, s. The
#: default (5 ms) lets the rendering thread keep the interpreter for up to
#: 5 ms while a byte waits; 0.2 ms bounds that wait well below the 2 ms p99 goal.
SWITCH_INTERVAL_S = 2e-4
#: SCHED_FIFO priority of the responder thread unless --realtime says otherwise.
DEFAULT_RT_PRIORITY = 20


#: Every numeric flag's range: stated in ``--help`` and checked before
#: anything opens (nan, inf or a value outside it exits 2 naming the flag).
#: The surface and contact limits are the contact model's own.
FLAG_RANGES = FlagRanges({
    "--baud": Range(50, 4_000_000, "baud", whole=True),
    "--handshake-timeout": Range(0, 86_400, "s", lo_open=True),
    "--realtime": app.REALTIME_RANGE,
    "--surface": Range(SURFACE_MIN_DEG, SURFACE_MAX_DEG, "deg"),
    "--stiffness": Range(0, STIFFNESS_MAX_N_PER_M, "N/m"),
    "--damping": Range(0, DAMPING_MAX_N_S_PER_M, "N·s/m"),
    "--f-max": Range(0, F_MAX_MAX_N, "N", lo_open=True),
    "--fingertip-length": Range(FINGERTIP_LENGTH_MIN_M, FINGERTIP_LENGTH_MAX_M, "m"),
    "--alpha-max": Range(1, protocol.ALPHA_MAX_DEG, "deg", whole=True),
    "--zone-depth": Range(0, SURFACE_MAX_DEG, "deg"),
    "--screenshot-every": Range(0, 86_400, "s", lo_open=True),
    "--fps": Range(0, 1000, "frames/s", lo_open=True),
    "--seconds": app.SECONDS_RANGE,
})
#: Window size limits, pixels.
SIZE_MIN = (320, 240)
#: The finger's and the hand's window without --size, pixels.
DEFAULT_SIZE = (900, 600)
SIZE_MAX = (8192, 8192)


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxHEIGHT, e.g. 900x600") from None
    (w0, h0), (w1, h1) = SIZE_MIN, SIZE_MAX
    if not (w0 <= w <= w1 and h0 <= h <= h1):
        raise argparse.ArgumentTypeError(
            f"{text!r} is out of range; expected {w0}x{h0} to {w1}x{h1} pixels "
            f"(width {w0}..{w1}, height {h0}..{h1})"
        )
    return w, h


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="vr-pc",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=(
            "DECAFF display machine: shows a virtual finger following the bend angle\n"
            "haptic_pc sends (one byte per exchange, 0..180 deg) and a virtual surface,\n"
            "and answers each angle at once with the pre-contact distance alpha\n"
            "(0..50 deg) or the contact force F = K x + B x' (51..151 = 0..100 % of F_max)."
        ),
        epilog=(
            "surface values: defaults < --scene file < flags < --menu (the menu starts\n"
            "from the values the others set).\n\n"
            "output: logs and the menu on stderr; on stdout one line\n"
            "  READY vr_pc port=PORT pid=PID surface_deg=S stiffness_n_per_m=K "
            "damping_n_s_per_m=B coding=C window=MODE\n"
            "once the port is open and replies are being sent, and one STATS {json} line\n"
            "at the end (reply latency, frames).\n\n"
            "keys in the window: Up/Down surface ±1 deg (Shift ±10), K/Shift+K and\n"
            "B/Shift+B stiffness and damping ×/÷ 10^0.25, Z damping 0, C coding,\n"
            "S screenshot, Esc or Q quit.\n\n"
            "examples:\n"
            "  vr-pc --port /dev/ttyUSB0 --surface 60 --stiffness 7142 --damping 650\n"
            "  vr-pc --port /dev/pts/5 --menu\n"
            "  vr-pc --port /dev/pts/5 --headless --screenshot out/vr.png --screenshot-every 2\n"
            "  xvfb-run -a -s '-screen 0 1024x768x24' vr-pc --port /dev/pts/5\n"
            "  vr-pc --port /dev/pts/5 --mechanism rrr --scene multidof_rrr_box --headless \\\n"
            "      --screenshot out/rrr.png --screenshot-every 1 --log rrr.csv\n\n"
            "every numeric flag states its range; nan, inf or a value outside it exits 2\n"
            "with one line naming the flag (a bad scene file names the file and key).\n\n"
            f"{app.exit_code_help()}"
        ),
    )
    g = p.add_argument_group("link")
    g.add_argument(
        "--port",
        required=True,
        metavar="URL",
        help="serial port: a device path (/dev/ttyUSB0, /dev/pts/5) or a pyserial URL "
        "(socket://host:port, spy:///dev/pts/5?file=log, loop://)",
    )
    FLAG_RANGES.add(
        g, "--baud", "BAUD", "baud rate, 8N1", default=DEFAULT_BAUD, says=f"{DEFAULT_BAUD}"
    )
    g.add_argument(
        "--pace",
        action="store_true",
        help="spend the real wire time per byte written (ptys ignore the baud rate)",
    )
    FLAG_RANGES.add(
        g,
        "--handshake-timeout",
        "S",
        "give up (exit 6) if no HELLO arrives within S seconds",
        says="none: wait forever",
    )
    g.add_argument(
        "--log",
        metavar="FILE",
        help="write one CSV row per answered report (arrival time, beta, penetration, "
        "velocity, K x, B x', force, the reply byte) to FILE, flushed a few times a second; "
        "FILE must not exist",
    )

    g = p.add_argument_group("surface and contact model")
    FLAG_RANGES.add(g, "--surface", "DEG", "surface position", says="60")
    FLAG_RANGES.add(g, "--stiffness", "K", "stiffness K", says="7142")
    FLAG_RANGES.add(g, "--damping", "B", "damping B", says="650")
    g.add_argument(
        "--coding",
        choices=CODINGS,
        help="pre-contact coding: decaff-a sends alpha, decaff-b sends zone empty/occupied",
    )
    FLAG_RANGES.add(g, "--f-max", "N", "F_max (100 %%)", says=f"{DEVICE.f_max_n:g}")
    FLAG_RANGES.add(
        g, "--fingertip-length", "M", "knuckle-to-fingertip r",
        says=f"{DEVICE.fingertip_radius_m:g}",
    )  # fmt: skip
    FLAG_RANGES.add(g, "--alpha-max", "DEG", "largest alpha sent", says=f"{DEVICE.alpha_max_deg}")
    FLAG_RANGES.add(
        g, "--zone-depth", "DEG", "DECAFF-B zone depth", says=f"{DEVICE.alpha_star_b_deg:g}"
    )
    g.add_argument(
        "--zone",
        choices=("speed", "fixed"),
        help="DECAFF-B zone rule: speed (default) or fixed; haptic-pc must use the same --zone",
    )
    g.add_argument(
        "--scene",
        metavar="FILE",
        help="TOML scene file ([surface], [contact]), or a bundled scene's name "
        "(e.g. factorial_Khi_Bhi_S29); a multi-DOF scene (scenes/multidof_*.toml, its "
        "[scene] names a mechanism) runs the mechanism display",
    )
    g.add_argument("--menu", action="store_true", help="ask for the values in a text menu first")

    g = p.add_argument_group(
        "hand (several fingers; without these flags: one finger, as always)",
        "haptic_pc offers its finger count in the handshake; vr-pc accepts it when it\n"
        "shows that many fingers (or one --object, which fits any count) and refuses\n"
        "otherwise, saying which flag to change, at both ends",
    )
    g.add_argument(
        "--fingers",
        type=int,
        metavar="N",
        help=f"show N fingers, 1..{protocol.MAX_FINGERS} (each at --surface unless "
        "--surfaces or --object)",
    )
    g.add_argument(
        "--surfaces",
        metavar="A1,A2,...",
        help="each finger's surface position, deg 0..180, finger 1 first (one per finger); "
        "A:K or A:K:B also gives that finger its own stiffness and damping",
    )
    g.add_argument(
        "--object",
        metavar="SHAPE:R_MM[@X,Y]",
        help="one object for the hand: cylinder or sphere, radius R mm, centre X,Y mm in "
        f"the finger plane (default {DEFAULT_CENTRE_MM[0]:g},{DEFAULT_CENTRE_MM[1]:g}); each "
        "finger's surface is where it first touches it; without --fingers the hand follows "
        "haptic_pc's count",
    )

    g = p.add_argument_group(
        "mechanism (a multi-DOF device in place of the finger)",
        "haptic_pc offers its mechanism in the handshake (haptic-pc --mechanism M); vr-pc\n"
        "accepts the one it shows and answers each report frame of joint positions with a\n"
        "reply frame: per joint its upper and lower stop's gap, zone or force code",
    )
    g.add_argument(
        "--mechanism",
        choices=MECHANISMS,
        help="show the mechanism among the 3-D surfaces of --scene (default: the bundled "
        "scene multidof_M_wall); --stiffness and --damping override the scene's "
        "traditional surface; the finger's surface flags do not apply",
    )

    g = p.add_argument_group("display")
    mode = g.add_mutually_exclusive_group()
    mode.add_argument(
        "--headless", action="store_true", help="render offscreen with EGL (no X server needed)"
    )
    mode.add_argument(
        "--no-window", action="store_true", help="no rendering at all: serial responder only"
    )
    g.add_argument("--screenshot", metavar="PATH", help="save a PNG frame to PATH (see -every)")
    g.add_argument(
        "--out",
        metavar="DIR",
        help="folder for the S key's screenshots, each a new timestamped "
        "vr_pc-YYYYmmdd-HHMMSS-mmm.png (default: the --screenshot's folder, else the "
        "current folder)",
    )
    FLAG_RANGES.add(
        g,
        "--screenshot-every",
        "S",
        "rewrite the screenshot every S seconds",
        says="once, at the first frame that shows a received finger angle",
    )
    FLAG_RANGES.add(g, "--fps", "FPS", "frame rate", default=60.0)
    g.add_argument(
        "--size",
        type=_size,
        metavar="WxH",
        help=f"window size (default 900x600, with --mechanism 1000x660; "
        f"{SIZE_MIN[0]}x{SIZE_MIN[1]} to "
        f"{SIZE_MAX[0]}x{SIZE_MAX[1]} pixels)",
    )

    app.add_shell_arguments(
        p,
        seconds_default=0.0,
        realtime_default=DEFAULT_RT_PRIORITY,
        realtime_what="the serial responder thread",
    )
    return p


def resolve_settings(args: argparse.Namespace) -> Settings:
    """Defaults, then the scene file, then flags. Raises ValueError / SceneFileError."""
    settings = Settings()
    if args.scene:
        settings = load_scene_file(resolve_scene(args.scene), settings)
    s, p = settings.surface, settings.params
    surface = Surface(
        s.position_deg if args.surface is None else args.surface,
        s.stiffness_n_per_m if args.stiffness is None else args.stiffness,
        s.damping_n_s_per_m if args.damping is None else args.damping,
    )
    params = ContactParams(
        f_max_n=p.f_max_n if args.f_max is None else args.f_max,
        fingertip_length_m=p.fingertip_length_m
        if args.fingertip_length is None
        else args.fingertip_length,
        alpha_max_deg=p.alpha_max_deg if args.alpha_max is None else args.alpha_max,
        zone_depth_deg=p.zone_depth_deg if args.zone_depth is None else args.zone_depth,
        coding=p.coding if args.coding is None else args.coding,
        zone_rule=p.zone_rule if args.zone is None else args.zone,
    )
    return Settings(surface, params)


def resolve_hand_plan(
    args: argparse.Namespace, settings: Settings, answer: str | None = None
) -> HandPlan | None:
    """The hand the flags ask for, or None (one finger). Raises ValueError (one line).

    ``answer``: the menu's answer instead of ``--surfaces`` / ``--object`` (an
    object when it starts with a letter, else per-finger surfaces).
    """
    surfaces, obj_text, surface_flag = args.surfaces, args.object, args.surface is not None
    if answer is not None:
        is_object = answer[:1].isalpha()
        surfaces, obj_text = (None, answer) if is_object else (answer, None)
        surface_flag = False
    obj = None if obj_text is None else parse_object(obj_text)
    return resolve_hand(
        fingers=args.fingers,
        surfaces=surfaces,
        surface_flag_given=surface_flag,
        base=settings.surface,
        grasp=obj,
    )


def _ready(port: str, settings: Settings, window: str, plan: HandPlan | None = None) -> str:
    s, p = settings.surface, settings.params
    hand = {}
    if plan is not None:
        hand = {
            "fingers": "follow" if plan.fingers is None else plan.fingers,
            "surfaces_deg": ",".join(f"{x.position_deg:g}" for x in plan.surfaces),
        }
    return app.ready_line(
        "vr_pc",
        port,
        surface_deg=float(s.position_deg),
        stiffness_n_per_m=float(s.stiffness_n_per_m),
        damping_n_s_per_m=float(s.damping_n_s_per_m),
        coding=p.coding,
        window=window,
        **hand,
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run vr-pc with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    return app.run_program(build_parser(), argv, "vr_pc", _start)


#: Flags of the finger's surface and contact model, which a mechanism display refuses.
FINGER_ONLY_FLAGS = (
    ("surface", "--surface"),
    ("surfaces", "--surfaces"),
    ("object", "--object"),
    ("menu", "--menu"),
    ("f_max", "--f-max"),
    ("fingertip_length", "--fingertip-length"),
    ("alpha_max", "--alpha-max"),
    ("zone_depth", "--zone-depth"),
    ("zone", "--zone"),
)


def resolve_mechanism(args: argparse.Namespace) -> MechanismConfig | None:
    """The mechanism scene the flags ask for, or None (the finger or the hand).

    ``--mechanism M`` (its scene: ``--scene``, else ``multidof_M_wall``), or a
    ``--scene`` that is a multi-DOF scene. Raises ValueError (one line) for a
    finger flag given with a mechanism, a scene of another mechanism, or a bad scene.
    """
    scene = None if args.scene is None else resolve_scene(args.scene)
    multidof = scene is not None and is_mechanism_scene(scene)
    if args.mechanism is None and not multidof:
        return None
    mech_flag = "--mechanism" if args.mechanism is not None else f"--scene {args.scene}"
    if args.fingers is not None and args.fingers != 1:
        raise ValueError(f"--fingers {args.fingers} does not go with {mech_flag}: a mechanism "
                         "display shows one device (drop --fingers)")  # fmt: skip
    for dest, flag in FINGER_ONLY_FLAGS:
        value = getattr(args, dest)
        if value is not None and value is not False:
            raise ValueError(f"{flag} is the finger's and does not go with {mech_flag} "
                             "(the mechanism's surfaces come from its scene)")  # fmt: skip
    if scene is None:
        scene = resolve_scene(default_scene_name(args.mechanism))
    elif not multidof:
        if not os.path.isfile(scene):
            raise ValueError(f"--scene {args.scene}: no such file (nor a bundled scene)")
        read_table(scene)  # a file that is no TOML says so
        raise ValueError(
            f"--scene {args.scene}: not a multi-DOF scene (its [scene] names no "
            f"mechanism), so it cannot go with --mechanism {args.mechanism}"
        )
    config = load_mechanism_scene(scene)
    if args.mechanism is not None and config.mechanism != args.mechanism:
        raise ValueError(
            f"--mechanism {args.mechanism} but the scene {scene} is for the "
            f"{config.mechanism} mechanism (drop one, or make them agree)"
        )
    over = {}
    if args.stiffness is not None:
        over["stiffness_n_per_m"] = args.stiffness
    if args.damping is not None:
        over["damping_n_s_per_m"] = args.damping
    return dataclasses.replace(config, **over) if over else config


def _start(args: argparse.Namespace, _log: logging.Logger, signals: app.StopSignals) -> int:
    """Settings (defaults, scene, flags, menu), then the run."""
    loopback = app.loopback_port_refusal(args.port, "vr_pc")
    if loopback:
        log.error("%s", loopback)
        return app.ExitCode.HANDSHAKE
    if args.no_window and args.screenshot:
        log.error("--screenshot needs a window (drop --no-window)")
        return app.ExitCode.CONFIG
    if args.screenshot_every and not args.screenshot:
        log.error("--screenshot-every needs --screenshot PATH")
        return app.ExitCode.CONFIG
    try:
        mechanism = resolve_mechanism(args)
    except (ValueError, MechanismSceneError) as exc:
        log.error("%s", exc)
        return app.ExitCode.CONFIG
    if mechanism is not None:
        from .mechanism_live import DEFAULT_SIZE as MECHANISM_SIZE
        from .mechanism_live import describe, run_mechanism

        args.size = args.size or MECHANISM_SIZE

        for line in describe(mechanism):
            log.info("%s", line)
        return run_mechanism(args, mechanism, signals)
    args.size = args.size or DEFAULT_SIZE
    try:
        settings = resolve_settings(args)
        plan = resolve_hand_plan(args, settings)
    except (ValueError, SceneFileError) as exc:
        log.error("%s", exc)
        return app.ExitCode.CONFIG
    if args.menu:
        try:
            settings = run_menu(settings)
            plan = resolve_hand_plan(args, settings)  # the menu's K, B and surface
            if plan is not None:  # a hand was asked for: its surfaces or object too
                default = args.object or args.surfaces or ",".join(
                    f"{x.position_deg:g}" for x in plan.surfaces
                )
                plan = ask_hand(default, lambda text: resolve_hand_plan(args, settings, text))
        except MenuAborted as exc:
            log.error("menu aborted: %s", exc)
            return app.ExitCode.CONFIG
    log.info("%s", summary(settings))
    if plan is not None:
        log.info("%s", plan.describe())
    return _run(args, settings, signals, plan)


def _run(
    args: argparse.Namespace,
    settings: Settings,
    signals: app.StopSignals,
    plan: HandPlan | None = None,
) -> int:
    from .view import DisplayUnavailable, ScreenshotSchedule, Window, frame_loop

    current = [settings]
    old_switch = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    window = None
    link = None
    responder = None
    if plan is None:
        hand = HandModel.of(ContactModel(settings.surface, settings.params))
    else:
        follow = None
        if plan.surfaces_for is not None:
            object_angles = plan.surfaces_for

            def follow(n: int) -> list[Surface]:
                # the object's angles, with the K and B the window's keys set by now
                cur = current[0].surface
                return [
                    Surface(s.position_deg, cur.stiffness_n_per_m, cur.damping_n_s_per_m)
                    for s in object_angles(n)
                ]

        hand = HandModel(plan.surfaces, settings.params, surfaces_for=follow)
    shown = 1 if plan is None else plan.fingers  # None: follow haptic_pc's offer
    #: N fingers side by side (a hand of one finger keeps today's view)
    hand_view = plan is not None and shown != 1
    finger_traces = [Trace() for _ in range(protocol.MAX_FINGERS)] if hand_view else []
    trace = Trace()
    exchange_log = None
    stop = threading.Event()
    notice: list = ["", 0.0]  # text, until (perf_counter)
    schedule = None
    run_info = {"frames": 0, "seconds": 0.0, "window": "none"}

    def on_signal(name: str) -> None:
        log.info("%s: stopping", name)
        stop.set()

    try:
        # from the start, so a SIGTERM right after READY is a clean stop too
        signals.on_stop(on_signal)
        if not args.no_window:
            shot_dir = args.out or os.path.dirname(os.path.abspath(args.screenshot or "x"))
            schedule = ScreenshotSchedule(
                args.screenshot or "",
                every_s=args.screenshot_every,
                auto=bool(args.screenshot),
                shot_dir=shot_dir,
            )

            def on_key(name: str, shift: bool) -> None:
                if name == "s":
                    schedule.request()
                    return
                new, text = live_controls.apply_key(name, shift, current[0])
                locked = responder.coding_locked_to if responder is not None else None
                if text and locked is not None and new.params.coding != locked:
                    # haptic_pc's controller announced the coding it needs: keep it
                    if new.params.coding != current[0].params.coding:  # the C key
                        text = f"coding stays {locked.upper()}: haptic_pc's controller needs it"
                        log.warning("%s", text)
                    new = dataclasses.replace(
                        new, params=dataclasses.replace(new.params, coding=locked)
                    )
                if text:
                    _apply_to_hand(hand, current[0], new)
                    current[0] = new
                    notice[0], notice[1] = text, time.perf_counter() + 3.0
                    log.info("%s", text)

            try:
                window = Window(*args.size, headless=args.headless, on_key=on_key)
            except DisplayUnavailable as exc:
                log.error("%s", exc)
                return app.ExitCode.DEVICE
            # one warm-up frame: shaders, glyph atlas and layout caches get built now
            if hand_view:
                window.draw(
                    _hand_shapes(plan, hand, LinkStatus(port=args.port), None, (), 0.0, "",
                                 args.size)
                )  # fmt: skip
            else:
                warm = Frame(hand.models[0].surface, hand.params, None, LinkStatus(port=args.port))
                window.draw(build_frame(warm, Layout(*args.size)))
            window.flip()
        if args.log:
            try:
                groups = None if shown == 1 else plan.log_groups if plan is not None else None
                exchange_log = ExchangeLog(args.log, t0_s=time.perf_counter(), hand=groups)
            except ExchangeLogError as exc:
                log.error("%s", exc)
                return app.ExitCode.CONFIG
        app.freeze_garbage()
        try:
            link = open_link(args.port, args.baud, pace=args.pace)
        except PortUnavailable as exc:
            log.error("%s", exc)
            return app.ExitCode.PORT
        # the coding follows haptic_pc's announcement unless the user fixed it
        endpoint = Endpoint(
            link,
            protocol.DisplayConnection(
                coding=hand.params.coding, follow_coding=args.coding is None, fingers=shown
            ),
        )
        responder = Responder(
            endpoint,
            hand,
            trace=trace,
            realtime_priority=args.realtime,
            exchange_log=exchange_log,
            finger_traces=finger_traces,
        ).start()
        log.info("responder scheduling: %s", responder.scheduling)
        mode = "none" if window is None else "headless" if args.headless else "display"
        run_info["window"] = mode
        print(_ready(args.port, settings, mode, plan), flush=True)
        log.info("answering on %s; waiting for HELLO from haptic_pc", args.port)

        run = app.DisplayRun(
            stop,
            responder.finished,
            endpoint,
            app.run_seconds(args),
            args.handshake_timeout,
            # haptic_pc's STOP ends the run cleanly (as it ends haptic-pc's); a refused
            # session's does not: the display waits for a haptic_pc of its count
            peer_stopped=lambda: responder.peer_stopped and not responder.refused,
        )
        should_stop = run.should_stop

        if window is None:
            while not should_stop():
                # not stop.wait(): the signal handler sets ``stop``, and an Event's set()
                # inside a handler deadlocks if it lands while this thread holds the
                # Event's lock (inside its wait)
                time.sleep(0.05)
                if exchange_log is not None:
                    exchange_log.flush()
        else:
            # What changes every exchange is sampled for the frame at lower
            # rates: laying out text and rebuilding the trace are most of a
            # frame's CPU, and that CPU is taken from the responder, socat and
            # haptic_pc. The finger and the bars still move at the full rate.
            slow = [responder.status(), -1.0]  # link readout, 4 Hz
            numbers = [None, -1.0]  # contact readout text, 15 Hz
            lines = [(), -1.0]  # trace, 30 Hz

            def make_shapes(now: float):
                st = slow[0]
                changed = (
                    st.handshaken != (endpoint.stats.hellos_received > 0)
                    or st.lost != responder.lost
                    or st.peer_stopped != responder.peer_stopped
                    or (st.betas == 0) != (responder.betas == 0)
                )
                if changed or now - slow[1] >= 0.25:
                    slow[0], slow[1] = responder.status(responder.latency()), now
                    if exchange_log is not None:
                        exchange_log.flush()
                if hand_view:
                    models = hand.models
                    if now - numbers[1] >= 1 / 15 or len(numbers[0] or ()) != len(models):
                        numbers[0], numbers[1] = tuple(m.last for m in models), now
                    if now - lines[1] >= 1 / 30 or len(lines[0]) != len(models):
                        lines[0] = tuple(tuple(t.window(now)) for t in finger_traces[: len(models)])
                        lines[1] = now
                    text = notice[0] if now < notice[1] else ""
                    return _hand_shapes(
                        plan, hand, slow[0], numbers[0], lines[0], lines[1], text, args.size
                    )
                if now - numbers[1] >= 1 / 15:
                    numbers[0], numbers[1] = hand.models[0].last, now
                if now - lines[1] >= 1 / 30:
                    lines[0], lines[1] = trace.window(now), now
                text = notice[0] if now < notice[1] else ""
                first = hand.models[0]
                frame = Frame(
                    first.surface,
                    first.params,
                    first.last,
                    slow[0],
                    lines[0],
                    lines[1],
                    text,
                    trace.bucket_s,
                    numbers[0],
                )
                return build_frame(frame, Layout(*args.size))

            run_info["frames"] = frame_loop(
                window,
                make_shapes,
                fps=args.fps,
                should_stop=should_stop,
                screenshot=schedule,
                have_beta=lambda: any(m.last is not None for m in hand.models),
                on_saved=lambda p: log.info("screenshot saved to %s", p),
                clock=time.perf_counter,
            )
        run_info["seconds"] = run.elapsed_s()
        return app.display_outcome(
            log,
            port=args.port,
            handshake_timeout_s=args.handshake_timeout,
            handshake_failed=run.handshake_failed,
            lost=responder.lost,
            error=responder.error,
        )
    finally:
        if responder is not None:
            responder.stop()
            lat = responder.latency()
            log.info(
                "%d betas answered; reply latency median %s, p99 %s, max %s",
                responder.betas,
                _ms(lat.median_s),
                _ms(lat.p99_s),
                _ms(lat.max_s),
            )
            app.report_stats(_stats(responder, run_info), args.stats_json, log)
        if exchange_log is not None:
            exchange_log.close()
            log.info("%d exchanges logged to %s", exchange_log.rows, args.log)
        if link is not None:
            if responder is not None and responder.lost is None:
                with contextlib.suppress(LinkLost):
                    link.send(int(protocol.StatusCode.STOP))  # tell haptic_pc we stop on purpose
            link.close()
        if window is not None:
            window.close()
        sys.setswitchinterval(old_switch)
        app.unfreeze_garbage()  # main() may run inside another program (tests)


def _hand_shapes(
    plan: HandPlan,
    hand: HandModel,
    link: LinkStatus,
    readouts: Sequence[ContactState | None] | None,
    traces: Sequence[Sequence[TraceBucket]],
    now_s: float,
    notice: str,
    size: tuple[int, int],
):
    """The hand view's layers for the hand as it is now (see :mod:`vr_pc.hand_scene`)."""
    models = hand.models
    fingers = []
    for i, m in enumerate(models):
        layout = HAND[i]
        circle = None if plan.grasp is None else finger_frame_circle(plan.grasp, layout)
        fingers.append(
            HandFinger(
                m.surface,
                m.last,
                readouts[i] if readouts is not None and i < len(readouts) else None,
                m.haptic_mode,
                circle,
                layout,
                traces[i] if i < len(traces) else (),
            )
        )
    frame = HandFrame(fingers, hand.params, link, plan.source, notice, now_s)
    return build_hand_frame(frame, HandLayout(*size, fingers=len(models)))


def _apply_to_hand(hand: HandModel, old: Settings, new: Settings) -> None:
    """A window key's change for every finger: K, B and the options as set, and the
    surface moved by the same step (each finger's own position, clamped to 0..180)."""
    step = new.surface.position_deg - old.surface.position_deg
    surfaces = [
        Surface(
            min(max(s.position_deg + step, SURFACE_MIN_DEG), SURFACE_MAX_DEG),
            new.surface.stiffness_n_per_m,
            new.surface.damping_n_s_per_m,
        )
        for s in hand.surfaces
    ]
    if hand.fingers == 1:
        surfaces = [new.surface]
    hand.set_surfaces(surfaces)
    hand.params = new.params


def _ms(s: float | None) -> str:
    return "-" if s is None else f"{s * 1e3:.3f} ms"


def _stats(responder: Responder, run_info: dict) -> dict:
    """The run's STATS: frames and rate drawn, bytes answered, the reply latency."""
    lat = responder.latency()
    secs = run_info["seconds"]
    stats = responder.endpoint.stats
    return {
        "window": run_info["window"],
        "frames": run_info["frames"],
        "seconds": secs,
        "fps": run_info["frames"] / secs if secs > 0 else None,
        "betas": responder.betas,
        "fingers": responder.hand.fingers,
        "report_frames": responder.frames,
        "unanswered_refused": responder.unanswered_refused,
        "frames_lost": stats.frames_lost,
        "invalid": stats.invalid,
        "invalid_by_byte": {str(k): v for k, v in stats.invalid_by_byte.items()},
        "hellos": stats.hellos_received,
        "silences": stats.silences,
        "peer_stopped": responder.peer_stopped,
        "reply_latency": lat.as_dict(),
        **({"rendering": r.as_dict()} if (r := responder.rendering) is not None else {}),
    }


if __name__ == "__main__":
    sys.exit(main())
