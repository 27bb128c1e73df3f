"""``haptic-pc``: the device machine's program.

Opens the device backend (the simulated device by default), calibrates,
opens the serial port, prints one ``READY haptic_pc port=... pid=...`` line
on stdout, performs the start-up handshake with vr_pc (haptic_pc is the
initiator), then runs the fixed-rate loop until ``--seconds`` have passed,
the display machine sends STOP, or it is stopped (Ctrl-C, SIGTERM, ``q`` +
Enter). Progress and messages are logged to stderr; at the end one ``STATS
{json}`` line goes to stdout (and to ``--stats-json FILE``).

The shell (exit codes, ``--version``, ``-v``/``-q``, ``--seconds``,
``--stats-json``, ``--realtime``, signals, gc.freeze) is vr-pc's too:
:mod:`shared.app`.
"""

from __future__ import annotations

import argparse
import copy
import logging
import math
import sys
from collections.abc import Sequence

from protocol import MECHANISM_JOINTS
from shared import app
from shared.blas import pin_blas_threads
from shared.ranges import FlagRanges, OneLineParser, Range
from shared.scene_files import resolve_scene
from shared.spec import DEVICE, LINK

from .controllers import CONTROLLER_NAMES

__all__ = ["FLAG_RANGES", "build_controller", "build_parser", "main", "operator_params"]

#: SCHED_FIFO priority of the control loop unless --realtime says otherwise.
DEFAULT_RT_PRIORITY = 50



#: Every numeric flag's range: stated in ``--help`` and checked before
#: anything opens (a value outside it exits 2 with one line naming the flag).
FLAG_RANGES = FlagRanges({
    "--baud": Range(50, 4_000_000, "baud", whole=True),
    "--board-baud": Range(300, 4_000_000, "baud", whole=True),
    "--handshake-timeout": Range(0, 3600, "s", lo_open=True),
    "--drum-slew": Range(0, 100_000, "deg/s"),
    "--alpha-star": Range(0, 50, "deg"),
    "--alpha-max": Range(1, 50, "deg"),
    "--lead": Range(0, 1, "deg"),
    "--k-pulse": Range(0, 1e6, "N/m"),
    "--k-v": Range(0, 1e4, "N·s/m"),
    "--rate": Range(1, 20_000, "Hz"),
    "--exchange-hz": Range(0, 1000, "Hz", lo_open=True),
    "--exchange-every": Range(1, 1_000_000, "cycles", whole=True),
    "--seconds": app.SECONDS_RANGE,
    "--realtime": app.REALTIME_RANGE,
    "--report-every": Range(0, 3600, "s"),
    "--watchdog": Range(0.001, 60, "s"),
    "--ramp": Range(0, 10, "s"),
    "--retract": Range(0, 10, "s"),
    "--max-force-percent": Range(0, 100, "%"),
    "--fingers": Range(1, 5, "fingers", whole=True),
    "--finger-stagger": Range(0, 10, "s"),
})


def _key_value(text: str) -> tuple[str, str]:
    """``KEY=VALUE`` of --operator-param (the value is checked by the operator script)."""
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    return key, value.strip()


