"""``./run demo --robot``: tele-operation, haptic-pc driving the MuJoCo slave robot (robot-pc).

For each controller run (``--compare``: traditional force reflection, DECAFF-B with the
binary proximity sensor, DECAFF-A with the distance sensor):

1. the link: a socat pty pair (``--link pty``, the default), or loopback TCP
   (``--link tcp``: socat listens on a TCP port and gives robot-pc a pty, haptic-pc
   connects with pyserial's ``socket://`` URL, as two machines would);
2. ``robot-pc`` starts on its end (the robot scene, ``--force-scale``,
   ``--link-delay-ms`` each way, a CSV of every answered beta, a MuJoCo snapshot of the
   robot at the end, offscreen EGL);
3. ``haptic-pc`` starts on the other with the simulated operator grasping: from the
   robot's start angle toward ``--depth`` past the object at a peak speed of
   ``--closing-speed`` (the ``grasp`` operator, starting after 0.5 s);
4. at the end: the grasp's figures from robot-pc's log (:mod:`robot_pc.grasp`: the
   operator's finger as the robot received it, the robot's finger and force at each
   exchange), a plot of the three against time, and the summary.

The summary of each run has ``robot_peak_force_n``, ``robot_grasp_force_n``,
``overshoot_deg``, ``grasp_time_s`` (and ``stable``, ``peak_over_grasp``, the link's
counts). ``--compare`` writes ``{"runs": [...]}`` as the finger demo does.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from demo.processes import spawn_logged, stop_all, wait_line
from demo.summary import write_summary

__all__ = ["ROBOT_CONTROLLERS", "add_robot_arguments", "check_robot_args", "run_robot"]

BIN = Path(sys.executable).parent
SOCAT_PAIR = Path(__file__).resolve().parent / "socat_pair.sh"
ROBOT_CONTROLLERS = ("traditional", "decaff-b", "decaff-a")


class RobotDemoError(RuntimeError):
    pass


def add_robot_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("tele-operation (the MuJoCo slave robot instead of vr-pc)")
    g.add_argument(
        "--robot",
        action="store_true",
        help="run robot-pc (a robotic finger on MuJoCo) as the display side",
    )
    g.add_argument(
        "--robot-scene",
        default="robot_slow",
        metavar="FILE",
        help="--robot: the robot scene (scenes/robot_*.toml or its name)",
    )
    g.add_argument(
        "--link",
        choices=("pty", "tcp"),
        default="pty",
        help="--robot: a socat pty pair, or loopback TCP (socket://)",
    )
    g.add_argument(
        "--link-delay-ms",
        type=float,
        default=0.0,
        metavar="MS",
        help="--robot: transmission delay each way (robot-pc), 0..2000 ms",
    )
    g.add_argument(
        "--force-scale",
        type=float,
        default=None,
        metavar="X",
        help="--robot: reflected force / robot force (default robot-pc's, 0.25)",
    )
    g.add_argument(
        "--closing-speed",
        type=float,
        default=600.0,
        metavar="DEG/S",
        help="--robot: the operator's peak closing speed, deg/s",
    )
    g.add_argument(
        "--depth",
        type=float,
        default=20.0,
        metavar="DEG",
        help="--robot: how far past the object the operator means to close, deg",
    )


def check_robot_args(args: argparse.Namespace) -> str:
    """Why the --robot arguments cannot run ("" = they can); loads the scene."""
    from robot_pc.scene import RobotSceneError, load_robot_scene
    from shared.scene_files import resolve_scene

    if args.fingers != 1 or args.surfaces or args.object or args.mechanism:
        return "--robot drives one robotic finger: --fingers, --object and --mechanism do not go"
    if args.device != "simulated":
        return "--robot needs --device simulated"
    if args.seconds == 0:
        return "--robot needs --seconds > 0 (one grasp a run)"
    if not args.compare and args.controller not in ROBOT_CONTROLLERS:
        return f"--robot runs {', '.join(ROBOT_CONTROLLERS)}, not --controller {args.controller}"
    checks = [
        ("--link-delay-ms", args.link_delay_ms, 0.0, 2000.0),
        ("--closing-speed", args.closing_speed, 1.0, 5000.0),
        ("--depth", args.depth, 0.0, 90.0),
        ("--exchange-hz", args.exchange_hz, 1.0, 1000.0),
    ]
    if args.force_scale is not None:
        checks.append(("--force-scale", args.force_scale, 1e-6, 1000.0))
    for flag, value, lo, hi in checks:
        if not (math.isfinite(value) and lo <= value <= hi):
            return f"{flag} must be a finite number in {lo:g}..{hi:g}, got {value:g}"
    try:
        args.robot_scene_obj = load_robot_scene(resolve_scene(args.robot_scene))
    except RobotSceneError as exc:
        return f"--robot-scene: {exc}"
    args.robot_scene_path = resolve_scene(args.robot_scene)
    return ""


def _free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class RobotRun:
    """One controller's run: the link, robot-pc and haptic-pc, and their files."""

    def __init__(self, args: argparse.Namespace, controller: str, out: Path) -> None:
        self.args, self.controller, self.out = args, controller, out
        self.tmp = Path(tempfile.mkdtemp(prefix="decaff-robot-"))
        self.procs: list[subprocess.Popen] = []
        self.robot_log = out / f"robot_{controller}.csv"
        self.robot_stats = out / f"robot_stats_{controller}.json"
        self.haptic_stats = out / f"haptic_stats_{controller}.json"
        self.haptic_log = out / f"haptic_{controller}.csv"
        self.snapshot = out / f"robot_{controller}.png"
        self.plot = out / f"plot_robot_{controller}.png"

    def _spawn(self, cmd: list[str], name: str) -> subprocess.Popen:
        return spawn_logged(cmd, self.out / f"{name}_{self.controller}.log", self.procs)

    @staticmethod
    def _wait_line(proc: subprocess.Popen, prefix: str, what: str, timeout_s: float = 30) -> str:
        return wait_line(proc, prefix, what, RobotDemoError, timeout_s)

    def _link(self) -> tuple[str, str]:
        """(robot-pc's port, haptic-pc's port)."""
        if self.args.link == "tcp":
            port = _free_tcp_port()
            pty = self.tmp / "robot.tty"
            self._spawn(
                [
                    "socat",
                    f"PTY,link={pty},raw,echo=0",
                    f"TCP-LISTEN:{port},bind=127.0.0.1,reuseaddr",
                ],
                "socat",
            )
            deadline = time.monotonic() + 10
            while not pty.exists():
                if time.monotonic() > deadline:
                    raise RobotDemoError("socat did not create the robot's pty")
                time.sleep(0.02)
            return str(pty), f"socket://127.0.0.1:{port}"
        a, b = str(self.tmp / "robot.tty"), str(self.tmp / "haptic.tty")
        socat = self._spawn(["bash", str(SOCAT_PAIR), a, b], "socat")
        self._wait_line(socat, "PAIR ", "the socat pair")
        return a, b

    def start(self) -> None:
        args, scene = self.args, self.args.robot_scene_obj
        robot_port, haptic_port = self._link()
        robot = [str(BIN / "robot-pc"), "--port", robot_port, "--scene",
                 str(args.robot_scene_path), "--log", str(self.robot_log),
                 "--stats-json", str(self.robot_stats), "--headless",
                 "--screenshot", str(self.snapshot),
                 "--link-delay-ms", f"{args.link_delay_ms:g}"]  # fmt: skip
        if args.force_scale is not None:
            robot += ["--force-scale", f"{args.force_scale:g}"]
        robot += ["--pace"] if args.pace else []
        self.robot = self._spawn(robot, "robot_pc")
        self.robot_ready = self._wait_line(self.robot, "READY", "robot-pc")
        start, target = scene.finger.start_deg, min(180.0, scene.object.angle_deg + args.depth)
        haptic = [str(BIN / "haptic-pc"), "--port", haptic_port, "--controller",
                  self.controller, "--seconds", f"{args.seconds:g}", "--exchange-hz",
                  f"{args.exchange_hz:g}", "--log", str(self.haptic_log), "--stats-json",
                  str(self.haptic_stats), "--no-keys", "--operator", "grasp",
                  "--operator-param", f"start_deg={start:g}",
                  "--operator-param", f"target_deg={target:g}",
                  "--operator-param", f"peak_speed_deg_s={args.closing_speed:g}",
                  "--operator-param", "start_s=0.5"]  # fmt: skip
        if self.controller == "decaff-b":  # the robot's binary sensor: the source's fixed zone
            haptic += ["--zone", "fixed", "--alpha-star",
                       f"{scene.sensor.proximity_range_deg:g}"]  # fmt: skip
        haptic += ["--pace"] if args.pace else []
        self.haptic = self._spawn(haptic, "haptic_pc")
        self.haptic_ready = self._wait_line(self.haptic, "READY", "haptic-pc", timeout_s=90)

    def finish(self) -> dict:
        self.haptic.wait(self.args.seconds + 60)
        self.robot.send_signal(signal.SIGTERM)
        try:
            self.robot.wait(30)
        except subprocess.TimeoutExpired:
            self.robot.kill()
        robot_stats = _read_json(self.robot_stats)
        haptic_stats = _read_json(self.haptic_stats)
        return self.summary(robot_stats, haptic_stats)

    def summary(self, robot_stats: dict, haptic_stats: dict) -> dict:
        from robot_pc.grasp import grasp_metrics

        t, human, robot, force, peaks = read_robot_log(self.robot_log)
        doc: dict = {"controller": self.controller, "link": self.args.link,
                     "link_delay_ms": self.args.link_delay_ms,
                     "closing_speed_deg_s": self.args.closing_speed,
                     "scene": self.args.robot_scene_obj.name}  # fmt: skip
        if len(t) >= 2:
            m = grasp_metrics(t, human, robot, force, peak_force_n=peaks)
            doc.update(m.as_dict())
            doc["plot"] = self._plot(t, human, robot, force)
        else:
            doc.update(
                robot_peak_force_n=None,
                robot_grasp_force_n=None,
                overshoot_deg=None,
                grasp_time_s=None,
                stable=None,
            )
        link = haptic_stats.get("link", {})
        doc.update(
            exchanges_answered=robot_stats.get("betas"),
            haptic_replies=link.get("replies"),
            stale_replies=link.get("stale_replies"),
            silences=link.get("silences"),
            invalid_bytes=(robot_stats.get("invalid") or 0)
            + (haptic_stats.get("invalid_bytes") or 0),
            haptic_exit=self.haptic.returncode,
            robot_exit=self.robot.returncode,
            snapshot=str(self.snapshot) if self.snapshot.exists() else None,
            robot_log=str(self.robot_log),
            haptic_log=str(self.haptic_log),
            cannot_follow=(robot_stats.get("robot") or {}).get("cannot_follow"),
        )
        return doc

    def _plot(self, t, human, robot, force) -> str | None:
        try:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError:
            return None
        from experiments.palette import controller_colour

        colour = controller_colour(self.controller)
        scene = self.args.robot_scene_obj
        fig, (ax, axf) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
        tt = t - t[0]
        ax.plot(tt, human, color=colour, lw=1.2, label="operator's finger (as the robot got it)")
        ax.plot(tt, robot, color="0.3", lw=1.2, ls="--", label="robot's finger")
        ax.axhline(scene.object.angle_deg, color="0.6", lw=0.8, ls=":", label="object")
        ax.set_ylabel("angle (deg)")
        ax.legend(fontsize=7, loc="lower right")
        axf.plot(tt, force, color=colour, lw=1.2, label="robot fingertip force")
        axf.set_ylabel("force (N)")
        axf.set_xlabel("time (s, robot-pc's clock)")
        axf.legend(fontsize=7, loc="upper right")
        fig.suptitle(
            f"{self.controller}: {scene.name}, operator {self.args.closing_speed:g} "
            f"deg/s, link {self.args.link} +{self.args.link_delay_ms:g} ms each way",
            fontsize=9,
        )
        fig.tight_layout()
        fig.savefig(self.plot, dpi=100)
        plt.close(fig)
        return str(self.plot)

    def cleanup(self) -> None:
        stop_all(self.procs, 5.0)


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def read_robot_log(path: Path) -> tuple[np.ndarray, ...]:
    """robot-pc's ``--log``: time, the operator's beta, the robot's angle, its force, and
    the largest force at any robot step since the previous row."""
    rows: list[tuple[float, ...]] = []
    try:
        with open(path, newline="") as f:
            for r in csv.DictReader(f):
                rows.append(
                    tuple(float(r[k]) for k in
                          ("t_s", "beta_deg", "robot_deg", "force_n", "peak_force_n"))
                )  # fmt: skip
    except (OSError, KeyError, ValueError):
        pass
    a = np.array(rows, dtype=float).reshape(-1, 5)
    return a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4]


