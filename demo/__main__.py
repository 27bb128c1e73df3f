"""``./run demo``: haptic_pc and vr_pc over a virtual null-modem cable, then a summary.

For each controller run:

1. ``tools/socat_pair.sh`` creates a pty pair (the cable);
2. ``vr-pc`` starts on one end: a window when there is a display, otherwise
   headless EGL with a PNG snapshot every 2 s in the output folder;
3. ``haptic-pc`` starts on the other end with the simulated device and a
   scripted operator making repeated grasps (DECAFF-A by default), logging
   every cycle to CSV;
4. every row of that log is read as it grows: a line per press (peak finger
   angle, drum, modes, peak force; ``demo.readout``) and, on a terminal, a
   live status line drawn over itself;
5. at the end (``--seconds`` elapsed, or Ctrl-C) both programs are stopped
   cleanly and the summary is printed and written as JSON.

``--compare`` runs DECAFF-A, DECAFF-B and traditional one after another on
the same surface and prints them side by side.

``--fingers N`` (2..5) runs a hand over the same one cable: haptic-pc drives N
finger channels in frames, each finger tapping its own surface of the grasped
object (``--surfaces``, default ``--surface`` for all), finger i started
``(i - 1) * --finger-stagger`` s after finger 1; the readout names the finger of each
press, and the summary gains ``fingers`` (per finger: ``contact_error_deg``,
``max_penetration_deg``, ``oscillation_deg``, ...) while its existing keys
describe the whole hand (the worst finger for each error). The display end is
vr-pc when it speaks frames (``vr-pc --fingers``), otherwise
``shared.framed_peer``'s display role (frames answered, no contact model: the
figures then describe the link, not a grasp), which the summary says in
``display``.

``--mechanism prismatic|revolute|3p|rrr`` runs a multi-DOF device instead
(:mod:`demo.mechanism`): the scene's rigid wall (or ``--scene``), the tip's
figures in mm.

``--robot`` runs tele-operation instead (:mod:`demo.robot`): robot-pc, the MuJoCo slave
robot, as the display side, over a socat pair or loopback TCP (``--link tcp``).
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from demo.checks import DEMO_RANGES, check_demo_args, range_type
from demo.hand import finger_surfaces, finger_view, hand_operator_args, hand_summary
from demo.mechanism import MechanismRunMixin, default_scene, format_mechanism_table
from demo.processes import spawn_logged, stop_all, wait_line
from demo.readout import (
    CLEAR_LINE,
    LogFollower,
    PressTracker,
    format_press,
    status_line,
    summary_table,
    terminal_width,
)
from demo.rendering import (
    RENDERINGS,
    operator_press_deg,
    rendering_summary,
    uses_local_rendering,
)
from demo.robot import add_robot_arguments
from demo.summary import find_presses, read_cycle_log, summarize_presses, write_summary
from haptic_pc.controllers import CONTROLLER_NAMES
from haptic_pc.run_metadata import metadata_path, update_run_metadata
from shared.ranges import OneLineParser

HERE = Path(__file__).resolve().parent
SOCAT_PAIR = HERE / "socat_pair.sh"  # shipped with the package
SOCAT_MISSING = "socat is not installed (the virtual cable): apt-get install socat"
BIN = Path(sys.executable).parent
CONTROLLERS = CONTROLLER_NAMES
COMPARE = ("decaff-a", "decaff-b", "traditional")


class DemoError(RuntimeError):
    pass


class DefaultOnceFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Each flag's default once: appended only where the help does not say it
    already, and never for a flag that has none (None, False)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text or action.default in (None, False, argparse.SUPPRESS):
            return text
        return super()._get_help_string(action)


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="./run demo",
        description=(
            "The DECAFF system end to end: haptic-pc (simulated device, scripted operator) "
            "and vr-pc over a socat pty pair, with a live readout and a summary."
        ),
        formatter_class=DefaultOnceFormatter,
    )
    p.add_argument("--controller", choices=CONTROLLERS, default="decaff-a")
    p.add_argument("--compare", action="store_true", help="run " + ", ".join(COMPARE) + " in turn")
    def num(flag: str, default: float, text: str) -> None:
        stated = DEMO_RANGES[flag].describe().replace("%", "%%")
        p.add_argument(flag, type=range_type(flag), default=default, help=f"{text} ({stated})")

    num("--seconds", 10.0, "per run; 0 = until Ctrl-C")
    num("--surface", 60.0, "surface position, deg")
    num("--stiffness", 7142.0, "K, N/m")
    num("--damping", 650.0, "B, N s/m")
    num("--exchange-hz", 29.0, "exchange rate S, Hz")
    p.add_argument(
        "--rendering",
        choices=RENDERINGS,
        default="local",
        help="DECAFF-A with one finger: local = haptic-pc renders a soft surface at its own "
        "loop from the K and B vr-pc announces (behind a stability guard); display = the "
        "source's law, vr-pc's force code once an exchange (docs/local_rendering.md)",
    )
    p.add_argument(
        "--operator",
        default="tap",
        help="operator script (see haptic-pc --help); the default 'tap' makes repeated "
        "grasps: rest 30 deg before the surface, press to 15 deg past it, 1.5 per second",
    )
    p.add_argument(
        "--operator-param",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="operator script parameter, passed to haptic-pc",
    )
    p.add_argument("--pace", action="store_true", help="model the 9600-baud wire time")
    p.add_argument(
        "--fingers",
        type=range_type("--fingers"),
        default=1,
        help="fingers of the hand, 1..5 (2..5 travel in frames over the one cable; 1 is "
        "today's demo exactly)",
    )
    p.add_argument(
        "--surfaces",
        metavar="DEG,DEG,...",
        help="--fingers N: each finger's surface on the grasped object, deg (default: "
        "--surface for every finger)",
    )
    p.add_argument(
        "--object",
        metavar="SHAPE:R_MM[@X,Y]",
        help="--fingers N: the grasped object (vr-pc's --object: cylinder or sphere, radius "
        "mm, centre mm); each finger's surface is where it first touches it, as vr-pc "
        "reports in its READY line (instead of --surfaces)",
    )
    p.add_argument(
        "--finger-stagger",
        type=range_type("--finger-stagger"),
        default=0.1,
        help="--fingers N: finger i starts its taps (i - 1) * S seconds after finger 1",
    )
    p.add_argument(
        "--device",
        choices=("simulated", "firmata"),
        default="simulated",
        help="simulated: the simulated device inside haptic-pc; firmata: an emulated Arduino "
        "(StandardFirmata) on a second socat pair, the simulated rig behind its pins",
    )
    p.add_argument(
        "--board-baud",
        type=range_type("--board-baud"),
        default=115200,
        help="--device firmata: the board's serial rate (paced: the wire time is modelled)",
    )
    p.add_argument(
        "--display",
        choices=("auto", "window", "headless"),
        default="auto",
        help="auto: a window if $DISPLAY is set, else headless with PNG snapshots",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("out") / "demo",
        help="output base folder (relative to the current folder): each run gets a "
        "timestamped folder in it, and BASE/latest links to the newest",
    )
    mech = p.add_argument_group("a multi-DOF device (instead of a finger)")
    mech.add_argument(
        "--mechanism",
        choices=("prismatic", "revolute", "3p", "rrr"),
        help="run this mechanism: haptic-pc and vr-pc --mechanism over the cable, two frame "
        "slots a joint; the summary's tip figures are in mm",
    )
    mech.add_argument(
        "--scene",
        metavar="FILE",
        help="--mechanism: the multi-DOF scene both programs read (a scenes/multidof_*.toml "
        "file or its name; default: the mechanism's rigid wall, multidof_<M>_wall)",
    )
    mech.add_argument(
        "--brake", action="store_true", help="--mechanism: DECAFF-A/-B with the brake"
    )
    add_robot_arguments(p)
    p.add_argument("--summary", type=Path, help="write the summary JSON here")
    p.add_argument("--quiet", action="store_true", help="no live readout")
    return p


def operator_params(args: argparse.Namespace) -> list[str]:
    """The operator parameters: the user's, or for the default repeated grasps, ones that
    fit the surface and the run length."""
    if args.operator in ("hold", "press_and_hold"):  # the run's surface, not the script's 60
        given = {kv.partition("=")[0].strip() for kv in args.operator_param}
        return [*args.operator_param] + (
            [] if "surface_deg" in given else [f"surface_deg={args.surface:g}"]
        )
    if args.operator_param or args.operator not in ("tap", "tapping"):
        return list(args.operator_param)
    rate = 1.5
    taps = 100000 if args.seconds == 0 else max(1, math.ceil(args.seconds * rate))
    return [
        f"rest_deg={max(0.0, args.surface - 30.0):g}",
        f"press_deg={min(180.0, args.surface + 15.0):g}",
        f"rate_hz={rate:g}",
        f"taps={taps}",
    ]


def _params_dict(pairs: list[str]) -> dict[str, float]:
    """``KEY=VALUE`` operator parameters as numbers (ones that are not numbers left out)."""
    out: dict[str, float] = {}
    for kv in pairs:
        key, _, value = kv.partition("=")
        try:
            out[key.strip()] = float(value)
        except ValueError:
            pass
    return out


class Run(MechanismRunMixin):
    """One controller's run: socat, vr-pc and haptic-pc, and their files."""

    def __init__(self, args: argparse.Namespace, controller: str, out: Path) -> None:
        self.args = args
        self.controller = controller
        self.out = out
        self.tmp = Path(tempfile.mkdtemp(prefix="decaff-demo-"))
        self.procs: list[subprocess.Popen] = []
        self.log_path = out / f"haptic_{controller}.csv"
        self.vr_stats = out / f"vr_stats_{controller}.json"
        self.screenshot = out / f"vr_{controller}.png"
        self.plot_path = out / f"plot_{controller}.png"
        self.plot_note: str | None = None
        self.fingers = args.fingers
        self.surfaces = args.finger_surfaces
        self.display_kind = "vr-pc"
        self.scene = getattr(args, "scene", None)  # --mechanism: the loaded scene

    def _spawn(self, cmd: list[str], name: str, stdout=subprocess.PIPE) -> subprocess.Popen:
        return spawn_logged(cmd, self.out / f"{name}_{self.controller}.log", self.procs, stdout)

    @staticmethod
    def _wait_line(proc: subprocess.Popen, prefix: str, what: str, timeout_s: float = 30) -> str:
        return wait_line(proc, prefix, what, DemoError, timeout_s)

    def start(self) -> None:
        a, b = str(self.tmp / "vr_pc.tty"), str(self.tmp / "haptic_pc.tty")
        if shutil.which("socat") is None:
            raise DemoError(SOCAT_MISSING)
        socat = self._spawn(["bash", str(SOCAT_PAIR), a, b], "socat")
        self._wait_line(socat, "PAIR ", "the socat pair")
        args = self.args
        if args.mechanism:
            window = args.display == "window" or (
                args.display == "auto" and bool(os.environ.get("DISPLAY"))
            )
            vr_args, haptic_args = self.mechanism_commands(a, b, window)
            self.vr = self._spawn([str(BIN / "vr-pc"), *vr_args], "vr_pc")
            self.vr_ready = self._wait_line(self.vr, "READY", "vr-pc")
            self.haptic = self._spawn([str(BIN / "haptic-pc"), *haptic_args], "haptic_pc")
            self.haptic_ready = self._wait_line(self.haptic, "READY", "haptic-pc")
            return
        coding = "decaff-b" if self.controller == "decaff-b" else "decaff-a"
        self.local = uses_local_rendering(
            args.rendering, self.controller, self.fingers, getattr(args, "mechanism", None)
        )
        if self.local:
            coding = "local"
        vr = [
            str(BIN / "vr-pc"),
            "--port",
            a,
            "--surface",
            f"{args.surface:g}",
            "--stiffness",
            f"{args.stiffness:g}",
            "--damping",
            f"{args.damping:g}",
            "--coding",
            coding,
            "--stats-json",
            str(self.vr_stats),
            "--out",  # the S key's screenshots go into the run folder
            str(self.out),
        ]
        window = args.display == "window" or (args.display == "auto" and os.environ.get("DISPLAY"))
        # snapshots every 2 s either way (in a window they are the window's own frames)
        vr += ["--screenshot", str(self.screenshot), "--screenshot-every", "2"]
        if not window:
            vr += ["--headless"]
        vr += ["--pace"] if args.pace else []
        if self.fingers > 1:
            vr = self.hand_display(vr, a)
        self.vr = self._spawn(vr, "vr_pc")
        self.vr_ready = self._wait_line(self.vr, "READY", "vr-pc")
        if self.fingers > 1 and args.object:
            self.surfaces = ready_surfaces(self.vr_ready, self.fingers)
        haptic = [
            str(BIN / "haptic-pc"),
            "--port",
            b,
            "--controller",
            self.controller,
            "--seconds",
            f"{args.seconds:g}",
            "--exchange-hz",
            f"{args.exchange_hz:g}",
            "--log",
            str(self.log_path),
            "--no-keys",
        ]
        if self.local:
            haptic += ["--rendering", "local"]
        if self.fingers > 1:
            operator = self.hand_operator()
        else:
            operator = ["--operator", args.operator]
            for kv in operator_params(args):
                operator += ["--operator-param", kv]
        if args.device == "firmata":
            haptic += self.start_board(operator)
        else:
            haptic += operator
        haptic += ["--pace"] if args.pace else []
        self.haptic = self._spawn(haptic, "haptic_pc")
        self.haptic_ready = self._wait_line(self.haptic, "READY", "haptic-pc")

    def hand_display(self, vr: list[str], port: str) -> list[str]:
        """The display end for a hand: vr-pc when it speaks frames, else framed_peer's."""
        if vr_pc_speaks_frames():
            self.display_kind = "vr-pc"
            at = vr.index("--surface")  # one surface per finger instead
            hand = [*vr[:at], *vr[at + 2 :], "--fingers", str(self.fingers)]
            if self.args.object:
                return [*hand, "--object", self.args.object]
            return [*hand, "--surfaces", ",".join(f"{s:g}" for s in self.surfaces)]
        if self.args.object:
            raise DemoError("--object needs a vr-pc that speaks frames (vr-pc --fingers)")
        self.display_kind = "shared.framed_peer (no contact model)"
        return [str(BIN / "python"), "-m", "shared.framed_peer", "--port", port,
                "--role", "display", "--timeout", "3600"]  # fmt: skip

    def hand_operator(self) -> list[str]:
        """haptic-pc's operator arguments for the hand (see :mod:`demo.hand`)."""
        args = self.args
        if args.operator in ("tap", "tapping") and not args.operator_param:
            return hand_operator_args(self.surfaces, args.seconds, stagger_s=args.finger_stagger)
        out = ["--fingers", str(self.fingers), "--finger-stagger", f"{args.finger_stagger:g}",
               "--operator", args.operator]  # fmt: skip
        for kv in args.operator_param:
            out += ["--operator-param", kv]
        return out

    def start_board(self, operator: list[str]) -> list[str]:
        """The emulated Arduino on its own socat pair; returns haptic-pc's device arguments."""
        from haptic_pc.calibration import save_calibration
        from haptic_pc.simulated import simulated_calibration

        a, b = str(self.tmp / "board.tty"), str(self.tmp / "board_host.tty")
        socat = self._spawn(["bash", str(SOCAT_PAIR), a, b], "socat_board")
        self._wait_line(socat, "PAIR ", "the board's socat pair")
        self.board_status = self.out / f"board_status_{self.controller}.json"
        self.board_status.unlink(missing_ok=True)
        emulator = [
            str(BIN / "python"),
            "-m",
            "firmata_emulator",
            "--port",
            a,
            "--baud",
            str(self.args.board_baud),
            "--status",
            str(self.board_status),
            *operator,
        ]
        self.board = self._spawn(emulator, "board")
        self._wait_line(self.board, "READY", "the board emulator")
        # the emulated rig is the simulated hardware: calibrate it as the simulated device is
        cal = self.out / "firmata_calibration.json"
        save_calibration(simulated_calibration(), cal)
        return [
            "--device",
            "firmata",
            "--board",
            b,
            "--board-baud",
            str(self.args.board_baud),
            "--calibration",
            str(cal),
        ]

    def stop_board(self) -> dict:
        """Stop the emulator; its final pin state (the relay and servo after haptic-pc's exit)."""
        board = getattr(self, "board", None)
        if board is None:
            return {}
        if board.poll() is None:
            os.killpg(board.pid, signal.SIGTERM)
        board.communicate(timeout=30)
        try:
            return json.loads(self.board_status.read_text())
        except (OSError, ValueError):
            return {}

    def watch(self, quiet: bool) -> None:
        """Every row of the log as it grows: a line per press (off a terminal, only
        those), and on a terminal a live status line drawn over itself."""
        if self.args.mechanism:
            self.watch_mechanism(quiet)
            return
        follower = LogFollower(self.log_path)
        trackers = [PressTracker(s) for s in self.surfaces]
        hand = self.fingers > 1
        tty = sys.stdout.isatty() and not quiet
        width = terminal_width() - 1
        last_draw = 0.0
        latest: dict[str, str] | None = None

        def take_rows() -> None:
            nonlocal latest
            for row in follower.new_rows():
                for i, tracker in enumerate(trackers):
                    view = finger_view(row, i) if hand else row
                    latest = view if i == 0 else latest
                    press = tracker.feed(view)
                    if press is not None and not quiet:
                        who = f"finger {i + 1} " if hand else ""
                        self.say(who + format_press(press, self.surfaces[i]), tty)

        while self.haptic.poll() is None:
            time.sleep(0.05)
            take_rows()
            if tty and latest is not None and time.monotonic() - last_draw >= 0.25:
                last_draw = time.monotonic()
                line = f"{self.controller:<11} {status_line(latest)}"[:width]
                print(CLEAR_LINE + line, end="", flush=True)
        take_rows()
        for i, tracker in enumerate(trackers):
            press = tracker.flush()
            if press is not None and not quiet:
                who = f"finger {i + 1} " if hand else ""
                text = format_press(press, self.surfaces[i]) + " (cut short by the end)"
                self.say(who + text, tty)
        if tty:
            print(CLEAR_LINE, end="", flush=True)
        self.presses_seen = sum(t.count for t in trackers)

    def say(self, line: str, tty: bool) -> None:
        """A whole line; on a terminal the live line is erased first."""
        print((CLEAR_LINE if tty else "") + f"{self.controller:<11} {line}", flush=True)

    def stop_haptic(self) -> None:
        if self.haptic.poll() is None:
            os.killpg(self.haptic.pid, signal.SIGINT)

    def finish(self) -> dict:
        out_text, _ = self.haptic.communicate(timeout=30)
        stats_line = [ln for ln in out_text.splitlines() if ln.startswith("STATS ")]
        if self.haptic.returncode != 0 or not stats_line:
            raise DemoError(
                f"haptic-pc ended with exit code {self.haptic.returncode} "
                f"(see {self.out / f'haptic_pc_{self.controller}.log'})"
            )
        haptic_stats = json.loads(stats_line[-1][len("STATS ") :])
        try:
            os.killpg(self.vr.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass  # the framed display stand-in ends at haptic-pc's STOP
        self.vr.communicate(timeout=30)
        vr_stats = json.loads(self.vr_stats.read_text()) if self.vr_stats.exists() else {}
        if self.args.mechanism:
            return self.mechanism_summary(haptic_stats, vr_stats)
        # the surface is vr-pc's: add it to the run metadata haptic-pc wrote beside its log
        update_run_metadata(
            self.log_path,
            surface_deg=self.args.surface,
            stiffness_n_per_m=self.args.stiffness,
            damping_n_s_per_m=self.args.damping,
            surface_from="vr_pc",
            vr_pc_ready=self.vr_ready,
        )
        summary = self.summary(haptic_stats, vr_stats)
        if self.args.device == "firmata":
            pins = self.stop_board()
            summary.update(
                board_baud=self.args.board_baud,
                board_relay_after_exit=pins.get("relay"),
                board_servo_attached_after_exit=pins.get("servo_attached"),
                board_samples_sent=pins.get("samples_sent"),
            )
        return summary

    def summary(self, haptic_stats: dict, vr_stats: dict) -> dict:
        if self.fingers > 1:
            return self.hand_summary(haptic_stats, vr_stats)
        trace = read_cycle_log(self.log_path)
        self.plot_note = self._plot(trace)
        # the Firmata board's 10-bit ADC holds a reading for several ms of a slow approach
        settle = 20 if self.args.device == "firmata" else 1
        presses = find_presses(
            trace.beta_deg, trace.report_byte, self.args.surface, settle_cycles=settle
        )
        contact = summarize_presses(presses, trace.beta_deg, self.args.surface)
        return self._summary_doc(trace, contact, haptic_stats, vr_stats, settle)

    def hand_summary(self, haptic_stats: dict, vr_stats: dict) -> dict:
        """The hand's summary: the whole hand's keys and ``fingers``, one entry each."""
        fingers, whole = hand_summary(self.log_path, self.surfaces)
        traces = [read_cycle_log(self.log_path, finger=i) for i in range(self.fingers)]
        notes = []
        self.plot_paths = []
        for i, trace in enumerate(traces):
            path = self.out / f"plot_{self.controller}_finger{i + 1}.png"
            note = self._plot(trace, path, self.surfaces[i], f" finger {i + 1}")
            if note:
                notes.append(note)
            else:
                self.plot_paths.append(path)
        self.plot_note = notes[0] if notes else None
        doc = self._summary_doc(traces[0], whole, haptic_stats, vr_stats, 1)
        started = self.args.started_epoch_s
        doc.update(
            fingers=fingers,
            finger_count=self.fingers,
            surfaces_deg=self.surfaces,
            finger_stagger_s=self.args.finger_stagger,
            display=self.display_kind,
            frames_lost=haptic_stats.get("link", {}).get("frames_lost"),
            plot=fresh(self.plot_paths[0], started) if self.plot_paths else None,
            plots=[fresh(p, started) for p in self.plot_paths],
        )
        return doc

    def _summary_doc(
        self, trace, contact: dict, haptic_stats: dict, vr_stats: dict, settle: int
    ) -> dict:
        sent = trace.report_byte[(trace.report_byte >= 0) & (trace.report_byte <= 180)]
        duration = float(trace.t_s[-1] - trace.t_s[0]) if len(trace) > 1 else math.nan
        latency = vr_stats.get("reply_latency", {})
        return {
            "controller": self.controller,
            "device": self.args.device,
            **contact,
            "exchanges_per_s": len(sent) / duration if duration > 0 else math.nan,
            "exchanges": int(len(sent)),
            "reply_latency_ms_p50": 1e3 * latency.get("median_s", math.nan),
            "reply_latency_ms_p99": 1e3 * latency.get("p99_s", math.nan),
            "invalid_bytes": int(haptic_stats.get("invalid_bytes", 0))
            + int(vr_stats.get("invalid", 0)),
            "contact_settle_cycles": settle,
            "surface_deg": self.args.surface,
            "stiffness_n_per_m": self.args.stiffness,
            "damping_n_s_per_m": self.args.damping,
            **rendering_summary(
                local=getattr(self, "local", False),
                stiffness_n_per_m=self.args.stiffness,
                damping_n_s_per_m=self.args.damping,
                exchange_hz=self.args.exchange_hz,
                vr_stats=vr_stats,
                haptic_stats=haptic_stats,
                press_deg=operator_press_deg(
                    self.args.operator,
                    _params_dict(operator_params(self.args)),
                    self.args.surface,
                ),
            ),
            "exchange_hz": self.args.exchange_hz,
            "seconds": duration,
            "loop_achieved_hz": haptic_stats.get("achieved_hz"),
            "loop_missed_fraction": haptic_stats.get("missed_fraction"),
            "started_utc": datetime.datetime.fromtimestamp(
                self.args.started_epoch_s, datetime.UTC
            ).isoformat(timespec="seconds"),
            "log": fresh(self.log_path, self.args.started_epoch_s),
            "log_metadata": fresh(metadata_path(self.log_path), self.args.started_epoch_s),
            "screenshot": fresh(self.screenshot, self.args.started_epoch_s),
            "plot": fresh(self.plot_path, self.args.started_epoch_s),
            **({"plot_note": self.plot_note} if self.plot_note else {}),
        }

    def _plot(
        self, trace, path: Path | None = None, surface: float | None = None, who: str = ""
    ) -> str | None:
        """The beta / drum / force PNG from the cycle log; None, or why there is none."""
        from demo.plot import PlotUnavailable, plot_cycle_trace

        surface = self.args.surface if surface is None else surface
        try:
            plot_cycle_trace(
                trace,
                self.plot_path if path is None else path,
                controller=self.controller,
                surface_deg=surface,
                title=f"{self.controller}{who}: surface {surface:g} deg, K "
                f"{self.args.stiffness:g} N/m, B {self.args.damping:g} N s/m, S "
                f"{self.args.exchange_hz:g} Hz",
            )
        except (PlotUnavailable, ValueError) as exc:
            return str(exc)
        return None

    def cleanup(self) -> None:
        stop_all(self.procs, 10.0)
        shutil.rmtree(self.tmp, ignore_errors=True)


ROWS = (
    (
        "contact error",
        "contact_error_deg",
        "{:+.2f} deg",
        "mean over presses of where the finger stopped minus the surface; 0 is best, + is past it",
    ),
    (
        "max penetration",
        "max_penetration_deg",
        "{:.2f} deg",
        "deepest the finger went past the surface in the run; smaller is better",
    ),
    (
        "rest penetration",
        "rest_penetration_deg",
        "{:.2f} deg",
        "median over presses of where the finger rested past the surface; rigid: 0 is best, "
        "soft: the hand-surface equilibrium",
    ),
    (
        "oscillation (last 10)",
        "oscillation_deg",
        "{:.2f} deg",
        "median over presses of max - min of the last 10 angles sent before withdrawing; "
        "smaller is better",
    ),
    (
        "presses",
        "presses",
        "{:d}",
        "presses counted (finger within 2 deg of the surface); the tap operator makes 1.5 per s",
    ),
    (
        "exchanges per second",
        "exchanges_per_s",
        "{:.1f}",
        "finger angles sent to vr-pc per second; should equal S",
    ),
    (
        "reply latency p50",
        "reply_latency_ms_p50",
        "{:.3f} ms",
        "vr-pc's median time from a beta's arrival to its reply; smaller is better",
    ),
    (
        "reply latency p99",
        "reply_latency_ms_p99",
        "{:.3f} ms",
        "the same, 99th percentile; smaller is better",
    ),
    ("invalid bytes", "invalid_bytes", "{:d}", "bytes either side refused; 0 expected"),
    (
        "loop rate",
        "loop_achieved_hz",
        "{:.1f} Hz",
        "haptic-pc's achieved control-loop rate; the target is 1000 Hz",
    ),
)


def format_legend() -> str:
    """One line per summary metric: what it measures and which way is better."""
    width = max(len(label) for label, *_ in ROWS)
    return "\n".join(f"{label.ljust(width)}  {legend}" for label, _, _, legend in ROWS)


def format_table(summaries: list[dict]) -> str:
    return summary_table(summaries, ROWS, [s["controller"] for s in summaries], 16)


def format_fingers(summaries: list[dict]) -> str:
    """Per finger of each run: contact error, max penetration, oscillation, presses."""
    lines = [
        f"{'':<12}{'finger':>7}{'surface':>10}{'contact error':>16}{'max penetration':>17}"
        f"{'oscillation':>13}{'presses':>9}"
    ]
    for s in summaries:
        for f in s.get("fingers", []):
            lines.append(
                f"{s['controller']:<12}{f['finger']:>7}{f['surface_deg']:>10.1f}"
                f"{f['contact_error_deg']:>+12.2f} deg{f['max_penetration_deg']:>13.2f} deg"
                f"{f['oscillation_deg']:>9.2f} deg{f['presses']:>9d}"
            )
        if s.get("display", "vr-pc") != "vr-pc":
            lines.append(f"{'':<12}(display: {s['display']})")
    return "\n".join(lines)


def ready_surfaces(ready: str, fingers: int) -> list[float]:
    """Each finger's surface (deg) from vr-pc's READY line (``surfaces_deg=A,B,...``)."""
    for item in ready.split():
        key, _, value = item.partition("=")
        if key == "surfaces_deg":
            surfaces = [float(x) for x in value.split(",")]
            if len(surfaces) == fingers:
                return surfaces
    raise DemoError(f"vr-pc's READY line names no {fingers} surfaces: {ready!r}")


def vr_pc_speaks_frames() -> bool:
    """vr-pc on this installation offers --fingers (it answers report frames)."""
    try:
        out = subprocess.run(
            [str(BIN / "vr-pc"), "--help"], capture_output=True, text=True, timeout=60
        )
    except (OSError, subprocess.TimeoutExpired):
        return False
    return "--fingers" in out.stdout


def run_folder(base: Path, now: datetime.datetime | None = None) -> Path:
    """A new folder for this run under ``base`` (``YYYYmmdd-HHMMSS``, with ``-2``, ``-3``
    ... if taken), and ``base/latest`` pointed at it."""
    stamp = (now or datetime.datetime.now()).strftime("%Y%m%d-%H%M%S")
    base.mkdir(parents=True, exist_ok=True)
    folder, n = base / stamp, 1
    while True:
        try:
            folder.mkdir()
            break
        except FileExistsError:
            n += 1
            folder = base / f"{stamp}-{n}"
    latest = base / "latest"
    tmp_link = base / f".latest-{os.getpid()}"
    tmp_link.unlink(missing_ok=True)
    tmp_link.symlink_to(folder.name)
    os.replace(tmp_link, latest)  # atomic: latest always names a whole run
    return folder


def fresh(path: Path | None, since: float) -> str | None:
    """``path`` if it exists and was written at or after ``since`` (epoch s), else None:
    a file left by an earlier run is never reported as this run's."""
    if path is None:
        return None
    try:
        return str(path) if path.stat().st_mtime >= since else None
    except OSError:
        return None


def run_one(args: argparse.Namespace, controller: str) -> dict:
    run = Run(args, controller, args.run_dir)
    try:
        run.start()
        print(f"{controller}: {run.haptic_ready}", flush=True)
        try:
            run.watch(args.quiet)
        except KeyboardInterrupt:
            run.stop_haptic()
            print("\nstopping ...", flush=True)
        return run.finish()
    finally:
        run.cleanup()


def run_controllers(args: argparse.Namespace, controllers) -> list[dict] | int:
    """Each controller's run in turn: the summaries, or the exit code when none can be
    given (1: a run failed; 130: interrupted before any finished)."""
    summaries: list[dict] = []
    try:
        for c in controllers:
            summaries.append(run_one(args, c))
    except DemoError as exc:
        print(f"demo: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("\ndemo: interrupted", file=sys.stderr)
        if not summaries:
            return 130
    return summaries


def main(argv: list[str] | None = None) -> int:
    # the numbers are checked as they are parsed, by the programs' own ranges (demo.checks)
    args = build_parser().parse_args(argv)
    if args.fingers > 1 and args.device != "simulated":
        print("demo: --fingers > 1 needs --device simulated (the board drives one finger)",
              file=sys.stderr)  # fmt: skip
        return 2
    if (args.surfaces or args.object) and args.fingers == 1:
        print("demo: --surfaces and --object are for --fingers 2..5 (one finger: --surface)",
              file=sys.stderr)  # fmt: skip
        return 2
    if args.surfaces and args.object:
        print("demo: --surfaces and --object exclude each other", file=sys.stderr)
        return 2
    problem = check_demo_args(args)  # before any run folder or process
    if problem:
        print(f"demo: {problem}", file=sys.stderr)
        return 2
    try:
        args.finger_surfaces = finger_surfaces(args.surface, args.fingers, args.surfaces)
    except ValueError as exc:
        print(f"demo: {exc}", file=sys.stderr)
        return 2
    if args.robot:  # tele-operation: demo/robot.py
        from demo.robot import check_robot_args, run_robot

        problem = check_robot_args(args)
        if problem:
            print(f"demo: {problem}", file=sys.stderr)
            return 2
        args.started_epoch_s = time.time()
        args.run_dir = run_folder(args.out)
        return run_robot(args)
    if args.mechanism:
        problem = check_mechanism_args(args)
        if problem:
            print(f"demo: {problem}", file=sys.stderr)
            return 2
        args.started_epoch_s = time.time()
        args.run_dir = run_folder(args.out)
        return run_mechanism(args)
    if args.scene or args.brake:
        print("demo: --scene and --brake are for --mechanism", file=sys.stderr)
        return 2
    args.started_epoch_s = time.time()
    args.run_dir = run_folder(args.out)
    controllers = COMPARE if args.compare else (args.controller,)
    print(
        f"surface {args.surface:g} deg, K {args.stiffness:g} N/m, B {args.damping:g} N s/m, "
        f"S {args.exchange_hz:g} Hz, operator '{args.operator}', device {args.device}"
        + (f" ({args.board_baud} baud)" if args.device == "firmata" else "")
        + (
            f", {args.fingers} fingers "
            + (
                f"grasping {args.object}"
                if args.object
                else "on surfaces " + ",".join(f"{s:g}" for s in args.finger_surfaces) + " deg"
            )
            if args.fingers > 1
            else ""
        )
        + f"; output in {args.run_dir} ({args.out / 'latest'})",
        flush=True,
    )
    summaries = run_controllers(args, controllers)
    if isinstance(summaries, int):
        return summaries
    print()
    print(format_table(summaries))
    print()
    print(format_legend())
    if args.fingers > 1:
        print()
        print(format_fingers(summaries))
    plots = [p for s in summaries for p in (s.get("plots") or [s.get("plot")]) if p]
    if plots:
        print("beta / drum / force plots: " + ", ".join(plots))
    for s in summaries:
        if s.get("plot_note"):
            print(f"{s['controller']}: {s['plot_note']}")
    shots = [s["screenshot"] for s in summaries if s.get("screenshot")]
    if shots:
        print("vr_pc snapshots: " + ", ".join(shots))
    write_summary(summaries, args.summary, args.run_dir)
    return 0


def check_mechanism_args(args: argparse.Namespace) -> str:
    """Why the --mechanism arguments cannot run ("" = they can); loads the scene into
    ``args.scene`` and its path into ``args.scene_path``."""
    from shared.scene_files import resolve_scene
    from simulation.mechanisms.scene import load_multidof
    from simulation.scene import SceneError

    if args.fingers != 1 or args.surfaces or args.object:
        return "--mechanism runs one mechanism: --fingers, --surfaces and --object are for hands"
    if args.device != "simulated":
        return "--mechanism needs --device simulated (the board drives one finger)"
    if args.seconds == 0:
        return "--mechanism needs --seconds > 0 (the scene's operator reaches and holds)"
    if not (math.isfinite(args.exchange_hz) and 1.0 <= args.exchange_hz <= 1000.0):
        return "--exchange-hz must be in 1..1000 Hz"
    path = resolve_scene(args.scene or default_scene(args.mechanism))
    try:
        scene = load_multidof(path)
    except (SceneError, OSError) as exc:
        return f"--scene: {exc}"
    if scene.mechanism != args.mechanism:
        return f"--scene {path} is a {scene.mechanism} scene; --mechanism is {args.mechanism}"
    args.scene, args.scene_path = scene, str(Path(path).resolve())
    return ""


def run_mechanism(args: argparse.Namespace) -> int:
    """The --mechanism runs, the table and the summary JSON."""
    controllers = COMPARE if args.compare else (args.controller,)
    print(
        f"{args.mechanism}: scene {args.scene.name} ({args.scene_path}), S "
        f"{args.exchange_hz:g} Hz{', brake' if args.brake else ''}; output in {args.run_dir} "
        f"({args.out / 'latest'})",
        flush=True,
    )
    summaries = run_controllers(args, controllers)
    if isinstance(summaries, int):
        return summaries
    print()
    print(format_mechanism_table(summaries))
    for s in summaries:
        if s.get("plot"):
            print(f"{s['controller']}: tip plot {s['plot']}")
        if s.get("plot_note"):
            print(f"{s['controller']}: {s['plot_note']}")
        if s.get("safe_reason"):
            print(f"{s['controller']}: haptic-pc went safe: {s['safe_reason']}")
    write_summary(summaries, args.summary, args.run_dir)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
