"""The application shell of both programs: one way to start, report, stop and exit.

``haptic-pc`` and ``vr-pc`` are different programs with one shell:

* :class:`ExitCode`, one table of exit codes, with the meaning each has in
  both programs; :func:`exit_code_help` is the text both ``--help`` epilogs
  print;
* :func:`add_shell_arguments`: ``--version`` (:func:`package_version`),
  ``-v/--verbose`` and ``-q/--quiet`` (stdlib logging on stderr,
  :func:`program_logging`), ``--seconds`` (with ``--duration``, a deprecated
  alias that still works), ``--stats-json FILE`` (the ``STATS {json}`` line
  on stdout either way, :func:`report_stats`), and ``--realtime
  PRIORITY|off`` (``--no-realtime`` = ``off``);
* :func:`ready_line`: the one ``READY <program> port=... pid=... k=v ...``
  line each program prints on stdout once it answers;
* :class:`StopSignals`: SIGINT / SIGTERM are a clean stop once the run is
  under way (its stop callback is called, exit 0) and an interruption
  before (:class:`Interrupted`, exit 130);
* :func:`request_realtime_priority` (SCHED_FIFO for the calling thread) and
  :func:`freeze_garbage` / :func:`unfreeze_garbage` (``gc.freeze`` around a
  time-critical run);
* :func:`run_program`: parse, set up logging, run the body, turn
  interruptions and unexpected errors into their exit codes.

Rules of this module: no knowledge of either program's domain (no link,
device or display); all of it is the standard library.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import json
import logging
import os
import signal
import sys
import textwrap
import threading
import time
import tomllib
from collections.abc import Callable, Iterator, Sequence
from enum import IntEnum
from importlib import metadata
from pathlib import Path
from typing import Any

from .ranges import EXIT_CONFIG, Range

__all__ = [
    "EXIT_MEANINGS",
    "REALTIME_RANGE",
    "SECONDS_RANGE",
    "DisplayRun",
    "ExitCode",
    "display_outcome",
    "Interrupted",
    "StopSignals",
    "add_shell_arguments",
    "exit_code_help",
    "freeze_garbage",
    "package_version",
    "program_logging",
    "ready_line",
    "report_stats",
    "request_realtime_priority",
    "run_program",
    "run_seconds",
    "unfreeze_garbage",
]


class ExitCode(IntEnum):
    """The exit codes of both programs (one meaning each, in both)."""

    OK = 0
    INTERNAL = 1
    CONFIG = EXIT_CONFIG
    PORT = 3
    LINK_LOST = 4
    DEVICE = 5
    HANDSHAKE = 6
    INTERRUPTED = 130


#: What each code means, as ``--help`` and docs/running.md state it.
EXIT_MEANINGS: dict[ExitCode, str] = {
    ExitCode.OK: "clean stop: --seconds elapsed, the peer sent STOP, SIGINT/SIGTERM or a "
    "quit key during the run",
    ExitCode.INTERNAL: "unexpected internal error (a traceback is logged)",
    ExitCode.CONFIG: "bad command line or configuration: a value out of its range (nan, inf), "
    "a bad scene, calibration or pin-map file, the menu's input ended",
    ExitCode.PORT: "the serial port could not be opened (missing, busy, held by another "
    "program)",
    ExitCode.LINK_LOST: "the link went away or failed while running (peer or socat gone, EIO)",
    ExitCode.DEVICE: "this machine's own hardware failed or is missing: haptic-pc's device "
    "(data-acquisition board), vr-pc's display (use --headless, xvfb-run or --no-window)",
    ExitCode.HANDSHAKE: "no start-up handshake within --handshake-timeout (haptic-pc: no "
    "HELLO_ACK, or the coding or the finger count refused; vr-pc: no HELLO)",
    ExitCode.INTERRUPTED: "stopped by SIGINT/SIGTERM (Ctrl-C) before the run started "
    "(menu, calibration, handshake)",
}

#: ``--seconds``: the run length in both programs; 0 = until stopped.
SECONDS_RANGE = Range(0, 1e6, "s")
#: ``--realtime``: a SCHED_FIFO priority (or ``off``).
REALTIME_RANGE = Range(1, 99, whole=True)


def exit_code_help() -> str:
    """The exit-code table as both ``--help`` epilogs print it."""
    rows = "\n".join(
        textwrap.fill(meaning, 79, initial_indent=f"  {int(code):>3}  ", subsequent_indent=" " * 7)
        for code, meaning in EXIT_MEANINGS.items()
    )
    return f"exit codes (the same in haptic-pc and vr-pc):\n{rows}"


def package_version() -> str:
    """The installed ``decaff`` package's version; from a source tree, pyproject.toml's."""
    try:
        return metadata.version("decaff")
    except metadata.PackageNotFoundError:
        pass
    try:
        with open(Path(__file__).resolve().parents[1] / "pyproject.toml", "rb") as f:
            return str(tomllib.load(f)["project"]["version"])
    except (OSError, KeyError, tomllib.TOMLDecodeError):
        return "unknown (not installed)"


# -- the shell's flags --------------------------------------------------------------------


def _realtime_priority(text: str) -> int | None:
    """``--realtime``: ``off`` (None) or a whole number 1..99."""
    if text.strip().lower() == "off":
        return None
    what, value = REALTIME_RANGE.problem(text)
    if what is not None:
        raise argparse.ArgumentTypeError(
            f"{text!r} {what}; expected {REALTIME_RANGE.describe()} or off"
        )
    return int(value)


class _DeprecatedAlias(argparse.Action):
    """``--duration S``: still sets ``--seconds``, with a warning on stderr."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        setattr(namespace, self.dest, values)
        namespace.deprecated = [*getattr(namespace, "deprecated", []), option_string]


