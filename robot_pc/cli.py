"""``robot-pc``: the slave robot machine of tele-operation (MuJoCo), the display side of
the wire.

Opens the serial port (a device path, a socat pty, or ``socket://host:port`` for two
machines over TCP), and answers every finger angle haptic_pc sends with what the
robot's sensors say (:mod:`robot_pc.model`), on vr_pc's responder thread: the same
handshake, coding, STOP and watchdog as vr-pc. The robot steps in real time: at each
beta's arrival it is stepped up to that instant.

Output: logs on stderr; on stdout one ``READY robot_pc port=... pid=... scene=...
object_deg=... coding=... delay_ms=... window=...`` line once it answers, and at the end
one ``STATS {json}`` line (also ``--stats-json FILE``). ``--log FILE``: one CSV row
per answered beta (time, beta, robot angle, force, gap, reply byte, torque, saturated,
the largest force at any robot step since the previous beta),
flushed a few times a second. ``--headless --screenshot PATH``: a MuJoCo snapshot of the
robot (offscreen EGL) at the end of the run, or every ``--screenshot-every`` s.

A sensor reading NaN or infinity, or stuck, is the robot's own hardware failing: the
replies turn to 0 % force at once, robot-pc sends STOP and exits 5. Without MuJoCo
installed it says in one line how to install it (exit 5).
"""

from __future__ import annotations

import argparse
import contextlib
import csv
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

__all__ = ["FLAG_RANGES", "INSTALL_HINT", "build_parser", "main"]

log = logging.getLogger("robot_pc")

#: What robot-pc says when MuJoCo is missing.
INSTALL_HINT = (
    "robot-pc needs MuJoCo, which is not installed: pip install 'decaff[robot]' "
    "(or pip install mujoco; ./run setup installs it)"
)
DEFAULT_SCENE = "robot_slow"
#: The reflected force / the robot's: a quarter (the robot's 7.5 N at its torque limit is
#: felt as 1.9 N; at 1 the operator's finger, 100 N/m, is thrown off the drum).
DEFAULT_FORCE_SCALE = 0.25
FAULT_KINDS = ("range-nan", "range-stuck", "touch-nan")

FLAG_RANGES = FlagRanges({
    "--baud": Range(50, 4_000_000, "baud", whole=True),
    "--handshake-timeout": Range(0, 86_400, "s", lo_open=True),
    "--realtime": app.REALTIME_RANGE,
    "--force-scale": Range(0, 1000, lo_open=True),
    "--link-delay-ms": Range(0, 2000, "ms"),
    "--screenshot-every": Range(0, 86_400, "s", lo_open=True),
    "--seconds": app.SECONDS_RANGE,
})  # fmt: skip


