"""``haptic-pc --mechanism M``: the live mechanism, device side.

Rules of this module: the command line's mechanism mode only (the finger's is
:mod:`haptic_pc.cli`, whose shell, link flags, exit codes and ``READY`` /
``STATS`` lines this mode shares). It checks the flags, loads the scene,
builds the simulated device (:mod:`simulation.mechanisms.device`) and the
core (:mod:`haptic_pc.mechanism_core`), shakes hands offering the mechanism
(``HapticConnection(mechanism=M)``: frames of two slots a joint) and runs
:class:`~haptic_pc.mechanism_loop.MechanismLoop`.

What comes from where: the mechanism, the plant, its start, the simulated
operator and the ``[control]`` settings from the scene (``--scene FILE``, or
``scenes/multidof_M_wall.toml``); ``--controller``, ``--brake``,
``--exchange-hz`` / ``--exchange-every`` and ``--rate`` override the scene's
when given. Scheduling is normal unless ``--realtime`` is given (a plant
that overruns its cycles keeps the loop from ever sleeping; SCHED_FIFO would
then starve the display's process). Errors of the command line or the scene: one line, exit 2; a
display that refuses the mechanism (it shows fingers or another one) or never
answers: the event's line, exit 6.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import math
import sys

from shared import app
from shared.scene_files import resolve_scene

__all__ = ["FINGER_ONLY", "mechanism_problem", "run_mechanism"]

#: The finger's flags (their destinations), which mean nothing to a mechanism.
FINGER_ONLY = {
    "operator": "--operator",
    "operator_param": "--operator-param",
    "drum_slew": "--drum-slew",
    "finger_stagger": "--finger-stagger",
    "finger_param": "--finger-param",
    "sensor_fault": "--sensor-fault",
    "calibration": "--calibration",
    "calibrate": "--calibrate",
    "save_calibration": "--save-calibration",
    "alpha_star": "--alpha-star",
    "alpha_max": "--alpha-max",
    "zone": "--zone",
    "no_half_sample_correction": "--no-half-sample-correction",
    "lead": "--lead",
    "k_pulse": "--k-pulse",
    "k_v": "--k-v",
    "pwm": "--pwm",
    "replay_log": "--replay-log",
    "board": "--board",
    "pin_map": "--pin-map",
    "board_baud": "--board-baud",
    "ramp": "--ramp",
    "retract": "--retract",
    "max_force_percent": "--max-force-percent",
}
MECHANISM_CONTROLLERS = ("decaff-a", "decaff-b", "traditional")
FAULT_KINDS = ("nan", "inf", "range")


def mechanism_problem(args: argparse.Namespace, explicit: set[str]) -> str:
    """Why the flags do not fit the mechanism mode ("" when they do)."""
    if args.mechanism is None:
        flag = "--joint-fault" if args.joint_fault is not None else "--brake"
        return f"{flag} needs --mechanism (prismatic, revolute, 3p or rrr)"
    m = f"--mechanism {args.mechanism}"
    if args.fingers != 1:
        return f"{m} drives a mechanism, not fingers: drop --fingers {args.fingers}"
    for dest, flag in FINGER_ONLY.items():
        if dest in explicit:
            return (
                f"{m}: {flag} is the finger's; a mechanism takes its operator and control "
                "from --scene"
            )
    if args.device != "simulated":
        return (
            f"{m}: the {args.device!r} device drives a finger; a mechanism needs the "
            "simulated one"
        )
    if args.controller is not None and args.controller not in MECHANISM_CONTROLLERS:
        return (
            f"{m}: --controller {args.controller} is a finger's law; a mechanism takes "
            f"{', '.join(MECHANISM_CONTROLLERS)}"
        )
    return ""


def _joint_fault(text: str, n_joints: int, codes):
    """``J:T[:KIND]`` as a :class:`SensorFault` (joint index 0-based)."""
    from simulation.mechanisms.device import SensorFault

    parts = text.split(":")
    where = f"--joint-fault {text!r}"
    if not 2 <= len(parts) <= 3:
        raise ValueError(f"{where}: expected J:T[:KIND]")
    try:
        j = int(parts[0])
        t = float(parts[1])
    except ValueError:
        raise ValueError(f"{where}: J is a joint 1..{n_joints}, T a time in s") from None
    if not 1 <= j <= n_joints:
        raise ValueError(f"{where}: joint {j} does not exist (joints 1..{n_joints})")
    if not (math.isfinite(t) and 0.0 <= t <= 3600.0):
        raise ValueError(f"{where}: T must be 0..3600 s")
    kind = parts[2].strip().lower() if len(parts) == 3 else "range"
    if kind not in FAULT_KINDS:
        raise ValueError(f"{where}: KIND is one of {', '.join(FAULT_KINDS)}")
    value = {
        "nan": math.nan,
        "inf": math.inf,
        "range": 1.01 * codes[j - 1].position_limit,
    }[kind]
    return SensorFault(j - 1, t, value)


def run_mechanism(
    args: argparse.Namespace,
    log: logging.Logger,
    signals: app.StopSignals,
    explicit: set[str],
) -> int:
    """The mechanism mode's body (see the module docstring); returns the exit code."""
    problem = mechanism_problem(args, explicit)
    if problem:
        log.error("%s", problem)
        return app.ExitCode.CONFIG

    import protocol
    from shared.endpoint import Endpoint, HandshakeRefused, HandshakeTimeout
    from shared.link import LinkLost, PortUnavailable, open_link
    from simulation.mechanisms.device import MechanismDevice
    from simulation.mechanisms.scene import is_multidof, load_multidof
    from simulation.scene import SceneError, read_scene_table

    from .cli import _await_fingers
    from .core import CoreConfig, exchange_every_for
    from .loop import InputOverrides, KeyboardControl, parse_foot_switch_script
    from .mechanism import control_config
    from .mechanism_core import MechanismCore
    from .mechanism_log import MechanismCycleLog
    from .mechanism_loop import MechanismLoop
    from .run_metadata import run_metadata, write_run_metadata
    from .safety import SafetyConfig

    mech = args.mechanism
    scene_arg = args.scene or f"multidof_{mech}_wall"
    path = resolve_scene(scene_arg)
    try:
        if not is_multidof(path):
            read_scene_table(path)  # the file's own error (missing, not TOML), if it has one
            raise SceneError(f"{path}: not a mechanism scene ([scene] names no mechanism)")
        scene = load_multidof(path)
    except SceneError as exc:
        log.error("--scene: %s", exc)
        return app.ExitCode.CONFIG
    if scene.mechanism != mech:
        log.error(
            "--mechanism %s: the scene %s is a %s scene (use --mechanism %s or a %s scene)",
            mech, path, scene.mechanism, scene.mechanism, mech,
        )  # fmt: skip
        return app.ExitCode.CONFIG
    controller = args.controller or scene.loop.controller
    brake = scene.loop.brake if args.brake is None else bool(args.brake)
    if controller == "traditional" and args.brake:
        log.error("--brake: traditional control has no stops to brake (DECAFF-A or DECAFF-B)")
        return app.ExitCode.CONFIG
    brake = brake and controller != "traditional"
    rate = args.rate if "rate" in explicit else scene.loop.control_rate_hz
    every = (
        args.exchange_every
        if args.exchange_every is not None
        else exchange_every_for(rate, args.exchange_hz or scene.loop.exchange_rate_hz)
    )
    codes = protocol.joint_codes(mech)
    try:
        foot_script = parse_foot_switch_script(args.foot_switch, app.run_seconds(args))
        fault = (
            None if args.joint_fault is None else _joint_fault(args.joint_fault, len(codes), codes)
        )
        loop_cfg = dataclasses.replace(
            scene.loop,
            controller=controller,
            brake=brake,
            control_rate_hz=rate,
            exchange_rate_hz=rate / every,
        )
        scene = dataclasses.replace(scene, loop=loop_cfg)
        safety = SafetyConfig(watchdog_s=args.watchdog)
        config = CoreConfig(rate_hz=rate, exchange_every=every, safety=safety)
        control = control_config(loop_cfg)
    except ValueError as exc:
        log.error("%s", exc)
        return app.ExitCode.CONFIG
    geometry = scene.geometry
    # a plant slower than real time runs in slow motion: one control period a cycle
    device = MechanismDevice(scene.build_plant(), geometry, fault, max_advance_s=1.0 / rate)
    core = MechanismCore(mech, control, device.faces, geometry, config)
    log.info(
        "mechanism %s (%d joints), %s%s, S = %.2f Hz, scene %s",
        mech, len(codes), controller, " + brake" if brake else "", rate / every, path,
    )  # fmt: skip

    try:
        link = open_link(args.port, args.baud, pace=args.pace)
    except PortUnavailable as exc:
        log.error("%s", exc)
        return app.ExitCode.PORT
    with link:
        coding = None if controller == "traditional" else controller
        endpoint = Endpoint(
            link,
            protocol.HapticConnection(
                coding=coding, watchdog_s=safety.watchdog_s, mechanism=mech
            ),
        )
        print(
            app.ready_line(
                "haptic_pc",
                args.port,
                controller=controller,
                rate_hz=rate,
                exchange_every=every,
                exchange_hz=f"{rate / every:.2f}",
                device=device.name,
                mechanism=mech,
            ),
            flush=True,
        )
        slots = 2 * len(codes)
        try:
            endpoint.initiate_handshake(args.handshake_timeout)
            _await_fingers(endpoint, slots)
        except (HandshakeTimeout, HandshakeRefused) as exc:
            log.error("%s", exc)
            return app.ExitCode.HANDSHAKE
        except LinkLost as exc:
            log.error("link lost during the handshake: %s", exc)
            return app.ExitCode.LINK_LOST
        log.info("vr-pc accepts the %s mechanism: framed exchange, %d slots", mech, slots)

        cycle_log = None
        if args.log:
            cycle_log = MechanismCycleLog(args.log, len(codes))
            try:
                meta = run_metadata(
                    controller=controller,
                    rate_hz=rate,
                    exchange_every=every,
                    device=device.name,
                    port=args.port,
                    operator=None,
                    operator_params=None,
                    scene=None,
                )
                meta.update(
                    mechanism=mech,
                    brake=brake,
                    scene_file=str(path),
                    log_layout="mechanism: see haptic_pc.mechanism_log",
                )
                write_run_metadata(args.log, meta)
            except OSError as exc:
                log.warning("--log: run metadata not written: %s", exc)
        loop = MechanismLoop(
            core,
            device,
            endpoint,
            seconds=app.run_seconds(args),
            log=cycle_log,
            overrides=InputOverrides(foot_switch_script=foot_script),
            report_every_s=args.report_every,
            say=log.info,
        )
        # normal scheduling unless --realtime is given: a simulated plant slower than real
        # time keeps the loop busy without sleeping, and a SCHED_FIFO loop that never sleeps
        # starves the display and socat on a two-core machine (measured: replies 0.25 s late)
        priority = args.realtime if "realtime" in explicit else None
        log.info("scheduling: %s", app.request_realtime_priority(priority))
        signals.on_stop(lambda name: loop.request_stop(f"stopped by {name}"))
        use_keys = args.keys if args.keys is not None else sys.stdin.isatty()
        if use_keys:
            KeyboardControl(loop).start()
            log.info("%s", KeyboardControl.HELP)
        # the sender thread must get the GIL promptly: a plant that computes for a whole
        # cycle would otherwise hold a report frame back by the 5 ms default switch
        # interval (measured on the RRR arm: a median of 10 cycles from report to reply)
        switch = sys.getswitchinterval()
        sys.setswitchinterval(2e-4)
        try:
            outcome = loop.run()
        finally:
            sys.setswitchinterval(switch)
            if cycle_log is not None:
                cycle_log.close()
        if outcome.exit_code == app.ExitCode.OK:
            try:
                endpoint.send(int(protocol.StatusCode.STOP))
            except LinkLost:
                pass
        log.info("%s: %s", outcome.reason, outcome.stats.summary())
        stats = outcome.stats.to_dict()
        st = endpoint.stats
        stats.update(
            reason=outcome.reason,
            exit_code=int(outcome.exit_code),
            mechanism=mech,
            joints=len(codes),
            controller=controller,
            brake=brake,
            exchange_hz=rate / every,
            exchanges=core.exchanges,
            frames_sent=st.frames_sent,
            mode_frames=core.mode_frames,
            replies=st.replies,
            replies_applied=core.replies_applied,
            invalid_bytes=st.invalid,
            unexpected_slots=core.unexpected_slots,
            rejected_commands=core.rejected_commands,
            loop_misses=outcome.stats.missed,
            safe_reason=core.first_safe_reason or None,
            simulated_s=device.plant.t_s,
            device_lag_s=device.lag_s,
        )
        stats["link"] = {
            "replies": st.replies,
            "stale_replies": st.stale_replies,
            "unpaired_replies": st.unpaired_replies,
            "frames_sent": st.frames_sent,
            "frames_received": st.frames_received,
            "frames_lost": st.frames_lost,
            "announcement_frames": st.announcement_frames,
            "deferred_bytes": st.deferred_bytes,
            "stop_runs": st.stop_runs,
            "silences": st.silences,
        }
        app.report_stats(stats, args.stats_json, log)
        return outcome.exit_code
