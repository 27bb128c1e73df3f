"""tools/socat_pair.sh: stale links, readiness, CMD's exit code, socat always stopped."""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPT = str(REPO / "tools" / "socat_pair.sh")

pytestmark = pytest.mark.integration


def test_runs_cmd_with_the_pair_and_returns_its_exit_code(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    out = subprocess.run(
        [
            "bash",
            SCRIPT,
            str(a),
            str(b),
            "--",
            "bash",
            "-c",
            'test -c "$(readlink -f "$SOCAT_A")" && test -c "$(readlink -f "$SOCAT_B")" && exit 7',
        ],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert out.returncode == 7, out.stderr
    assert out.stdout.splitlines()[0] == f"PAIR {a} {b}"
    assert not a.exists() and not b.exists()  # socat stopped and removed its links


def test_removes_stale_links(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    a.symlink_to("/dev/pts/does-not-exist")
    b.symlink_to("/dev/pts/does-not-exist")
    out = subprocess.run(
        ["bash", SCRIPT, str(a), str(b), "--", "true"], capture_output=True, text=True, timeout=30
    )
    assert out.returncode == 0, out.stderr


def test_refuses_to_remove_a_regular_file(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    a.write_text("precious")
    out = subprocess.run(
        ["bash", SCRIPT, str(a), str(b), "--", "true"], capture_output=True, text=True, timeout=30
    )
    assert out.returncode == 2 and "refusing" in out.stderr
    assert a.read_text() == "precious"


def test_usage_error() -> None:
    out = subprocess.run(["bash", SCRIPT, "only-one"], capture_output=True, text=True)
    assert out.returncode == 2 and "usage" in out.stderr


def test_sigterm_stops_socat_and_removes_links(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    proc = subprocess.Popen(
        ["bash", SCRIPT, str(a), str(b)], stdout=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        assert proc.stdout is not None and proc.stdout.readline().startswith("PAIR")
        assert a.is_symlink() and b.is_symlink()
        os.kill(proc.pid, signal.SIGTERM)  # the script only: its trap must stop socat
        assert proc.wait(10) == 143
        assert not a.exists() and not b.exists()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