def _fault(text: str) -> tuple[str, float]:
    kind, _, at = text.partition(":")
    if kind not in FAULT_KINDS:
        raise argparse.ArgumentTypeError(
            f"{text!r}: the fault must be one of {', '.join(FAULT_KINDS)}, then :T (s)"
        )
    what, value = Range(0, 86_400, "s").problem(at or "0")
    if what is not None:
        raise argparse.ArgumentTypeError(f"{text!r}: its time {at!r} {what}; expected 0..86400 s")
    return kind, float(value)


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="robot-pc",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=(
            "DECAFF slave robot machine (tele-operation): a robotic finger on MuJoCo follows\n"
            "the bend angle haptic_pc sends (one byte per exchange, 0..180 deg), and each\n"
            "angle is answered with what the robot's sensors say: the zone bit from its\n"
            "proximity sensor (DECAFF-B), alpha from its distance sensor (DECAFF-A), or in\n"
            "contact the force code from its fingertip force sensor, scaled."
        ),
        epilog=(
            "haptic-pc's controller announces its coding and robot-pc follows it; for\n"
            "DECAFF-B start haptic-pc with --zone fixed --alpha-star R, R the scene's\n"
            "[sensor] proximity_range_deg (10 in the bundled scenes).\n\n"
            "output: logs on stderr; on stdout one line\n"
            "  READY robot_pc port=PORT pid=PID scene=NAME object_deg=A coding=C "
            "delay_ms=D window=MODE\n"
            "once replies are being sent, and one STATS {json} line at the end.\n\n"
            "examples:\n"
            "  robot-pc --port /dev/pts/5\n"
            "  robot-pc --port /dev/pts/5 --scene robot_fast --force-scale 0.5 --log robot.csv\n"
            "  robot-pc --port socket://haptic-host:7000 --link-delay-ms 20\n"
            "  robot-pc --port /dev/pts/5 --headless --screenshot out/robot.png "
            "--screenshot-every 1\n\n"
            "every numeric flag states its range; nan, inf or a value outside it exits 2\n"
            "with one line naming the flag (a bad scene file names the file and key).\n\n"
            f"{app.exit_code_help()}\n"
            "  robot-pc: 5 also for a robot sensor that fails (NaN, stuck) and for MuJoCo\n"
            "  not installed."
        ),
    )
    g = p.add_argument_group("link")
    g.add_argument(
        "--port", required=True, metavar="URL",
        help="serial port: a device path (/dev/ttyUSB0, /dev/pts/5) or a pyserial URL "
        "(socket://host:port for TCP, spy:///dev/pts/5?file=log)",
    )  # fmt: skip
    FLAG_RANGES.add(
        g, "--baud", "BAUD", "baud rate, 8N1", default=DEFAULT_BAUD, says=f"{DEFAULT_BAUD}"
    )
    g.add_argument(
        "--pace", action="store_true",
        help="spend the real wire time per byte written (ptys ignore the baud rate)",
    )  # fmt: skip
    FLAG_RANGES.add(
        g, "--handshake-timeout", "S", "give up (exit 6) if no HELLO arrives within S seconds",
        says="none: wait forever",
    )  # fmt: skip
    FLAG_RANGES.add(
        g, "--link-delay-ms", "MS",
        "transmission delay each way, added to what robot-pc receives and to what it sends",
        default=0.0,
    )  # fmt: skip
    g.add_argument(
        "--log", metavar="FILE",
        help="one CSV row per answered beta (t_s, beta_deg, robot_deg, force_n, gap_deg, "
        "reply, torque_n_m, saturated, peak_force_n: the largest force at any robot step "
        "since the previous beta), flushed a few times a second; FILE must not exist",
    )  # fmt: skip

    g = p.add_argument_group("robot")
    g.add_argument(
        "--scene", metavar="FILE", default=DEFAULT_SCENE,
        help="robot scene (TOML: [robot] finger and servo, [sensor], [object]) or a bundled "
        f"scene's name (default {DEFAULT_SCENE}: the slow robot, a 5 Hz servo)",
    )  # fmt: skip
    FLAG_RANGES.add(
        g, "--force-scale", "X",
        "reflected force / robot force: the force code is 100 X F_robot / F_max %%",
        default=DEFAULT_FORCE_SCALE,
    )  # fmt: skip
    g.add_argument(
        "--sensor-fault", type=_fault, action="append", default=[], metavar="KIND:T",
        help=f"simulate a failing sensor from T s on: {', '.join(FAULT_KINDS)}",
    )  # fmt: skip

    g = p.add_argument_group("snapshots")
    mode = g.add_mutually_exclusive_group()
    mode.add_argument(
        "--headless", action="store_true",
        help="render snapshots offscreen with EGL (MUJOCO_GL=egl)",
    )  # fmt: skip
    mode.add_argument("--no-window", action="store_true", help="no rendering (the default)")
    g.add_argument("--screenshot", metavar="PATH", help="save a PNG of the robot to PATH")
    FLAG_RANGES.add(
        g, "--screenshot-every", "S",
        "rewrite the screenshot every S seconds (each render holds the interpreter for a "
        "few ms, the first for EGL's start-up: the replies wait meanwhile)",
        says="once, at the end of the run",
    )  # fmt: skip
    app.add_shell_arguments(
        p, seconds_default=0.0, realtime_default=20, realtime_what="the serial responder thread"
    )  # fmt: skip
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run robot-pc with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    return app.run_program(build_parser(), argv, "robot_pc", _start)