def _finger_item(text: str) -> tuple[int, str]:
    """``I:REST`` of --finger-param / --sensor-fault: (finger index 0..4, REST) for the
    finger numbered I = 1..5 (finger 1 first, as vr-pc numbers them)."""
    head, sep, rest = text.partition(":")
    if not sep or not head.strip().isdigit() or not 1 <= int(head) <= 5:
        raise argparse.ArgumentTypeError(f"expected FINGER:..., FINGER 1..5, got {text!r}")
    return int(head) - 1, rest.strip()


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="haptic-pc",
        description=(
            "DECAFF device machine: reads the finger, runs the drum's control loop at a "
            "fixed rate and exchanges one byte each way with vr-pc every f cycles."
        ),
        epilog=(
            "examples:\n"
            "  decaff-cable /tmp/ttyA /tmp/ttyB &   # a virtual null-modem cable (socat)\n"
            "  vr-pc --port /tmp/ttyB ... &\n"
            "  haptic-pc --port /tmp/ttyA --controller decaff-a --operator grasp --seconds 10 "
            "--log run.csv\n"
            "  haptic-pc --port /dev/ttyUSB0 --device replay --replay-log run.csv "
            "--calibration cal.json\n\n"
            "every numeric flag states its range; nan, inf or a value outside it exits 2 with\n"
            "one line naming the flag (so does a bad scene file, operator parameter or\n"
            "calibration)\n\n"
            "output: messages on stderr; on stdout one line\n"
            "  READY haptic_pc port=PORT pid=PID controller=C rate_hz=R exchange_every=F "
            "exchange_hz=S device=D\n"
            "once the port is open, and one STATS {json} line at the end.\n\n"
            f"{app.exit_code_help()}"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    link = p.add_argument_group("serial link")
    link.add_argument(
        "--port",
        required=True,
        help="serial port: a device path (/dev/ttyUSB0, a socat pty) or a pyserial URL "
        "(socket://host:port, spy:///dev/pts/5?file=log)",
    )
    FLAG_RANGES.add(link, "--baud", "BAUD", "baud rate, 8N1", default=LINK.baud)
    link.add_argument(
        "--pace",
        action="store_true",
        help="spend the real wire time per byte (ptys ignore the baud rate)",
    )
    FLAG_RANGES.add(
        link,
        "--handshake-timeout",
        "S",
        "give up (exit 6) if vr-pc does not acknowledge HELLO within S seconds",
        default=10.0,
    )

    dev = p.add_argument_group("device")
    dev.add_argument(
        "--device",
        default="simulated",
        help="device backend: simulated (default), replay (a cycle log played back), "
        "firmata (an Arduino running StandardFirmata: --board, --pin-map), or a registered name",
    )
    dev.add_argument("--replay-log", metavar="FILE", help="the CSV log the replay backend plays")
    dev.add_argument(
        "--board",
        metavar="PORT",
        help="--device firmata: the Arduino's serial port or pyserial URL (StandardFirmata)",
    )
    dev.add_argument(
        "--pin-map",
        metavar="FILE",
        help="--device firmata: the wiring and board settings (TOML; default: docs/hardware.md's)",
    )
    FLAG_RANGES.add(
        dev,
        "--board-baud",
        "BAUD",
        "--device firmata: serial rate",
        says="the pin map's",
    )
    dev.add_argument(
        "--operator",
        default="grasp",
        help="simulated operator script: grasp, slow, tap, hold, edge (or the simulation's "
        "names fast_grasp, slow_approach, tapping, press_and_hold, edge_sweep); default grasp",
    )
    dev.add_argument(
        "--scene",
        metavar="FILE",
        help="simulated device from a scene file (TOML: world, operator, effects, foot "
        "switch), or the name of a bundled one (e.g. hard_grazing_tap); overrides --operator",
    )
    dev.add_argument(
        "--operator-param",
        type=_key_value,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a parameter of the operator script (repeatable), e.g. peak_speed_deg_s=500; "
        "ranges: start_deg, target_deg, rest_deg, surface_deg, press_deg -10..190 deg; "
        "depth_deg 0..180 deg; amplitude_deg, final_amplitude_deg a positive number up to "
        "90 deg; speed_deg_s, peak_speed_deg_s, approach_speed_deg_s a positive number up "
        "to 20000 deg/s; start_s, hold_s 0..3600 s; rate_hz, sweep_hz a positive number up "
        "to 100 Hz; taps, sweeps a whole number 1..100000; period_s 1e-06..10 s",
    )
    FLAG_RANGES.add(
        dev,
        "--drum-slew",
        "DEG/S",
        "simulated drum: slew limit of its motor, deg/s at the finger",
        default=1000.0,
        says="1000, a geared DC motor; 0 = unlimited, which lets the force-limited servo "
        "overshoot on large swings; a --scene names its own effects instead",
    )

    hand = p.add_argument_group(
        "hand (several fingers; the simulated device only)",
        "N finger channels over one framed link: each finger its own calibration, drum\n"
        "map, controller, safety and log columns (finger1_beta_deg, ...; finger 1\n"
        "first); one foot switch and one kill for the hand. A finger whose sensor fails\n"
        "goes safe alone; the hand goes safe on link loss or STOP. vr-pc must accept\n"
        "the N (else exit 6).",
    )
    FLAG_RANGES.add(
        hand,
        "--fingers",
        "N",
        "fingers driven; 1 is today's single-byte exchange, 2..5 travel in frames",
        default=1,
    )
    FLAG_RANGES.add(
        hand,
        "--finger-stagger",
        "S",
        "finger i's operator starts (i - 1) * S seconds after finger 1's (fingers arriving one "
        "after another)",
        default=0.1,
    )
    hand.add_argument(
        "--finger-param",
        type=_finger_item,
        action="append",
        default=[],
        metavar="I:KEY=VALUE",
        help="an operator parameter for finger I (1..N) only (repeatable), over "
        "--operator-param, e.g. 3:press_deg=70",
    )
    hand.add_argument(
        "--sensor-fault",
        type=_finger_item,
        action="append",
        default=[],
        metavar="I:T[:KIND]",
        help="simulated fault: finger I's (1..N) bend pot fails from T s on (repeatable; a test "
        "of channel isolation): KIND rail (default: reads 6 V, a broken wire), nan (a dead "
        "ADC channel), low (reads -1 V)",
    )

    mech = p.add_argument_group(
        "mechanism (instead of the finger; the simulated device only)",
        "a bilateral mechanism (prismatic, revolute, 3p: three prismatic axes, rrr: the\n"
        "Phantom-like arm), one channel per joint over the framed exchange (two slots a\n"
        "joint); its plant, start, operator and control from a scenes/multidof_*.toml\n"
        "(--scene; default scenes/multidof_M_wall.toml). --controller decaff-a | decaff-b |\n"
        "traditional (default: the scene's); --exchange-hz (default: the scene's S). vr-pc\n"
        "must show the same mechanism (else exit 6). The finger's flags do not apply.",
    )
    mech.add_argument(
        "--mechanism",
        choices=tuple(MECHANISM_JOINTS),
        help="drive this mechanism instead of the finger",
    )
    mech.add_argument(
        "--brake",
        action="store_true",
        default=None,
        help="close each joint's brake when the law says so (DECAFF-A or DECAFF-B; "
        "default: the scene's)",
    )
    mech.add_argument(
        "--joint-fault",
        metavar="J:T[:KIND]",
        help="simulated sensor fault: joint J (1..joints) reads KIND from T s on: nan, inf, "
        "or range (just outside the report's range; the default); a test of the safe state",
    )

    cal = p.add_argument_group("calibration")
    cal.add_argument(
        "--calibration", metavar="FILE", help="load the calibration (JSON or TOML) from FILE"
    )
    cal.add_argument(
        "--calibrate",
        choices=("scripted", "interactive", "nominal"),
        help="record a calibration first: scripted (the simulated operator does it; the "
        "default for the simulated device), interactive (prompts on the terminal), or "
        "nominal (linear pots over the servo range; bench use only)",
    )
    cal.add_argument(
        "--save-calibration", metavar="FILE", help="write the calibration used to FILE"
    )

    ctl = p.add_argument_group("control")
    ctl.add_argument(
        "--controller",
        choices=CONTROLLER_NAMES,
        default=None,
        help="control law (default decaff-a; with --mechanism: decaff-a, decaff-b or "
        "traditional, default the scene's)",
    )
    FLAG_RANGES.add(
        ctl,
        "--alpha-star",
        "DEG",
        "proximity offset alpha* (deg), at most --alpha-max",
        says=f"{DEVICE.alpha_star_a_deg:g} for DECAFF-A, {DEVICE.alpha_star_b_deg:g} for "
        "DECAFF-B (its zone depth)",
    )
    FLAG_RANGES.add(ctl, "--alpha-max", "DEG", "free lead", default=float(DEVICE.alpha_max_deg))
    ctl.add_argument(
        "--rendering",
        choices=("display", "local"),
        default="display",
        help="who renders a soft surface: display (the source's law: vr-pc's force code "
        "each exchange, default) or local (DECAFF-A only: vr-pc announces K and B and "
        "haptic-pc computes F = K x + B x' every control cycle, behind a stability "
        "guard; the 'local' coding, docs/local_rendering.md)",
    )
    ctl.add_argument(
        "--zone",
        choices=("speed", "fixed"),
        default="speed",
        help="DECAFF-B zone rule: speed (grows with the finger's step, default) or fixed "
        "(the source's alpha* zone); vr-pc must use the same --zone",
    )
    ctl.add_argument(
        "--no-half-sample-correction",
        action="store_true",
        help="DECAFF-B: latch at beta + alpha* (eq. 5.2) instead of eq. 5.9",
    )
    FLAG_RANGES.add(ctl, "--lead", "DEG", "traditional: drum lead ahead of the finger", default=0.5)
    FLAG_RANGES.add(ctl, "--k-pulse", "N/M", "braking-pulse: k_pulse of eq. 2.3", default=1000.0)
    FLAG_RANGES.add(
        ctl,
        "--k-v",
        "NS/M",
        "braking-pulse: k_v of eq. 2.3",
        default=0.0,
        says="0: the display's B already acts",
    )
    ctl.add_argument(
        "--pwm",
        choices=("accumulator", "nested"),
        default="accumulator",
        help="PWM modulator: error-accumulating (default) or the source's nested loops",
    )

    loop = p.add_argument_group("loop")
    FLAG_RANGES.add(loop, "--rate", "HZ", "control rate", default=1000.0)
    ex = loop.add_mutually_exclusive_group()
    FLAG_RANGES.add(
        ex,
        "--exchange-hz",
        "S",
        "exchange rate with vr-pc, at most one exchange per cycle",
        says="29; the source used 11 and 29",
    )
    FLAG_RANGES.add(ex, "--exchange-every", "F", "exchange every F control cycles instead")
    FLAG_RANGES.add(
        loop,
        "--report-every",
        "S",
        "progress line period on stderr",
        default=1.0,
        says="1; 0 = only at the end",
    )
    loop.add_argument(
        "--log",
        metavar="FILE",
        help="write one CSV row per cycle to FILE, and the run's metadata (controller, "
        "S, version; surface, K, B from a --scene) beside it as FILE's stem + .meta.json",
    )

    saf = p.add_argument_group("safety")
    FLAG_RANGES.add(
        saf,
        "--watchdog",
        "S",
        "safe state after S seconds without a valid byte",
        default=0.25,
    )
    FLAG_RANGES.add(saf, "--ramp", "S", "force ramp after (re)arming", default=0.2)
    FLAG_RANGES.add(
        saf,
        "--retract",
        "S",
        "safe state: drive the drum away for S seconds, then motor off",
        default=0.3,
    )
    FLAG_RANGES.add(
        saf,
        "--max-force-percent",
        "PCT",
        "force clamp, percent of F_max",
        default=100.0,
    )
    saf.add_argument(
        "--foot-switch",
        metavar="SCHEDULE",
        default="",
        help="scripted foot switch, e.g. '2.0:up,3.5:down' (times in s)",
    )
    keys = saf.add_mutually_exclusive_group()
    keys.add_argument(
        "--keys",
        dest="keys",
        action="store_true",
        default=None,
        help="terminal toggles: f = foot switch, k = kill, q = quit (each then Enter); "
        "default on when stdin is a terminal",
    )
    keys.add_argument("--no-keys", dest="keys", action="store_false", help="no terminal toggles")
    app.add_shell_arguments(
        p,
        seconds_default=10.0,
        realtime_default=DEFAULT_RT_PRIORITY,
        realtime_what="the control loop",
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run haptic-pc with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    # A real-time loop must not share its core with BLAS worker threads (the
    # simulation's matrix exponentials): one thread each, before numpy loads.
    pin_blas_threads()
    argv = list(sys.argv[1:] if argv is None else argv)

    def body(args: argparse.Namespace, log: logging.Logger, signals: app.StopSignals) -> int:
        if args.rendering == "local" and (args.mechanism is not None or args.fingers != 1):
            log.error(  # the K and B announcements travel with one finger's class only
                "--rendering local renders one finger: not with --fingers > 1 or --mechanism"
            )
            return app.ExitCode.CONFIG
        if args.mechanism is not None or args.joint_fault is not None or args.brake:
            from .mechanism_cli import run_mechanism

            return run_mechanism(args, log, signals, explicit_flags(build_parser(), argv))
        return _run(args, log, signals)

    return app.run_program(build_parser(), argv, "haptic_pc", body)


def explicit_flags(parser: argparse.ArgumentParser, argv: Sequence[str]) -> set[str]:
    """The destinations ``argv`` sets itself (not by a default); ``parser`` is spent."""
    unset = object()  # not a string: argparse converts string defaults with the flag's type
    for action in parser._actions:
        action.default = None if isinstance(action, argparse._AppendAction) else unset
    parser.set_defaults(**{a.dest: a.default for a in parser._actions})
    try:
        ns = parser.parse_known_args(argv)[0]
    except SystemExit:  # pragma: no cover - argv parsed once already
        return set()
    return {k for k, v in vars(ns).items() if v is not unset and v is not None}


def operator_params(operator: str, pairs: Sequence[tuple[str, str]]) -> dict[str, float | int]:
    """--operator-param KEY=VALUE pairs checked against the script's stated ranges."""
    from simulation.operator import SCRIPTS, check_params

    from .simulated import OPERATOR_ALIASES

    name = OPERATOR_ALIASES.get(operator, operator)
    if name not in SCRIPTS:
        known = sorted(set(OPERATOR_ALIASES) | set(SCRIPTS))
        raise ValueError(f"--operator {operator!r}: unknown; known: {', '.join(known)}")
    return check_params(name, dict(pairs), where="--operator-param ")


def build_controller(args: argparse.Namespace):
    from .controllers import make_controller

    name = args.controller or "decaff-a"
    rendering = getattr(args, "rendering", "display")
    if rendering == "local" and name != "decaff-a":
        raise ValueError(f"--rendering local is DECAFF-A's (--controller decaff-a), not {name}'s")
    if name == "decaff-a":
        a_star = DEVICE.alpha_star_a_deg if args.alpha_star is None else args.alpha_star
        if rendering == "local":  # the guard's loop: this run's control rate
            return make_controller(
                "decaff-a-local",
                alpha_star_deg=a_star,
                alpha_max_deg=args.alpha_max,
                control_period_s=1.0 / args.rate,
            )
        return make_controller(name, alpha_star_deg=a_star, alpha_max_deg=args.alpha_max)
    if name == "decaff-b":
        a_star = DEVICE.alpha_star_b_deg if args.alpha_star is None else args.alpha_star
        return make_controller(
            name,
            alpha_star_deg=a_star,
            alpha_max_deg=args.alpha_max,
            half_sample_correction=not args.no_half_sample_correction,
            zone_rule=args.zone,
        )
    if name == "braking-pulse":
        return make_controller(
            name, lead_deg=args.lead, k_pulse_n_per_m=args.k_pulse, k_v_n_s_per_m=args.k_v
        )
    return make_controller(name, lead_deg=args.lead)


def _hand_problem(args: argparse.Namespace) -> str:
    """Why the hand flags do not fit the rest of the command line ("" when they do)."""
    n = args.fingers
    checks = (("--finger-param", args.finger_param), ("--sensor-fault", args.sensor_fault))
    for flag, items in checks:
        bad = sorted({i for i, _ in items if i >= n})
        if bad:
            return f"{flag}: finger {bad[0] + 1} does not exist with --fingers {n} (fingers 1..{n})"
    if args.sensor_fault and args.device != "simulated":
        return "--sensor-fault needs the simulated device"
    if args.sensor_fault and n == 1:
        # (it was taken and ignored: the one-finger device has no sensor hooks)
        return "--sensor-fault is a test of channel isolation: it needs --fingers 2..5"
    for i, rest in args.sensor_fault:
        try:
            _sensor_fault(i, rest)
        except ValueError as exc:
            return str(exc)
    if n == 1:
        return ""
    if args.device != "simulated":
        return (
            f"--fingers {n}: the {args.device!r} device drives one finger; several fingers "
            "need --device simulated"
        )
    if args.scene:
        return f"--fingers {n}: a --scene describes one finger; use --operator instead"
    if args.calibrate in ("interactive", "nominal"):
        return (
            f"--fingers {n}: --calibrate {args.calibrate} is one finger's; the simulated "
            "hand is calibrated scripted (or --calibration FILE, used for every finger)"
        )
    return ""


def _open_hand(args: argparse.Namespace, options: dict[str, object]):
    """The simulated hand: --operator for every finger, finger i's --finger-param over
    it, started i * --finger-stagger later, --sensor-fault hooks."""
    from simulation.hand_device import staggered_hand

    from .simulated import make_operator

    base = dict(options["operator_params"])  # type: ignore[arg-type]
    scripts = []
    for i in range(args.fingers):
        mine = [kv for f, kv in args.finger_param if f == i]
        pairs = [_key_value(kv) for kv in mine]
        params = {**base, **operator_params(args.operator, pairs)} if pairs else base
        scripts.append(make_operator(args.operator, **params))
    hooks: list[list] = [[] for _ in range(args.fingers)]
    for i, rest in args.sensor_fault:
        hooks[i].append(_pot_fault(*_sensor_fault(i, rest)))
    world = {k: v for k, v in options.items() if k == "slew_limit_m_per_s"}
    return staggered_hand(scripts, stagger_s=args.finger_stagger, sensor_hooks=hooks, **world)


#: The time of a --sensor-fault, s.
FLAG_RANGES_FAULT = Range(0, 3600, "s")


#: What a --sensor-fault KIND makes the bend pot read, V.
SENSOR_FAULT_VOLTS = {"rail": 6.0, "nan": math.nan, "low": -1.0}


def _sensor_fault(i: int, rest: str) -> tuple[float, str]:
    """``T[:KIND]`` of finger ``i``'s --sensor-fault: (from s, kind). Raises ValueError."""
    t_text, _, kind = rest.partition(":")
    kind = kind.strip().lower() or "rail"
    if kind not in SENSOR_FAULT_VOLTS:
        raise ValueError(
            f"--sensor-fault {i + 1}:{rest}: unknown kind {kind!r}; known: "
            + ", ".join(SENSOR_FAULT_VOLTS)
        )
    return FLAG_RANGES_FAULT.check(f"--sensor-fault {i + 1}:T", t_text), kind


def _pot_fault(from_s: float, kind: str = "rail"):
    """A sensor hook: the bend pot (channel 0) reads ``SENSOR_FAULT_VOLTS[kind]`` from
    ``from_s`` on."""
    bad = SENSOR_FAULT_VOLTS[kind]

    def hook(volts: float, channel: int, t_s: float) -> float:
        return bad if channel == 0 and t_s >= from_s else volts

    return hook


def _await_fingers(endpoint, fingers: int) -> list:
    """After the handshake: wait until vr-pc answered the offer of ``fingers``.

    Returns the other events. Raises HandshakeRefused on a refusal (its reason names
    what to start instead) or when the display left the offer unanswered (it predates
    frames); HandshakeTimeout if nothing is settled in twice the coding window.
    """
    import time

    from protocol import FingersAgreed, LinkError
    from shared.endpoint import HandshakeRefused, HandshakeTimeout

    c = endpoint.connection
    others: list = []
    end = time.monotonic() + 2 * c.coding_window_s + 0.5
    while time.monotonic() < end:
        for ev in endpoint.poll(0.02):
            if isinstance(ev, LinkError):
                raise HandshakeRefused(ev.reason)
            if isinstance(ev, FingersAgreed):
                if ev.fingers != fingers:
                    raise HandshakeRefused(
                        f"{ev.message}; this haptic-pc drives {fingers} fingers: start a "
                        f"vr-pc that shows {fingers}, or haptic-pc with --fingers 1"
                    )
                return others
            others.append(ev)
        if c.fingers_settled:
            if c.fingers != fingers:  # pragma: no cover - FingersAgreed says so first
                raise HandshakeRefused(f"vr-pc agreed {c.fingers} fingers, not {fingers}")
            return others
    raise HandshakeTimeout(f"vr-pc did not answer the offer of {fingers} fingers")


def _run(args: argparse.Namespace, log: logging.Logger, signals: app.StopSignals) -> int:
    import protocol
    from shared.device import DeviceError
    from shared.endpoint import Endpoint, HandshakeRefused, HandshakeTimeout
    from shared.link import LinkLost, PortUnavailable, open_link

    from .backends import open_device
    from .calibration import (
        Calibration,
        CalibrationError,
        calibrate_interactive,
        load_calibration,
        save_calibration,
    )
    from .core import CoreConfig, HapticCore, exchange_every_for
    from .cycle_log import CycleLog
    from .loop import (
        InputOverrides,
        KeyboardControl,
        RealTimeLoop,
        parse_foot_switch_script,
    )
    from .pwm import make_modulator
    from .run_metadata import run_metadata, write_run_metadata
    from .safety import SafetyConfig

    # -- configuration (all errors here are the user's: exit 2) ------------------
    if args.alpha_star is not None and args.alpha_star > args.alpha_max:
        log.error(
            f"--alpha-star {args.alpha_star:g} is above --alpha-max "
            f"{args.alpha_max:g}: alpha* must be at most the free lead",
        )
        return app.ExitCode.CONFIG
    try:
        controller = build_controller(args)
        if getattr(controller, "coding", None) == "local":
            # the stability guard's numerics (scipy, the plant's matrix exponentials) loaded
            # before the 1 kHz loop starts: in the loop a new surface then costs ~1-3 ms once
            from shared.render_guard import guard

            guard(0.0, 0.0, controller.control_period_s, velocity_window=controller.velocity_window)
        every = (
            args.exchange_every
            if args.exchange_every is not None
            else exchange_every_for(args.rate, args.exchange_hz or 29.0)
        )
        safety = SafetyConfig(
            watchdog_s=args.watchdog,
            retract_s=args.retract,
            ramp_s=args.ramp,
            max_duty=args.max_force_percent / 100.0,
            alpha_max_deg=args.alpha_max,
        )
        config = CoreConfig(rate_hz=args.rate, exchange_every=every, safety=safety)
        foot_script = parse_foot_switch_script(args.foot_switch, app.run_seconds(args))
    except ValueError as exc:
        log.error("%s", exc)
        return app.ExitCode.CONFIG
    if safety.watchdog_s < 2 * config.exchange_period_s:
        log.warning(
            f"the watchdog ({safety.watchdog_s:g} s) is shorter than two exchange "
            f"periods ({2 * config.exchange_period_s:.3f} s): it may trip on a healthy link",
        )

    # -- device ----------------------------------------------------------------
    fingers = args.fingers
    problem = _hand_problem(args)
    if problem:
        log.error("%s", problem)
        return app.ExitCode.CONFIG
    options: dict[str, object] = {}
    if args.device == "simulated":
        try:
            op_params = operator_params(args.operator, args.operator_param)
        except ValueError as exc:
            log.error("%s", exc)
            return app.ExitCode.CONFIG
        options = {"operator": args.operator, "operator_params": op_params}
        if args.scene:
            # the scene file names its own effects; a bare name is a bundled scene
            options["scene"] = resolve_scene(args.scene)
        elif args.drum_slew > 0:
            from simulation.params import FingerParams, deg_to_m

            # deg/s at the finger -> m/s at the fingertip of the simulated finger
            options["slew_limit_m_per_s"] = deg_to_m(args.drum_slew, FingerParams().radius_m)
    elif args.device == "replay":
        if not args.replay_log:
            log.error("--device replay needs --replay-log FILE")
            return app.ExitCode.CONFIG
        options = {"path": args.replay_log}
    elif args.device == "firmata":
        if not args.board:
            log.error("--device firmata needs --board PORT")
            return app.ExitCode.CONFIG
        options = {
            "board": args.board,
            "pin_map": args.pin_map,
            "baud": args.board_baud,
            "loop_rate_hz": args.rate,
        }
    try:
        if fingers > 1:
            device = _open_hand(args, options)
        else:
            device = open_device(args.device, **options)
    except ValueError as exc:  # a hand's per-finger operator parameter
        log.error("%s", exc)
        return app.ExitCode.CONFIG
    except DeviceError as exc:
        log.error("%s", exc)
        # a bad scene file, operator parameter or log path is a configuration error
        if isinstance(exc.__cause__, (ValueError, TypeError, OSError)):
            return app.ExitCode.CONFIG
        known = args.device in ("simulated", "replay", "firmata")
        return app.ExitCode.DEVICE if known else app.ExitCode.CONFIG
    if getattr(device, "summary", None):
        log.info(f"device: {device.summary}")

    with device:
        # -- calibration -----------------------------------------------------------
        try:
            if args.calibration:
                cal = load_calibration(args.calibration)
                log.info(f"calibration loaded from {args.calibration}")
            else:
                how = args.calibrate or ("scripted" if args.device == "simulated" else None)
                if how is None:
                    log.error(
                        f"the {args.device!r} device needs --calibration FILE "
                        "(or --calibrate interactive / nominal)",
                    )
                    return app.ExitCode.CONFIG
                if how == "scripted":
                    if args.device != "simulated":
                        log.error("--calibrate scripted needs the simulated device")
                        return app.ExitCode.CONFIG
                    from .simulated import simulated_calibration

                    log.info("calibrating with the simulated operator (scripted) ...")
                    cal = simulated_calibration()
                elif how == "interactive":
                    cal = calibrate_interactive(device)
                else:
                    cal = Calibration.nominal(device.servo_min_v, device.servo_max_v)
                    log.warning("nominal calibration (linear pots), not measured")
            if args.save_calibration:
                save_calibration(cal, args.save_calibration)
        except CalibrationError as exc:
            log.error(f"calibration refused: {exc}")
            return app.ExitCode.CONFIG

        if fingers == 1:
            core = HapticCore(
                cal,
                controller,
                pwm=make_modulator(args.pwm),
                config=config,
                servo_min_v=device.servo_min_v,
                servo_max_v=device.servo_max_v,
            )
        else:
            from .hand import HandCore

            # one channel per finger: its own controller, PWM, safety and calibration
            # (the simulated fingers are identical hardware: the calibration recorded
            # once is each finger's own copy)
            core = HandCore(
                [
                    HapticCore(
                        copy.deepcopy(cal),
                        controller if i == 0 else build_controller(args),
                        pwm=make_modulator(args.pwm),
                        config=config,
                        servo_min_v=device.servo_min_v[i],
                        servo_max_v=device.servo_max_v[i],
                    )
                    for i in range(fingers)
                ]
            )

        # -- link ------------------------------------------------------------------
        try:
            link = open_link(args.port, args.baud, pace=args.pace)
        except PortUnavailable as exc:
            log.error("%s", exc)
            return app.ExitCode.PORT
        with link:
            period_ms = controller.announced_period_ms(every / args.rate)
            if period_ms is not None:
                log.info(
                    "announcing the exchange period, %d ms (DECAFF-B's zone braking term)",
                    period_ms,
                )
            endpoint = Endpoint(
                link,
                protocol.HapticConnection(
                    coding=controller.needs_coding,
                    watchdog_s=safety.watchdog_s,
                    fingers=fingers,
                    exchange_period_ms=period_ms,
                ),
            )
            print(
                app.ready_line(
                    "haptic_pc",
                    args.port,
                    controller=controller.name,
                    rate_hz=args.rate,
                    exchange_every=every,
                    exchange_hz=f"{args.rate / every:.2f}",
                    device=device.name,
                    **({"fingers": fingers} if fingers > 1 else {}),
                ),
                flush=True,
            )
            try:
                early = endpoint.initiate_handshake(args.handshake_timeout)
                if fingers > 1:
                    early += _await_fingers(endpoint, fingers)
            except (HandshakeTimeout, HandshakeRefused) as exc:
                log.error("%s", exc)
                return app.ExitCode.HANDSHAKE
            except LinkLost as exc:
                log.error("link lost during the handshake: %s", exc)
                return app.ExitCode.LINK_LOST
            coding = controller.needs_coding or "either coding"
            answer = (
                "vr-pc follows it"
                if endpoint.connection.coding_accepted
                else "vr-pc did not answer the coding announcement"
            )
            log.info("handshake done on %s (coding %s: %s)", args.port, coding, answer)
            if fingers > 1:
                log.info("vr-pc accepts %d fingers: framed exchange", fingers)
            del early  # commands before the loop started are stale

            if not args.log:
                cycle_log = None
            elif fingers == 1:
                cycle_log = CycleLog(args.log)
            else:
                from .hand_log import HandCycleLog

                cycle_log = HandCycleLog(args.log, fingers)
            if cycle_log is not None:
                try:
                    meta = run_metadata(
                        controller=controller.name,
                        rate_hz=args.rate,
                        exchange_every=every,
                        device=device.name,
                        port=args.port,
                        operator=args.operator if args.device == "simulated" else None,
                        operator_params=options.get("operator_params"),  # type: ignore
                        scene=options.get("scene"),  # type: ignore
                    )
                    if fingers > 1:
                        meta.update(
                            fingers=fingers,
                            finger_stagger_s=args.finger_stagger,
                            finger_params=[f"{i + 1}:{kv}" for i, kv in args.finger_param],
                            log_layout="hand: t_s, foot_switch, kill, then finger{i}_*, i = 1..N",
                        )
                    write_run_metadata(args.log, meta)
                except OSError as exc:
                    log.warning("--log: run metadata not written: %s", exc)
            if fingers > 1:
                from .hand_loop import HandLoop

                loop_class = HandLoop
            else:
                loop_class = RealTimeLoop
            loop = loop_class(
                core,
                device,
                endpoint,
                seconds=app.run_seconds(args),
                log=cycle_log,
                overrides=InputOverrides(foot_switch_script=foot_script),
                report_every_s=args.report_every,
                say=log.info,
            )
            log.info("scheduling: %s", app.request_realtime_priority(args.realtime))
            signals.on_stop(lambda name: loop.request_stop(f"stopped by {name}"))
            use_keys = args.keys if args.keys is not None else sys.stdin.isatty()
            if use_keys:
                KeyboardControl(loop).start()
                log.info("%s", KeyboardControl.HELP)
            try:
                outcome = loop.run()
            finally:
                if cycle_log is not None:
                    cycle_log.close()
            if outcome.exit_code == app.ExitCode.OK:
                try:
                    endpoint.send(int(protocol.StatusCode.STOP))
                except LinkLost:
                    pass
            log.info("%s: %s", outcome.reason, outcome.stats.summary())
            stats = outcome.stats.to_dict()
            stats.update(reason=outcome.reason, exit_code=int(outcome.exit_code))
            st = endpoint.stats
            stats["invalid_bytes"] = st.invalid
            stats["link"] = {
                "replies": st.replies,
                "stale_replies": st.stale_replies,
                "unpaired_replies": st.unpaired_replies,
                "deferred_bytes": st.deferred_bytes,
                "deferred_cycles": st.deferred_calls,
                "stop_runs": st.stop_runs,
                "silences": st.silences,
                "stray_hello": st.stray_hellos,
                "overrun_bytes": st.overrun_bytes,
                "overruns": st.overruns,
            }
            if fingers > 1:
                stats["fingers"] = fingers
                stats["link"].update(
                    frames_sent=st.frames_sent,
                    frames_received=st.frames_received,
                    frames_lost=st.frames_lost,
                    announcement_frames=st.announcement_frames,
                )
                stats["finger_channels"] = [
                    {
                        "finger": i + 1,
                        "rejected_commands": c.rejected_commands,
                        "last_mode": (
                            outcome.last.fingers[i].mode.value if outcome.last else None
                        ),
                    }
                    for i, c in enumerate(core.cores)
                ]
            rendering = getattr(controller, "rendering", None)
            if getattr(controller, "coding", None) == "local":
                stats["rendering"] = {
                    **(rendering.as_dict() if rendering is not None else {}),
                    "checks": controller.checks,
                    "disagreements": controller.disagreements,
                }
            app.report_stats(stats, args.stats_json, log)
            return outcome.exit_code


if __name__ == "__main__":
    sys.exit(main())
