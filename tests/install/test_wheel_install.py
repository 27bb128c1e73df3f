"""The wheel, installed into a fresh venv WITHOUT extras, runs as a new user runs it.

Built from a copy of the source tree (nothing is written into the checkout),
installed with its core dependencies only, then run from an empty folder (so
nothing of the checkout is importable): ``haptic-pc`` and ``vr-pc`` over a real
socat pty pair, a bundled scene by name, and ``python -m demo`` writing into
the current folder, never into site-packages.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
pytestmark = [pytest.mark.integration, pytest.mark.timeout(600)]

SKIP = (
    ".git",
    ".venv",
    "out",
    "report",
    ".cache",
    "build",
    "dist",
    "*.egg-info",
    "__pycache__",
    ".pytest_cache",
    ".ruff_cache",
    ".hypothesis",
)


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PYTHONUNBUFFERED"] = "1"
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    return env


def _run(cmd: list[str], cwd: Path, timeout_s: float = 300) -> subprocess.CompletedProcess:
    done = subprocess.run(
        cmd,
        cwd=cwd,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=timeout_s,
        stdin=subprocess.DEVNULL,
    )
    assert done.returncode == 0, f"{cmd[:4]} exit {done.returncode}: {done.stderr[-3000:]}"
    return done


class Installed:
    def __init__(self, venv: Path) -> None:
        self.venv = venv
        self.bin = venv / "bin"
        self.python = self.bin / "python"

    def site_files(self) -> set[Path]:
        return {p for p in (self.venv / "lib").rglob("*") if "__pycache__" not in p.parts}


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Installed]:
    root = tmp_path_factory.mktemp("wheel")
    src = root / "src"
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(*SKIP), symlinks=True)
    wheels = root / "wheels"
    _run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(wheels), str(src)],
        cwd=root,
    )
    (wheel,) = wheels.glob("decaff-*.whl")
    venv = root / "venv"
    base = getattr(sys, "_base_executable", sys.executable)
    _run([base, "-m", "venv", str(venv)], cwd=root)
    _run([str(venv / "bin" / "python"), "-m", "pip", "install", "-q", str(wheel)], cwd=root)
    yield Installed(venv)


def test_wheel_installs_core_dependencies_only(installed: Installed) -> None:
    listed = _run([str(installed.python), "-m", "pip", "list", "--format=json"], cwd=installed.venv)
    names = {p["name"].lower() for p in json.loads(listed.stdout)}
    assert {"decaff", "pyserial", "pyglet", "numpy", "scipy"} <= names
    assert not names & {"matplotlib", "pytest", "dask", "pyfirmata2", "tqdm"}, names


class _Proc:
    def __init__(self, cmd: list[str], cwd: Path, name: str) -> None:
        self.err_path = cwd / f"{name}.err"
        with open(self.err_path, "wb") as err:
            self.proc = subprocess.Popen(
                cmd,
                cwd=cwd,
                env=_env(),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=err,
                text=True,
                start_new_session=True,
            )
        self.lines: list[str] = []

    def wait_line(self, prefix: str, timeout_s: float = 30) -> str:
        deadline = time.monotonic() + timeout_s
        assert self.proc.stdout is not None
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if line:
                self.lines.append(line.rstrip("\n"))
            if line.startswith(prefix):
                return line.strip()
            if not line and self.proc.poll() is not None:
                break
        raise AssertionError(
            f"no {prefix!r} line; stdout {self.lines[-10:]}; "
            f"stderr {self.err_path.read_text()[-2000:]}"
        )

    def finish(self, timeout_s: float = 60) -> tuple[int, str]:
        out, _ = self.proc.communicate(timeout=timeout_s)
        return self.proc.returncode, out

    def kill(self) -> None:
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGTERM)
                self.proc.wait(10)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()


def _socat_tool(installed: Installed) -> Path:
    found = list((installed.venv / "lib").glob("python*/site-packages/demo/socat_pair.sh"))
    assert found, "the socat tool is not shipped in the wheel"
    return found[0]


def _without_socat(tmp_path: Path) -> dict[str, str]:
    """The environment with a PATH that has bash and python but no socat."""
    bare = tmp_path / "bare-bin"
    bare.mkdir()
    for tool in ("bash", "env"):
        os.symlink(shutil.which(tool), bare / tool)
    return {**_env(), "PATH": str(bare)}


def test_the_cable_command_names_socat_when_it_is_missing(
    installed: Installed, tmp_path: Path
) -> None:
    done = subprocess.run(
        [str(installed.bin / "decaff-cable"), str(tmp_path / "a"), str(tmp_path / "b")],
        cwd=tmp_path, env=_without_socat(tmp_path), capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert done.returncode == 127
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "apt-get install socat" in lines[0], done.stderr
    assert "Traceback" not in done.stderr


def test_an_extra_that_is_missing_is_named_in_one_line(installed: Installed) -> None:
    done = subprocess.run(
        [str(installed.python), "-m", "experiments", "--help"],
        cwd=installed.venv, env=_env(), capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "decaff[experiments]" in lines[0], done.stderr


def test_both_programs_over_a_socat_pair(installed: Installed, tmp_path: Path) -> None:
    work = tmp_path / "user"
    work.mkdir()
    before = installed.site_files()
    a, b = str(tmp_path / "vr.tty"), str(tmp_path / "haptic.tty")
    procs: list[_Proc] = []
    try:
        socat = _Proc([str(installed.bin / "decaff-cable"), a, b], work, "socat")
        assert _socat_tool(installed).is_file()
        procs.append(socat)
        socat.wait_line("PAIR ")
        # a bundled scene by name: found from the installed package, not a checkout
        vr = _Proc(
            [
                str(installed.bin / "vr-pc"),
                "--port",
                a,
                "--no-window",
                "--seconds",
                "30",
                "--scene",
                "factorial_Klo_Blo_S11",
                "--stats-json",
                "vr.json",
            ],
            work,
            "vr",
        )
        procs.append(vr)
        ready = vr.wait_line("READY")
        assert "stiffness_n_per_m=71.42" in ready and "damping_n_s_per_m=6.5" in ready, ready
        haptic = _Proc(
            [
                str(installed.bin / "haptic-pc"),
                "--port",
                b,
                "--seconds",
                "2",
                "--no-keys",
                "--log",
                "run.csv",
            ],
            work,
            "haptic",
        )
        procs.append(haptic)
        assert "device=simulated" in haptic.wait_line("READY")
        rc, out = haptic.finish()
        assert rc == 0, haptic.err_path.read_text()[-2000:]
        stats = json.loads([ln for ln in out.splitlines() if ln.startswith("STATS ")][-1][6:])
        assert stats["cycles"] >= 1000
        os.killpg(vr.proc.pid, signal.SIGTERM)
        rc, _ = vr.finish()
        assert rc == 0, vr.err_path.read_text()[-2000:]
        vr_stats = json.loads((work / "vr.json").read_text())
        assert vr_stats["reply_latency"]["count"] >= 20  # 29 exchanges/s for 2 s
    finally:
        for p in reversed(procs):
            p.kill()
    assert (work / "run.csv").stat().st_size > 0
    assert installed.site_files() == before, "a run wrote into the installed package"


def test_demo_from_the_wheel_writes_into_the_current_folder(
    installed: Installed, tmp_path: Path
) -> None:
    before = installed.site_files()
    done = _run(
        [str(installed.python), "-m", "demo", "--seconds", "2", "--display", "headless", "--quiet"],
        cwd=tmp_path,
        timeout_s=120,
    )
    assert "summary:" in done.stdout
    assert list((tmp_path / "out" / "demo").rglob("summary.json"))
    assert installed.site_files() == before, "the demo wrote into the installed package"
