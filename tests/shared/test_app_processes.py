"""One shell, two programs: haptic-pc and vr-pc as real processes on real socat ptys."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from shared.app import ExitCode, exit_code_help, package_version

HAPTIC = [sys.executable, "-m", "haptic_pc"]
VR = [sys.executable, "-m", "vr_pc"]
BIN = Path(sys.executable).parent
PROGRAMS = {"haptic-pc": HAPTIC, "vr-pc": VR}


def _run(args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(args, capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_version_prints_the_package_version(name) -> None:
    commands = [PROGRAMS[name]]
    if (BIN / name).exists():  # the installed console script too
        commands.append([str(BIN / name)])
    for cmd in commands:
        res = _run([*cmd, "--version"])
        assert res.returncode == 0, res.stderr
        assert res.stdout == f"{name} {package_version()}\n" and res.stderr == ""
    assert re.fullmatch(r"\d+\.\d+\.\d+\S*", package_version())


def test_both_help_texts_carry_the_one_exit_code_table() -> None:
    table = exit_code_help()
    for cmd in PROGRAMS.values():
        res = _run([*cmd, "--help"])
        assert res.returncode == 0 and table in res.stdout, res.stdout[-2000:]
        for flag in ("--version", "-v, --verbose", "-q, --quiet", "--seconds S",
                     "--stats-json FILE", "--realtime PRIO|off"):  # fmt: skip
            assert flag in res.stdout, flag


def _wait_for(child, text: str, timeout_s: float = 30.0) -> None:
    """Until ``text`` is on the child's stderr (an event, not a timed assertion)."""
    deadline = time.monotonic() + timeout_s
    while text not in child.stderr():
        assert time.monotonic() < deadline, child.stderr()[-2000:]
        time.sleep(0.05)


@pytest.mark.integration
def test_a_quiet_run_of_both_reports_stats_on_stdout_and_in_the_files(
    socat_pair, spawn, tmp_path
) -> None:
    a, b = socat_pair
    vr_stats, hp_stats = tmp_path / "vr.json", tmp_path / "hp.json"
    vr = spawn([*VR, "--port", b, "--no-window", "-q", "--stats-json", str(vr_stats)], name="vr")
    vr_ready = vr.wait_for_line("READY", timeout_s=30)
    hp = spawn([*HAPTIC, "--port", a, "--calibrate", "nominal", "--seconds", "1", "-q",
                "--no-keys", "--watchdog", "2", "--stats-json", str(hp_stats)],
               name="haptic")  # fmt: skip
    hp_ready = hp.wait_for_line("READY", timeout_s=30)
    # one READY format: program, port, pid, then the program's own fields
    assert vr_ready.startswith(f"READY vr_pc port={b} pid={vr.pid} ")
    assert hp_ready.startswith(f"READY haptic_pc port={a} pid={hp.pid} controller=")
    assert hp.wait(60) == ExitCode.OK, hp.stderr()
    # haptic-pc's STOP at its end is a clean stop of vr-pc too (issue 26: it used to
    # wait for haptic-pc to come back until told); a SIGTERM as it exits changes nothing
    vr.signal(signal.SIGTERM)
    assert vr.wait(20) == ExitCode.OK, vr.stderr()
    for child, path in ((hp, hp_stats), (vr, vr_stats)):
        stats = [ln for ln in child.lines if ln.startswith("STATS ")]
        assert len(stats) == 1 and child.lines[-1] == stats[0], child.lines
        assert json.loads(stats[0][6:]) == json.loads(path.read_text())
    assert json.loads(hp_stats.read_text())["cycles"] > 0
    assert json.loads(vr_stats.read_text())["betas"] > 0
    # -q: warnings and errors only (the nominal calibration's warning stays)
    for child in (hp, vr):
        lines = child.stderr().splitlines()
        assert all(": warning: " in ln or ": error: " in ln for ln in lines), lines
    assert "handshake done" not in hp.stderr() and "answering on" not in vr.stderr()


@pytest.mark.integration
def test_a_signal_before_the_run_is_an_interruption_and_during_it_a_clean_stop(
    socat_pair, spawn
) -> None:
    a, b = socat_pair
    # haptic-pc waiting for a handshake nobody answers: the run has not started
    hp = spawn([*HAPTIC, "--port", a, "--calibrate", "nominal", "--no-keys",
                "--handshake-timeout", "600"], name="waiting")  # fmt: skip
    hp.wait_for_line("READY", timeout_s=30)
    hp.signal(signal.SIGTERM)
    assert hp.wait(20) == ExitCode.INTERRUPTED == 130
    err = hp.stderr()
    assert "haptic-pc: error: stopped by SIGTERM before the run started" in err
    assert "Traceback" not in err and not [ln for ln in hp.lines if ln.startswith("STATS")]

    # both running: SIGINT (Ctrl-C) stops each cleanly, with its STATS
    vr = spawn([*VR, "--port", b, "--no-window"], name="vr")
    vr.wait_for_line("READY", timeout_s=30)
    hp = spawn([*HAPTIC, "--port", a, "--calibrate", "nominal", "--no-keys", "--seconds", "0",
                "--report-every", "0.2", "--watchdog", "2"], name="running")  # fmt: skip
    hp.wait_for_line("READY", timeout_s=30)
    _wait_for(hp, "rate ")  # a progress line: the loop is running
    vr.signal(signal.SIGINT)
    assert vr.wait(20) == ExitCode.OK
    assert "SIGINT: stopping" in vr.stderr() and vr.lines[-1].startswith("STATS ")
    assert hp.wait(20) == ExitCode.OK  # vr-pc's STOP
    assert "the display machine sent STOP" in hp.stderr()
