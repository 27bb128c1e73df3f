"""The demo's child programs: each started in its own session with its stderr in
the run folder, and waited for by the line it prints when it is ready."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

__all__ = ["spawn_logged", "stop_all", "wait_line"]


def spawn_logged(
    cmd: list[str], log_path: Path, procs: list[subprocess.Popen], stdout=subprocess.PIPE
) -> subprocess.Popen:
    """Start ``cmd`` in its own session, stderr into ``log_path``; append it to ``procs``."""
    with open(log_path, "wb") as err:
        proc = subprocess.Popen(
            cmd, stdout=stdout, stderr=err, stdin=subprocess.DEVNULL, text=True,
            start_new_session=True,
        )  # fmt: skip
    procs.append(proc)
    return proc


def wait_line(
    proc: subprocess.Popen, prefix: str, what: str, error: type[Exception], timeout_s: float = 30
) -> str:
    """The first stdout line of ``proc`` that starts with ``prefix``; ``error`` with one
    line naming ``what`` if the program ends or ``timeout_s`` passes first."""
    deadline = time.monotonic() + timeout_s
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if line.startswith(prefix):
            return line.strip()
        if not line and proc.poll() is not None:
            break
    raise error(f"{what} did not start (see its log in the output folder)")


def stop_all(procs: list[subprocess.Popen], wait_s: float = 10.0) -> None:
    """Stop every child still running, newest first: SIGTERM to its session, then
    SIGKILL if it has not ended within ``wait_s``."""
    for proc in reversed(procs):
        if proc.poll() is not None:
            continue
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(wait_s)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait()
