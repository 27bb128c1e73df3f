"""Fixtures shared by the whole suite: real child processes, real socat ptys.

* ``spawn`` starts a program in its own session (its own process group), with
  ``PR_SET_PDEATHSIG`` as a backstop, reads its stdout on a thread (a chatty
  child never blocks on a full pipe), and kills the group at teardown.
* ``socat_pair`` starts ``tools/socat_pair.sh`` and yields the two pty paths.
* ``no_leftover_processes`` (autouse) fails any test that leaves a child
  process, or a socat serving this run's temporary directory, behind.

Hypothesis: the ``ci`` profile (chosen when ``CI`` is set) is derandomised,
so CI runs the same examples every time.
"""

from __future__ import annotations

import os

# One BLAS thread: the simulation's small matrices are 3-8x slower and erratic
# with a thread pool fighting the test's own processes on 2 cores. Set before
# anything imports numpy.
from shared.blas import pin_blas_threads

pin_blas_threads()

import ctypes
import functools
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

REPO = Path(__file__).resolve().parent.parent
PYTHON = sys.executable


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--soak",
        action="store_true",
        help="also run the soak tests (a bounded 60 s run of the whole system): a benchmark's "
        "length, so ./run test skips them; ./run bench e2e_soak runs them",
    )
    parser.addoption(
        "--flood-bytes",
        type=int,
        default=100_000,
        help="random bytes each flood test writes into a program (default 100,000: about 2 s "
        "of flood a run; ./run bench e2e_flood runs them at 1,000,000)",
    )


#: what makes a test real-time: real child programs (these fixtures), the
#: folders whose tests all run the programs (the e2e runs, the wheel), or a
#: module of the demo's or the board's that starts them itself (subprocess).
#: ``./run test`` runs them after the pure tests, so a 1 kHz loop under test
#: never shares the cores with a CPU-bound simulation.
REALTIME_FIXTURES = frozenset({"spawn", "socat_pair"})
REALTIME_FOLDERS = frozenset({"e2e", "install"})
PROGRAM_FOLDERS = frozenset({"demo", "firmata"})


@functools.cache
def _starts_programs(module: Path) -> bool:
    return "subprocess" in module.read_text()


def is_realtime(item: pytest.Item) -> bool:
    module = Path(str(item.fspath)).resolve()
    parts = module.relative_to(REPO / "tests").parts
    folder = parts[0] if len(parts) > 1 else ""
    return (
        bool(REALTIME_FIXTURES & set(getattr(item, "fixturenames", ())))
        or folder in REALTIME_FOLDERS
        or (folder in PROGRAM_FOLDERS and _starts_programs(module))
        or item.get_closest_marker("integration") is not None
    )


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if is_realtime(item):
            item.add_marker(pytest.mark.realtime)
    if config.getoption("--soak"):
        return
    skip = pytest.mark.skip(reason="a soak: ./run bench e2e_soak (or pytest --soak) runs it")
    for item in items:
        if "soak" in item.keywords:
            item.add_marker(skip)


