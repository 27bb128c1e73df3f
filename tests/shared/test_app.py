"""The application shell both programs share (shared.app): unit tests."""

from __future__ import annotations

import argparse
import json
import logging
import os
import signal
import tomllib
from pathlib import Path

import pytest

from shared.app import (
    EXIT_MEANINGS,
    ExitCode,
    Interrupted,
    StopSignals,
    add_shell_arguments,
    exit_code_help,
    package_version,
    program_logging,
    ready_line,
    report_stats,
    run_program,
)
from shared.ranges import OneLineParser

REPO = Path(__file__).resolve().parents[2]


def _parser(seconds_default: float = 10.0, realtime_default: int | None = 50):
    p = OneLineParser(prog="prog")
    add_shell_arguments(
        p,
        seconds_default=seconds_default,
        realtime_default=realtime_default,
        realtime_what="the loop",
    )
    return p


def test_one_table_every_code_with_one_meaning() -> None:
    assert set(EXIT_MEANINGS) == set(ExitCode)
    assert len({int(c) for c in ExitCode}) == len(ExitCode)
    assert (ExitCode.CONFIG, ExitCode.PORT, ExitCode.LINK_LOST, ExitCode.HANDSHAKE) == (2, 3, 4, 6)
    text = " ".join(exit_code_help().split())
    for code, meaning in EXIT_MEANINGS.items():
        assert f"{int(code)} {' '.join(meaning.split())}" in text
    assert all(len(line) <= 79 for line in exit_code_help().splitlines())