def add_shell_arguments(
    parser: argparse.ArgumentParser,
    *,
    seconds_default: float,
    realtime_default: int | None,
    realtime_what: str,
) -> None:
    """Add the flags both programs share (see the module docstring).

    ``seconds_default``: the program's default run length (0 = until stopped);
    ``realtime_default``: its default SCHED_FIFO priority (None: off);
    ``realtime_what``: which of its threads the priority is for.
    """
    prog = parser.prog
    g = parser.add_argument_group("program")
    g.add_argument(
        "--version", action="version", version=f"{prog} {package_version()}",
        help="print the package version and exit",
    )  # fmt: skip
    level = g.add_mutually_exclusive_group()
    level.add_argument(
        "-v", "--verbose", action="store_true", help="debug messages too (stderr)"
    )  # fmt: skip
    level.add_argument(
        "-q", "--quiet", action="store_true", help="warnings and errors only (stderr)"
    )  # fmt: skip
    seconds = SECONDS_RANGE.arg_type()
    g.add_argument(
        "--seconds",
        type=seconds,
        default=seconds_default,
        metavar="S",
        help=f"run length, then a clean stop (default {seconds_default:g}; 0 = until "
        f"stopped; {SECONDS_RANGE.describe()})",
    )
    g.add_argument(
        "--duration", type=seconds, dest="seconds", action=_DeprecatedAlias, metavar="S",
        help=argparse.SUPPRESS,
    )  # fmt: skip
    g.add_argument(
        "--stats-json",
        metavar="FILE",
        help="also write the run's statistics (the STATS line printed on stdout at the end) "
        "to FILE as JSON",
    )
    rt = g.add_mutually_exclusive_group()
    default = "off" if realtime_default is None else str(realtime_default)
    rt.add_argument(
        "--realtime",
        type=_realtime_priority,
        default=realtime_default,
        metavar="PRIO|off",
        help=f"SCHED_FIFO priority of {realtime_what} (default {default}; "
        f"{REALTIME_RANGE.describe()}, or off for normal scheduling; needs root or "
        "CAP_SYS_NICE, else normal scheduling with a message)",
    )
    rt.add_argument(
        "--no-realtime", dest="realtime", action="store_const", const=None,
        help="the same as --realtime off",
    )  # fmt: skip


def run_seconds(args: argparse.Namespace) -> float | None:
    """``--seconds`` as a run length (None: until stopped)."""
    return args.seconds if args.seconds > 0 else None


# -- logging --------------------------------------------------------------------------------


class _ShellFormatter(logging.Formatter):
    """``prog: message`` (info), ``prog: warning: message``, ``prog: error: message``."""

    def __init__(self, prog: str) -> None:
        super().__init__()
        self.prog = prog

    def format(self, record: logging.LogRecord) -> str:
        text = record.getMessage()
        if record.levelno >= logging.ERROR:
            text = f"error: {text}"
        elif record.levelno >= logging.WARNING:
            text = f"warning: {text}"
        elif record.levelno < logging.INFO:
            text = f"debug: {text}"
        if record.exc_info:
            text = f"{text}\n{self.formatException(record.exc_info)}"
        return f"{self.prog}: {text}"