def _start(args: argparse.Namespace, _log: logging.Logger, signals: app.StopSignals) -> int:
    if args.screenshot and not args.headless:
        log.error("--screenshot needs --headless (robot-pc renders offscreen only)")
        return app.ExitCode.CONFIG
    if args.screenshot_every and not args.screenshot:
        log.error("--screenshot-every needs --screenshot PATH")
        return app.ExitCode.CONFIG
    from .scene import RobotSceneError, load_robot_scene

    try:
        scene = load_robot_scene(resolve_scene(args.scene))
    except RobotSceneError as exc:
        log.error("%s", exc)
        return app.ExitCode.CONFIG
    if args.log and os.path.exists(args.log):
        log.error("--log %s: the file exists (robot-pc never overwrites a log)", args.log)
        return app.ExitCode.CONFIG
    if args.headless:
        os.environ.setdefault("MUJOCO_GL", "egl")  # MuJoCo picks its GL at import
    try:
        import mujoco  # noqa: F401
    except ImportError:
        log.error("%s", INSTALL_HINT)
        return app.ExitCode.DEVICE
    return _run(args, scene, signals)


def _run(args: argparse.Namespace, scene, signals: app.StopSignals) -> int:
    from vr_pc.responder import Responder

    from .delay import DelayedLink
    from .model import RobotModel

    class RobotResponder(Responder):
        """vr_pc's responder; a controller announcing force codes only makes the robot
        answer as traditional force reflection does."""

        def _on_coding(self, ev) -> None:
            super()._on_coding(ev)
            model.force_only = bool(ev.accepted and ev.coding is None)

    model = RobotModel(scene, force_scale=args.force_scale)
    for kind, at in args.sensor_fault:
        model.sim.inject(kind, at)
    stop = threading.Event()
    link = responder = log_file = None
    run_info = {"seconds": 0.0, "snapshots": 0}
    t0 = time.perf_counter()
    clock = time.perf_counter

    def on_signal(name: str) -> None:
        log.info("%s: stopping", name)
        stop.set()

    try:
        signals.on_stop(on_signal)
        writer = None
        if args.log:
            log_file = open(args.log, "x", newline="")  # noqa: SIM115
            writer = csv.writer(log_file)
            writer.writerow(
                ["t_s", "beta_deg", "robot_deg", "force_n", "gap_deg", "reply", "torque_n_m",
                 "saturated", "peak_force_n"]
            )  # fmt: skip
        app.freeze_garbage()
        try:
            link = open_link(args.port, args.baud, pace=args.pace)
        except PortUnavailable as exc:
            log.error("%s", exc)
            return app.ExitCode.PORT
        if args.link_delay_ms > 0:
            link = DelayedLink(link, args.link_delay_ms / 1000.0)
        endpoint = Endpoint(
            link, protocol.DisplayConnection(coding=model.params.coding, follow_coding=True)
        )
        # the robot's clock: seconds since robot-pc started (the model steps to each arrival)
        responder = RobotResponder(
            endpoint, model, realtime_priority=args.realtime, clock=lambda: clock() - t0
        ).start()
        log.info("responder scheduling: %s", responder.scheduling)
        f, o = scene.finger, scene.object
        log.info(
            "scene %s: servo %g Hz, %g deg/s, %g N m; object at %g deg, K %g N/m; proximity "
            "sensor %g deg; force scale %g; link delay %g ms each way",
            scene.name, f.servo_bandwidth_hz, f.velocity_limit_deg_s, f.torque_limit_n_m,
            o.angle_deg, o.stiffness_n_per_m, scene.sensor.proximity_range_deg,
            args.force_scale, args.link_delay_ms,
        )  # fmt: skip
        window = "headless" if args.headless else "none"
        print(
            app.ready_line(
                "robot_pc", args.port, scene=scene.name, object_deg=float(o.angle_deg),
                coding=model.params.coding, delay_ms=float(args.link_delay_ms), window=window,
            ),
            flush=True,
        )  # fmt: skip
        run = app.DisplayRun(
            stop, responder.finished, endpoint, app.run_seconds(args), args.handshake_timeout
        )
        written = 0
        next_shot = None
        renderer = None
        while not run.should_stop():
            time.sleep(0.05)
            if model.fault is not None:
                break
            if writer is not None:
                rows = model.trace[written:]
                written += len(rows)
                for s in rows:
                    gap = "" if s.gap_deg is None else f"{s.gap_deg:.3f}"
                    writer.writerow(
                        [f"{s.t_s:.6f}", s.beta_deg, f"{s.q_deg:.3f}", f"{s.touch_n:.4f}", gap,
                         s.reply_byte, f"{s.torque_n_m:.4f}", int(s.saturated),
                         f"{s.peak_touch_n:.4f}"]
                    )  # fmt: skip
                log_file.flush()
            if args.screenshot and args.screenshot_every and model.betas:
                now = time.perf_counter()
                if next_shot is None or now >= next_shot:
                    next_shot = now + args.screenshot_every
                    renderer = renderer or _Snapshots(model)
                    if not renderer.save(args.screenshot):
                        args.screenshot = None
                    run_info["snapshots"] = renderer.saved
        run_info["seconds"] = run.elapsed_s()
        if model.fault is not None:
            log.error("robot sensor failed: %s: safe state (0 %% force), sending STOP",
                      model.fault)  # fmt: skip
            return app.ExitCode.DEVICE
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
            if args.screenshot and model.betas and not args.screenshot_every:
                # one snapshot, at the end: rendering holds the interpreter for a moment
                # (the first one for seconds, EGL's start-up), which the replies must not wait
                shots = _Snapshots(model)
                shots.save(args.screenshot)
                run_info["snapshots"] = shots.saved
            app.report_stats(_stats(responder, model, run_info), args.stats_json, log)
        if link is not None:
            if responder is not None and responder.lost is None:
                with contextlib.suppress(LinkLost):
                    link.send(int(protocol.StatusCode.STOP))
            link.close()
        if log_file is not None:
            log_file.close()
        app.unfreeze_garbage()