settings.register_profile(
    "ci", derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("dev", deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


# -- process bookkeeping -------------------------------------------------------


def _proc_table() -> dict[int, tuple[int, str, str]]:
    """pid -> (ppid, state, cmdline) for every process we can read."""
    table: dict[int, tuple[int, str, str]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", "rb") as f:
                stat = f.read().decode(errors="replace")
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                cmd = f.read().replace(b"\0", b" ").decode(errors="replace").strip()
        except OSError:
            continue
        rest = stat[stat.rfind(")") + 2 :].split()
        table[int(entry)] = (int(rest[1]), rest[0], cmd)
    return table


def _descendants(root: int, table: dict[int, tuple[int, str, str]]) -> set[int]:
    children: dict[int, list[int]] = {}
    for pid, (ppid, _, _) in table.items():
        children.setdefault(ppid, []).append(pid)
    out: set[int] = set()
    stack = [root]
    while stack:
        for c in children.get(stack.pop(), []):
            if c not in out:
                out.add(c)
                stack.append(c)
    return out


def _alive_suspects(marker: str) -> dict[int, str]:
    table = _proc_table()
    pids = _descendants(os.getpid(), table)
    pids |= {pid for pid, (_, _, cmd) in table.items() if "socat" in cmd and marker in cmd}
    return {pid: table[pid][2] for pid in pids if pid in table and table[pid][1] != "Z"}


@pytest.fixture(scope="session", autouse=True)
def _multiprocessing_resource_tracker() -> None:
    """Start multiprocessing's resource tracker once, before any test.

    The first process pool starts it and it lives until pytest exits: a
    session-wide helper, not a leak of the test that happened to start it.
    """
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()


@pytest.fixture(autouse=True)
def no_leftover_processes(request: pytest.FixtureRequest) -> Iterator[None]:
    marker = str(request.config._tmp_path_factory.getbasetemp())  # noqa: SLF001
    before = set(_alive_suspects(marker))
    yield
    deadline = time.monotonic() + 3.0
    while True:
        left = {p: c for p, c in _alive_suspects(marker).items() if p not in before}
        if not left or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    if left:
        for pid in left:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        pytest.fail(f"test left processes behind: {left}")


# -- spawning children ---------------------------------------------------------

_PR_SET_PDEATHSIG = 1


def _child_setup() -> None:
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


class Child:
    """A running child program; stdout lines are collected on a thread."""

    def __init__(self, args: list[str], *, env: dict | None, cwd: Path, stderr_path: Path):
        self.args = args
        self.stderr_path = stderr_path
        self._stderr = open(stderr_path, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(
            args,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=self._stderr,
            cwd=cwd,
            env=env,
            start_new_session=True,
            preexec_fn=_child_setup,
        )
        self.lines: list[str] = []
        self._cond = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for raw in self.proc.stdout:
            with self._cond:
                self.lines.append(raw.decode(errors="replace").rstrip("\n"))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    @property
    def pid(self) -> int:
        return self.proc.pid

    def wait_for_line(self, prefix: str, timeout_s: float = 10.0) -> str:
        """The first stdout line starting with ``prefix``; fails after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                for line in self.lines:
                    if line.startswith(prefix):
                        return line
                left = deadline - time.monotonic()
                if left <= 0 or (self.proc.poll() is not None and not self._reader.is_alive()):
                    raise AssertionError(
                        f"{self.args[:3]}... printed no line starting {prefix!r} "
                        f"(exit {self.proc.poll()}); stdout={self.lines[-20:]!r}; "
                        f"stderr={self.stderr()[-2000:]!r}"
                    )
                self._cond.wait(min(left, 0.1))

    def stderr(self) -> str:
        self._stderr.flush()
        return self.stderr_path.read_text(errors="replace")

    def wait(self, timeout_s: float = 30.0) -> int:
        rc = self.proc.wait(timeout_s)
        self._reader.join(5)
        return rc

    def signal(self, sig: int) -> None:
        try:
            os.killpg(self.proc.pid, sig)
        except ProcessLookupError:
            pass

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.signal(signal.SIGTERM)
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.signal(signal.SIGKILL)
                self.proc.wait(5)
        else:
            self.signal(signal.SIGKILL)  # anything left in its group
        self._reader.join(5)
        self._stderr.close()


@pytest.fixture
def spawn(tmp_path: Path) -> Iterator:
    """``spawn(args, env=None) -> Child``; every child's group is killed at teardown."""
    children: list[Child] = []

    def _spawn(args: list[str], env: dict | None = None, name: str | None = None) -> Child:
        full_env = dict(os.environ)
        full_env["PYTHONUNBUFFERED"] = "1"
        if env:
            full_env.update(env)
        label = name or f"child{len(children)}"
        child = Child(list(args), env=full_env, cwd=REPO, stderr_path=tmp_path / f"{label}.err")
        children.append(child)
        return child

    yield _spawn
    for child in reversed(children):
        child.stop()


@pytest.fixture
def socat_pair(spawn, tmp_path: Path) -> Iterator[tuple[str, str]]:
    """Two linked ptys (a virtual null-modem cable), as paths in ``tmp_path``."""
    a, b = str(tmp_path / "ttyA"), str(tmp_path / "ttyB")
    child = spawn(["bash", str(REPO / "tools" / "socat_pair.sh"), a, b], name="socat")
    child.wait_for_line("PAIR ", timeout_s=10)
    yield a, b
    child.stop()