@contextlib.contextmanager
def program_logging(
    prog: str, package: str, *, verbose: bool = False, quiet: bool = False
) -> Iterator[logging.Logger]:
    """The ``package`` logger writing to stderr as ``prog: ...`` while the program runs
    (INFO; DEBUG with ``verbose``; WARNING with ``quiet``); put back as it was after,
    so a program run inside another (a test) leaves logging as it found it."""
    logger = logging.getLogger(package)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_ShellFormatter(prog))
    before = (logger.level, logger.propagate)
    logger.setLevel(logging.DEBUG if verbose else logging.WARNING if quiet else logging.INFO)
    logger.propagate = False
    logger.addHandler(handler)
    try:
        yield logger
    finally:
        handler.flush()
        logger.removeHandler(handler)
        logger.setLevel(before[0])
        logger.propagate = before[1]


# -- what a program prints on stdout ---------------------------------------------------------


def ready_line(program: str, port: str, **fields: object) -> str:
    """``READY <program> port=PORT pid=PID key=value ...``: printed once, when the program
    answers on its port (scripts and tests wait for it, never a sleep)."""
    rest = " ".join(f"{k}={_field(v)}" for k, v in fields.items())
    return f"READY {program} port={port} pid={os.getpid()}" + (f" {rest}" if rest else "")


def _field(value: object) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def report_stats(stats: dict[str, Any], path: str | None, log: logging.Logger) -> None:
    """The run's statistics: one ``STATS {json}`` line on stdout, and ``path`` (JSON) when
    given (a write failure is logged, never raised: the run is over and its code stands)."""
    print("STATS " + json.dumps(stats), flush=True)
    if not path:
        return
    try:
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(json.dumps(stats, indent=2) + "\n")
    except OSError as exc:
        log.error("--stats-json %s: not written: %s", path, exc)


# -- signals, scheduling, the collector ---------------------------------------------------


class Interrupted(Exception):
    """SIGINT or SIGTERM arrived before the run started (exit 130)."""