ROWS = [
    ("robot peak force", "robot_peak_force_n", "{:.2f} N"),
    ("robot grasp force", "robot_grasp_force_n", "{:.2f} N"),
    ("peak / grasp", "peak_over_grasp", "{:.2f}"),
    ("overshoot", "overshoot_deg", "{:+.1f} deg"),
    ("grasp time", "grasp_time_s", "{:.2f} s"),
    ("stable (last 1 s)", "stable", "{}"),
    ("exchanges answered", "exchanges_answered", "{}"),
    ("invalid bytes", "invalid_bytes", "{}"),
]


def format_robot_table(summaries: list[dict]) -> str:
    from demo.readout import summary_table

    rows = [(label, key, fmt, "") for label, key, fmt in ROWS]
    return summary_table(summaries, rows, [s["controller"] for s in summaries], 16)


def run_robot(args: argparse.Namespace) -> int:
    """The --robot runs, the table and the summary JSON."""
    controllers = ROBOT_CONTROLLERS if args.compare else (args.controller,)
    scene = args.robot_scene_obj
    print(
        f"robot: scene {scene.name} (servo {scene.finger.servo_bandwidth_hz:g} Hz, object at "
        f"{scene.object.angle_deg:g} deg), operator {args.closing_speed:g} deg/s, link "
        f"{args.link} +{args.link_delay_ms:g} ms each way; output in {args.run_dir}",
        flush=True,
    )
    summaries = []
    for c in controllers:
        run = RobotRun(args, c, args.run_dir)
        try:
            run.start()
            print(f"{c}: {run.haptic_ready}", flush=True)
            summaries.append(run.finish())
        except RobotDemoError as exc:
            print(f"demo: {exc}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            print("\ndemo: interrupted", file=sys.stderr)
            return 130
        finally:
            run.cleanup()
    print()
    print(format_robot_table(summaries))
    for s in summaries:
        print(f"{s['controller']}: plot {s.get('plot')}, snapshot {s.get('snapshot')}")
    write_summary(summaries, args.summary, args.run_dir)
    return 0