def test_version_is_the_package_version(capsys) -> None:
    with open(REPO / "pyproject.toml", "rb") as f:
        assert package_version() == tomllib.load(f)["project"]["version"]
    with pytest.raises(SystemExit) as exc:
        _parser().parse_args(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out == f"prog {package_version()}\n"


@pytest.mark.parametrize(
    ("argv", "priority"),
    [([], 50), (["--realtime", "off"], None), (["--realtime", " OFF "], None),
     (["--realtime", "1"], 1), (["--realtime", "99"], 99), (["--no-realtime"], None)],
)  # fmt: skip
def test_realtime_is_a_priority_or_off(argv, priority) -> None:
    assert _parser().parse_args(argv).realtime == priority


@pytest.mark.parametrize("value", ["inf", "nan", "-inf", "0", "100", "2.5", "1e308", "fast"])
def test_a_bad_realtime_is_one_line_exit_2(capsys, value) -> None:
    with pytest.raises(SystemExit) as exc:
        _parser().parse_args(["--realtime", value])
    err = capsys.readouterr().err
    assert exc.value.code == ExitCode.CONFIG and err.count("\n") == 1, err
    assert f"prog: error: argument --realtime: '{value}' " in err
    assert "expected a whole number 1..99 or off" in err


def test_seconds_and_the_deprecated_duration_alias() -> None:
    p = _parser(seconds_default=0.0)
    assert p.parse_args([]).seconds == 0.0
    args = p.parse_args(["--seconds", "2.5"])
    assert args.seconds == 2.5 and not getattr(args, "deprecated", [])
    args = p.parse_args(["--duration", "0.3"])
    assert args.seconds == 0.3 and args.deprecated == ["--duration"]
    for flag in ("--seconds", "--duration"):
        for bad in ("nan", "-1", "1e7"):
            with pytest.raises(SystemExit):
                p.parse_args([flag, bad])


def test_ready_line_is_one_format() -> None:
    line = ready_line("vr_pc", "/dev/pts/5", surface_deg=60.0, coding="decaff-a", every=34)
    assert line == (
        f"READY vr_pc port=/dev/pts/5 pid={os.getpid()} surface_deg=60 coding=decaff-a every=34"
    )
    assert ready_line("x", "p") == f"READY x port=p pid={os.getpid()}"


def test_stats_go_to_stdout_and_to_the_file(capsys, tmp_path) -> None:
    log = logging.getLogger("test_app.stats")
    target = tmp_path / "deep" / "s.json"
    report_stats({"cycles": 3, "reason": "finished"}, str(target), log)
    out = capsys.readouterr().out
    assert out.startswith("STATS ") and out.count("\n") == 1
    assert json.loads(out[6:]) == json.loads(target.read_text()) == {
        "cycles": 3,
        "reason": "finished",
    }
    report_stats({"a": 1}, None, log)  # stdout only
    assert capsys.readouterr().out == 'STATS {"a": 1}\n'


def test_an_unwritable_stats_file_is_an_error_line_not_a_crash(capsys, tmp_path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    with program_logging("prog", "test_app.w") as log:
        report_stats({"a": 1}, str(blocker / "s.json"), log)
    captured = capsys.readouterr()
    assert captured.out == 'STATS {"a": 1}\n'
    assert captured.err.startswith("prog: error: --stats-json ") and "not written" in captured.err


@pytest.mark.parametrize(
    ("flags", "shown"),
    [({}, {"info", "warning", "error"}), ({"quiet": True}, {"warning", "error"}),
     ({"verbose": True}, {"debug", "info", "warning", "error"})],
)  # fmt: skip
def test_logging_levels_and_format(capsys, flags, shown) -> None:
    logger = logging.getLogger("test_app.pkg")
    before = (logger.level, logger.propagate, list(logger.handlers))
    with program_logging("prog", "test_app.pkg", **flags) as log:
        log.debug("d")
        log.info("i")
        log.warning("w")
        logging.getLogger("test_app.pkg.child").error("e")  # the package's modules too
    err = capsys.readouterr().err.splitlines()
    every = {"debug": "prog: debug: d", "info": "prog: i", "warning": "prog: warning: w",
             "error": "prog: error: e"}  # fmt: skip
    assert err == [every[k] for k in ("debug", "info", "warning", "error") if k in shown]
    assert (logger.level, logger.propagate, list(logger.handlers)) == before  # put back


def test_a_signal_before_the_run_interrupts_and_during_the_run_stops() -> None:
    seen: list[str] = []
    old = signal.getsignal(signal.SIGTERM)
    with StopSignals() as signals:
        with pytest.raises(Interrupted, match="stopped by SIGTERM before the run started"):
            os.kill(os.getpid(), signal.SIGTERM)
            signal.sigtimedwait([], 0.5)  # let the handler run (it raises)
        signals.on_stop(seen.append)
        os.kill(os.getpid(), signal.SIGINT)
        os.kill(os.getpid(), signal.SIGTERM)
    assert seen == ["SIGINT", "SIGTERM"]
    assert signal.getsignal(signal.SIGTERM) is old  # put back


def _program(body):
    p = _parser()
    return lambda argv: run_program(p, argv, "test_app.run", body)


def test_run_program_turns_what_happens_into_the_tables_codes(capsys) -> None:
    assert _program(lambda a, log, s: ExitCode.PORT)([]) == 3
    assert _program(lambda a, log, s: 0)(["--version"]) == 0
    assert _program(lambda a, log, s: 0)(["--seconds", "nan"]) == 2

    def interrupted(args, log, signals):
        raise Interrupted("stopped by SIGINT before the run started")

    def ctrl_c(args, log, signals):
        raise KeyboardInterrupt

    def broken(args, log, signals):
        raise RuntimeError("boom")

    capsys.readouterr()
    assert _program(interrupted)([]) == ExitCode.INTERRUPTED == 130
    assert capsys.readouterr().err == "prog: error: stopped by SIGINT before the run started\n"
    assert _program(ctrl_c)([]) == 130
    assert "interrupted (Ctrl-C)" in capsys.readouterr().err
    assert _program(broken)([]) == ExitCode.INTERNAL == 1
    err = capsys.readouterr().err
    assert err.startswith("prog: error: unexpected error\nTraceback") and "boom" in err
    assert _program(lambda a, log, s: 0)(["--duration", "1"]) == 0
    assert capsys.readouterr().err == "prog: warning: --duration is deprecated: use --seconds\n"


def test_the_shell_flags_are_the_same_in_both_programs() -> None:
    from haptic_pc.cli import build_parser as haptic
    from vr_pc.cli import build_parser as vr

    def shell(p: argparse.ArgumentParser) -> dict:
        group = next(g for g in p._action_groups if g.title == "program")
        return {a.dest: (tuple(a.option_strings), a.type) for a in group._group_actions}

    h, v = shell(haptic()), shell(vr())
    assert h.keys() == v.keys() >= {"version", "verbose", "quiet", "seconds", "stats_json",
                                    "realtime"}  # fmt: skip
    assert {k: o for k, (o, _t) in h.items()} == {k: o for k, (o, _t) in v.items()}


def test_the_docs_state_the_same_exit_code_table() -> None:
    text = (REPO / "docs" / "running.md").read_text()
    table = text[text.index("| code | meaning |") :].split("\n\n")[0].splitlines()[2:]
    stated = {}
    for row in table:
        code, meaning = (c.strip() for c in row.strip("|").split("|", 1))
        stated[int(code)] = meaning.replace("`", "")
    assert stated == {int(c): m for c, m in EXIT_MEANINGS.items()}