class StopSignals:
    """SIGINT / SIGTERM handling for the whole life of a program.

    Until :meth:`on_stop` names a stop callback (the run is under way), a
    signal raises :class:`Interrupted` in the main thread: whatever it was
    waiting for ends and :func:`run_program` exits 130. From then on the
    callback is called with the signal's name (``"SIGTERM"``) and the run
    stops cleanly (exit 0). A no-op outside the main thread (a program run
    from a test's thread). ``exiting``: the process ends when the block does
    (the program itself, not a caller in the same process): the signals are
    then ignored from the block's end, so a SIGTERM sent as a finished run
    exits (vr-pc ending at haptic-pc's STOP while a script stops it too) cannot
    turn its clean exit into a kill.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, *, exiting: bool = False) -> None:
        self._on_stop: Callable[[str], None] | None = None
        self._old: dict[int, Any] = {}
        self._exiting = exiting

    def _handler(self, signum: int, _frame: object) -> None:
        name = signal.Signals(signum).name
        if self._on_stop is None:
            raise Interrupted(f"stopped by {name} before the run started")
        self._on_stop(name)

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                self._old[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *_exc: object) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, signal.SIG_IGN if self._exiting else old)
        self._old.clear()

    def on_stop(self, callback: Callable[[str], None]) -> None:
        """From now on a signal calls ``callback(signal name)`` instead of raising.

        The callback runs inside the signal handler, in the main thread: it may set a
        flag or an Event, but the main thread must not *wait* on that Event (a
        ``set()`` landing while the main thread holds the Event's lock inside its
        ``wait()`` deadlocks): poll it with ``is_set()`` and sleep instead.
        """
        self._on_stop = callback


def request_realtime_priority(priority: int | None) -> str:
    """Ask for SCHED_FIFO at ``priority`` for the calling thread; says what it got.

    A 1 kHz loop or a byte responder on a shared machine misses deadlines when
    another process holds the core as its sleep ends; a real-time class fixes
    that (both sleep most of the time, so they do not starve the machine).
    Needs root or CAP_SYS_NICE; otherwise the normal class is kept (and said).
    None: normal scheduling, nothing asked.
    """
    if priority is None:
        return "normal scheduling (--realtime off)"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (AttributeError, OSError) as exc:
        return f"normal scheduling (SCHED_FIFO {priority} refused: {exc})"
    return f"SCHED_FIFO priority {priority}"


def freeze_garbage() -> None:
    """Collect once, then exempt everything alive from later collections (``gc.freeze``).

    A full collection of the tens of thousands of objects a program leaves alive
    (pyglet, the scene, the modules) holds the interpreter lock for milliseconds:
    the control loop or the responder thread could not run for that long. After
    the freeze, collections only scan what was allocated since.
    """
    gc.collect()
    gc.freeze()


def unfreeze_garbage() -> None:
    """Undo :func:`freeze_garbage` (a program run inside another, e.g. a test)."""
    gc.unfreeze()


# -- the whole life of a program --------------------------------------------------------------


def loopback_port_refusal(port: str, side: str) -> str:
    """The one line refusing a port that can only return our own bytes ("" if fine).

    ``loop://`` (pyserial's loopback) echoes everything written to it: no peer can
    ever be on the other end. haptic-pc also catches it (and a loopback plug) by the
    echo of its HELLO; a display sends nothing first, so it is refused by name.
    """
    if port.strip().lower().startswith("loop://"):
        return (
            f"--port {port}: a loopback returns what {side} sends, no peer can be on it "
            "(connect the two programs with decaff-cable A B, or a null-modem cable)"
        )
    return ""


class DisplayRun:
    """When a display's run is over: ``stop`` set (a signal), its link thread
    ``finished``, ``seconds`` elapsed (None: no limit), the peer's STOP
    (``peer_stopped()`` true: a clean stop, as in haptic-pc), or no HELLO counted by
    ``endpoint.stats.hellos_received`` within ``handshake_timeout_s`` (None: wait
    for ever; :attr:`handshake_failed` then says so, for :func:`display_outcome`).
    Times are ``time.monotonic`` seconds from construction."""

    def __init__(
        self,
        stop: Any,
        finished: Any,
        endpoint: Any,
        seconds: float | None,
        handshake_timeout_s: float | None,
        *,
        peer_stopped: Callable[[], bool] | None = None,
    ) -> None:
        self.peer_stopped = peer_stopped
        self.stop, self.finished, self.endpoint = stop, finished, endpoint
        self.seconds, self.handshake_timeout_s = seconds, handshake_timeout_s
        self.started = time.monotonic()
        self.handshake_failed = False

    def elapsed_s(self) -> float:
        return time.monotonic() - self.started

    def should_stop(self) -> bool:
        if self.stop.is_set() or self.finished.is_set():
            return True
        if self.peer_stopped is not None and self.peer_stopped():
            return True
        elapsed = self.elapsed_s()
        if self.seconds is not None and elapsed >= self.seconds:
            return True
        if (
            self.handshake_timeout_s is not None
            and self.endpoint.stats.hellos_received == 0
            and elapsed >= self.handshake_timeout_s
        ):
            self.handshake_failed = True
            return True
        return False


def display_outcome(
    log: logging.Logger,
    *,
    port: str,
    handshake_timeout_s: float,
    handshake_failed: bool,
    lost: object | None,
    error: object | None,
) -> ExitCode:
    """A display's exit code at the end of its run, with the one line that says why:
    no HELLO within the handshake timeout, the link lost (``lost``), an internal error
    in the link thread (``error``, already logged with its traceback), else OK."""
    if handshake_failed:
        log.error(
            "no HELLO on %s within %g s: is haptic_pc running on the other end of the link?",
            port,
            handshake_timeout_s,
        )
        return ExitCode.HANDSHAKE
    if lost is not None:
        log.error("link lost: %s", lost)
        return ExitCode.LINK_LOST
    if error is not None:
        return ExitCode.INTERNAL
    return ExitCode.OK


def run_program(
    parser: argparse.ArgumentParser,
    argv: Sequence[str] | None,
    package: str,
    body: Callable[[argparse.Namespace, logging.Logger, StopSignals], int],
) -> int:
    """Parse ``argv``, set up logging and signals, run ``body``; returns the exit code.

    ``--help`` and ``--version`` return 0, a usage error 2 (one line); a deprecated
    alias is warned about; :class:`Interrupted` (a signal before the run) and
    KeyboardInterrupt return 130; any other exception is logged with its traceback
    and returns 1.
    """
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) or a usage error (2)
        return int(exc.code or 0)
    with (
        program_logging(parser.prog, package, verbose=args.verbose, quiet=args.quiet) as log,
        StopSignals(exiting=argv is None) as signals,
    ):
        for alias in getattr(args, "deprecated", ()):
            log.warning("%s is deprecated: use --seconds", alias)
        try:
            return int(body(args, log, signals))
        except (Interrupted, KeyboardInterrupt) as exc:
            log.error("%s", str(exc) or "interrupted (Ctrl-C)")
            return ExitCode.INTERRUPTED
        except Exception:
            log.exception("unexpected error")
            return ExitCode.INTERNAL
