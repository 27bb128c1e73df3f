"""Tele-operation end to end: haptic-pc and robot-pc (the MuJoCo slave robot) as real
processes over a socat pty pair, and over loopback TCP with a delayed link."""

from __future__ import annotations

import json
import signal
import socket
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("mujoco")

pytestmark = pytest.mark.integration

BIN = Path(sys.executable).parent


def _stats(child) -> dict:
    line = child.wait_for_line("STATS ", timeout_s=10)
    return json.loads(line.split(" ", 1)[1])


def _haptic(port: str, controller: str, seconds: float) -> list[str]:
    cmd = [str(BIN / "haptic-pc"), "--port", port, "--controller", controller,
           "--seconds", f"{seconds:g}", "--calibrate", "nominal", "--no-keys",
           "--operator", "grasp", "--operator-param", "start_deg=20",
           "--operator-param", "target_deg=80", "--operator-param", "peak_speed_deg_s=600",
           "--operator-param", "start_s=0.5"]  # fmt: skip
    if controller == "decaff-b":
        cmd += ["--zone", "fixed", "--alpha-star", "10"]
    return cmd


def test_robot_pc_answers_haptic_pc_over_a_socat_pair(spawn, socat_pair, tmp_path) -> None:
    a, b = socat_pair
    log = tmp_path / "robot.csv"
    robot = spawn([str(BIN / "robot-pc"), "--port", a, "--log", str(log)], name="robot")
    ready = robot.wait_for_line("READY robot_pc", timeout_s=20)
    assert "scene=robot_slow" in ready and "object_deg=60" in ready
    haptic = spawn(_haptic(b, "decaff-b", 2.0), name="haptic")
    assert haptic.wait(timeout_s=40) == 0, haptic.stderr()[-2000:]
    h = _stats(haptic)
    robot.signal(signal.SIGTERM)
    assert robot.wait(timeout_s=10) == 0, robot.stderr()[-2000:]
    r = _stats(robot)
    # every exchange answered, nothing invalid on either side, no silence
    assert r["invalid"] == 0 and h["invalid_bytes"] == 0
    assert h["link"]["silences"] == 0 and h["link"]["stale_replies"] == 0
    assert r["betas"] >= 40 and abs(h["link"]["replies"] - r["betas"]) <= 1
    assert r["robot"]["coding"] == "decaff-b" and r["robot"]["fault"] is None
    assert r["robot"]["peak_force_n"] > 0.1  # the robot grasped the object
    rows = log.read_text().splitlines()
    assert rows[0].startswith("t_s,beta_deg,robot_deg,force_n") and len(rows) == r["betas"] + 1


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_over_tcp_with_a_20_ms_delay_each_way(spawn, tmp_path) -> None:
    """Two machines: socat listens on TCP for haptic-pc's end and hands robot-pc a pty."""
    port = _free_port()
    pty = str(tmp_path / "ttyR")
    spawn(["socat", f"PTY,link={pty},raw,echo=0", f"TCP-LISTEN:{port},bind=127.0.0.1,reuseaddr"],
          name="socat_tcp")  # fmt: skip
    deadline = time.monotonic() + 10
    while not Path(pty).exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    robot = spawn([str(BIN / "robot-pc"), "--port", pty, "--link-delay-ms", "20"], name="robot")
    assert "delay_ms=20" in robot.wait_for_line("READY robot_pc", timeout_s=20)
    haptic = spawn(_haptic(f"socket://127.0.0.1:{port}", "decaff-a", 2.0), name="haptic")
    assert haptic.wait(timeout_s=40) == 0, haptic.stderr()[-2000:]
    h = _stats(haptic)
    robot.signal(signal.SIGTERM)
    robot.wait(timeout_s=10)
    r = _stats(robot)
    assert r["invalid"] == 0 and h["invalid_bytes"] == 0
    assert h["link"]["silences"] == 0 and h["link"]["unpaired_replies"] == 0
    assert r["betas"] >= 40 and abs(h["link"]["replies"] - r["betas"]) <= 2
