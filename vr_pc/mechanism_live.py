"""``vr-pc --mechanism M``: the display of a multi-DOF mechanism, live over the link.

Rules of this module: the run's glue (the window, the log, the link thread,
the stats) and the pure frame of the live view (:func:`live_frame`). The
answers themselves are :mod:`vr_pc.mechanism_responder`; the thread that
sends them, :mod:`vr_pc.mechanism_link`; the picture,
:mod:`vr_pc.mechanism_scene`. pyglet is imported only when a window is
opened (:mod:`vr_pc.view`), so ``--no-window`` runs without it.

The view: the mechanism at the last pose received (the scene's start pose
until then) among the scene's surfaces, in the top (x-y) and side (x-z)
projections; the pre-contact arrow from the tip to the nearest surface
point; DECAFF-B's zone (cube or sphere, the scene's ``zone_mm``) in its hit
colour while the coding is DECAFF-B; the HUD: the tip and its distance to
the nearest surface, each joint's value with what its upper (A) and lower
(B) stops were sent, the pre-contact vector, the zone, the link state, the
coding, the exchange rate and the reply latency.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import sys
import threading
import time
from collections.abc import Sequence

import protocol
from shared import app
from shared.endpoint import Endpoint
from shared.link import LinkLost, PortUnavailable, open_link

from . import mechanism_pose as mp
from . import mechanism_scene as ms
from .mechanism_config import MechanismConfig
from .mechanism_link import MechanismLink, MechanismStatus
from .mechanism_log import MechanismLog, MechanismLogError
from .mechanism_responder import MechanismResponder, describe_command

__all__ = [
    "DEFAULT_SIZE",
    "LIVE_LAYOUT_LINES",
    "describe",
    "live_frame",
    "run_mechanism",
    "view_box",
]

log = logging.getLogger("vr_pc")

#: The window without --size, pixels (the mechanism view's own layout).
DEFAULT_SIZE = (ms.ViewLayout().width, ms.ViewLayout().height)
#: The live HUD: the four standard lines, then the link state and the exchange figures.
LIVE_LAYOUT_LINES = 6
#: The interpreter's thread switch interval while the display runs, s (as vr_pc.cli's:
#: the renderer never holds the interpreter long while a frame waits).
SWITCH_INTERVAL_S = 2e-4
#: Room shown around the start tip, m (the operator's reach in the scenes is 30 mm).
VIEW_MARGIN_M = 0.045

Vec3 = tuple[float, float, float]


def view_box(config: MechanismConfig) -> tuple[Vec3, Vec3]:
    """The box the view shows (m): the mechanism's default box (its base and reach) grown
    to hold the start tip with :data:`VIEW_MARGIN_M` all round."""
    spec = mp.default_spec(config.mechanism)
    tip = config.tip_start_m()
    lo = tuple(min(spec.view_lo_m[i], tip[i] - VIEW_MARGIN_M) for i in range(3))
    hi = tuple(max(spec.view_hi_m[i], tip[i] + VIEW_MARGIN_M) for i in range(3))
    return lo, hi  # type: ignore[return-value]


def _ms_text(s: float | None) -> str:
    return "-" if s is None else f"{s * 1e3:.2f} ms"


def live_frame(
    config: MechanismConfig, status: MechanismStatus, box: tuple[Vec3, Vec3] | None = None
) -> ms.MechanismFrame:
    """The live view's frame for the link as it is now (pure)."""
    last = status.last
    q = config.q0 if last is None else last.q
    mech = config.mechanism
    chain = mp.chain_m(mech, q)
    lo, hi = box or view_box(config)
    stop_codes: tuple[tuple[str, str], ...] = ()
    if last is not None:
        c = last.commands
        stop_codes = tuple(
            (describe_command(c[2 * j]), describe_command(c[2 * j + 1])) for j in range(len(c) // 2)
        )
    zone: ms.Zone | None = None
    if status.coding == "decaff-b":
        zone = (
            ms.CubeZone((config.zone_m,) * 3)
            if config.zone_kind == "cube"
            else ms.SphereZone(config.zone_m)
        )
    pre = mp.precontact_m(config.shapes, chain[-1])
    lines = (
        f"link: {status.state()}; scene {config.name}; coding {status.coding.upper()}",
        f"{status.exchange_hz:.1f} exchanges/s; {status.frames} frames answered; reply median "
        f"{_ms_text(status.latency_median_s)}; {status.invalid} invalid bytes",
    )
    return ms.MechanismFrame(
        mech,
        config.shapes,  # type: ignore[arg-type]
        chain,
        mp.readings(mech, q),
        pre,
        lo,
        hi,
        zone=zone,
        stop_codes=stop_codes,
        status_lines=lines,
    )


def _ready(port: str, config: MechanismConfig, coding: str, window: str) -> str:
    return app.ready_line(
        "vr_pc",
        port,
        mechanism=config.mechanism,
        scene=config.name,
        joints=len(protocol.joint_codes(config.mechanism)),
        coding=coding,
        window=window,
    )


def _stats(link: MechanismLink, config: MechanismConfig, info: dict) -> dict:
    secs = info["seconds"]
    st = link.endpoint.stats
    return {
        "mechanism": config.mechanism,
        "scene": config.name,
        "coding": link.responder.coding,
        "window": info["window"],
        "frames": info["frames"],
        "seconds": secs,
        "fps": info["frames"] / secs if secs > 0 else None,
        "report_frames": link.frames,
        "betas": st.betas_received,
        "replies": link.frames,
        "reply_frames_sent": st.frames_sent,
        "unanswered_refused": link.unanswered_refused,
        "frames_lost": st.frames_lost,
        "invalid": st.invalid,
        "invalid_by_byte": {str(k): v for k, v in st.invalid_by_byte.items()},
        "hellos": st.hellos_received,
        "nonfinite": link.responder.nonfinite,
        "reply_latency": link.latency_summary(),
    }


def run_mechanism(
    args: argparse.Namespace, config: MechanismConfig, signals: app.StopSignals
) -> int:
    """Run the live mechanism display with ``args`` (vr-pc's flags) on ``config``."""
    stop = threading.Event()
    window = None
    link = None
    mlink: MechanismLink | None = None
    exchange_log = None
    info = {"frames": 0, "seconds": 0.0, "window": "none"}
    coding = args.coding or config.controller
    responder = MechanismResponder(config, coding)
    wire_coding = coding if coding in ("decaff-a", "decaff-b") else "decaff-a"
    layout = ms.ViewLayout(*args.size, hud_lines=LIVE_LAYOUT_LINES)
    box = view_box(config)
    old_switch = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_INTERVAL_S)

    def on_signal(name: str) -> None:
        log.info("%s: stopping", name)
        stop.set()

    try:
        signals.on_stop(on_signal)
        schedule = None
        if not args.no_window:
            from .view import DisplayUnavailable, ScreenshotSchedule, Window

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

            try:
                window = Window(
                    *args.size, headless=args.headless, on_key=on_key, caption="DECAFF mechanism"
                )
            except DisplayUnavailable as exc:
                log.error("%s", exc)
                return app.ExitCode.DEVICE
        if args.log:
            try:
                exchange_log = MechanismLog(args.log, config.mechanism, t0_s=time.perf_counter())
            except MechanismLogError as exc:
                log.error("%s", exc)
                return app.ExitCode.CONFIG
        app.freeze_garbage()
        try:
            link = open_link(args.port, args.baud, pace=args.pace)
        except PortUnavailable as exc:
            log.error("%s", exc)
            return app.ExitCode.PORT
        endpoint = Endpoint(
            link,
            protocol.DisplayConnection(
                coding=wire_coding,
                follow_coding=args.coding is None,
                mechanism=config.mechanism,
            ),
        )
        mlink = MechanismLink(
            endpoint, responder, exchange_log=exchange_log, realtime_priority=args.realtime
        ).start()
        log.info("mechanism responder scheduling: %s", mlink.scheduling)
        mode = "none" if window is None else "headless" if args.headless else "display"
        info["window"] = mode
        print(_ready(args.port, config, responder.coding, mode), flush=True)
        log.info(
            "answering the %s mechanism (scene %s) on %s; waiting for HELLO from haptic_pc",
            config.mechanism,
            config.name,
            args.port,
        )
        # (a mechanism display serves one haptic_pc session after another, each coding
        # in turn: a STOP ends the session, not the display)
        run = app.DisplayRun(
            stop, mlink.finished, endpoint, app.run_seconds(args), args.handshake_timeout
        )
        should_stop = run.should_stop

        if window is None:
            while not should_stop():
                time.sleep(0.05)  # not stop.wait(): see vr_pc.cli
                if exchange_log is not None:
                    exchange_log.flush()
        else:
            from .view import frame_loop

            flushed = [0.0]

            def make_shapes(now: float):
                if exchange_log is not None and now - flushed[0] >= 0.25:
                    exchange_log.flush()
                    flushed[0] = now
                return ms.build_mechanism_frame(live_frame(config, mlink.status(), box), layout)

            info["frames"] = frame_loop(
                window,
                make_shapes,
                fps=args.fps,
                should_stop=should_stop,
                screenshot=schedule,
                have_beta=lambda: mlink.last is not None,
                on_saved=lambda p: log.info("screenshot saved to %s", p),
                clock=time.perf_counter,
            )
        info["seconds"] = run.elapsed_s()
        return app.display_outcome(
            log,
            port=args.port,
            handshake_timeout_s=args.handshake_timeout,
            handshake_failed=run.handshake_failed,
            lost=mlink.lost,
            error=mlink.error,
        )
    finally:
        if mlink is not None:
            mlink.stop()
            lat = mlink.latency_summary()
            log.info(
                "%d report frames answered; reply latency median %s, p99 %s, max %s",
                mlink.frames,
                _ms_text(lat["median_s"]),  # type: ignore[arg-type]
                _ms_text(lat["p99_s"]),  # type: ignore[arg-type]
                _ms_text(lat["max_s"]),  # type: ignore[arg-type]
            )
            app.report_stats(_stats(mlink, config, info), args.stats_json, log)
        if exchange_log is not None:
            exchange_log.close()
            log.info("%d exchanges logged to %s", exchange_log.rows, args.log)
        if link is not None:
            if mlink is not None and mlink.lost is None:
                with contextlib.suppress(LinkLost):
                    link.send(int(protocol.StatusCode.STOP))
            link.close()
        if window is not None:
            window.close()
        sys.setswitchinterval(old_switch)
        app.unfreeze_garbage()


def describe(config: MechanismConfig) -> Sequence[str]:
    """The scene for the log: one line per item."""
    codes = protocol.joint_codes(config.mechanism)
    q = ", ".join(c.show(v) for c, v in zip(codes, config.q0, strict=True))
    return (
        f"mechanism {config.mechanism}, scene {config.name}: start {q}, "
        f"{len(config.shapes)} shape(s), coding {config.controller} until haptic_pc announces",
        f"zone {config.zone_kind} {config.zone_m * 1e3:g} mm; traditional K "
        f"{config.stiffness_n_per_m:g} N/m, B {config.damping_n_s_per_m:g} N s/m, motor limit "
        f"{config.motor_force_max:g} {'N' if codes[0].unit == 'm' else 'N m'}",
    )