class _Snapshots:
    """Snapshots of the model's current state (the responder thread steps it: the state is
    copied under the model's lock, then rendered). A failure is one line, once."""

    def __init__(self, model) -> None:
        self.model = model
        self.saved = 0

    def save(self, path: str) -> bool:
        try:
            self.model.sim.snapshot_png(path, lock=self.model.lock)
        except Exception as exc:  # no GL here: the robot goes on answering
            log.error("snapshot %s: not written (%s)", path, str(exc).splitlines()[0])
            return False
        self.saved += 1
        if self.saved == 1:
            log.info("snapshot saved to %s", path)
        return True


def _stats(responder, model, run_info: dict) -> dict:
    lat = responder.latency()
    stats = responder.endpoint.stats
    peak = max((max(s.touch_n, s.peak_touch_n) for s in model.trace), default=0.0)
    return {
        "seconds": run_info["seconds"],
        "betas": responder.betas,
        "invalid": stats.invalid,
        "invalid_by_byte": {str(k): v for k, v in stats.invalid_by_byte.items()},
        "hellos": stats.hellos_received,
        "reply_latency": lat.as_dict(),
        "robot": {
            "scene": model.scene.name,
            "steps": model.sim.steps,
            "simulated_s": model.sim.t_s - model.sim.t0_s,
            "saturated_steps": model.sim.saturated_steps,
            "cannot_follow": model.cannot_follow,
            "peak_force_n": peak,
            "fault": model.fault,
            "snapshots": run_info["snapshots"],
            "force_only": model.force_only,
            "coding": model.params.coding,
        },
    }


if __name__ == "__main__":
    sys.exit(main())
