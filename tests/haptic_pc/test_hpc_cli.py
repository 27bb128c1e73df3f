"""haptic-pc as a program: --help, exit codes, READY, a full run against vr-pc on socat ptys."""

from __future__ import annotations

import csv
import json
import signal
import sys
import time
from pathlib import Path

import pytest

from haptic_pc.cli import build_parser, main
from shared.app import EXIT_MEANINGS, ExitCode

HAPTIC = [sys.executable, "-m", "haptic_pc"]
VR = [sys.executable, "-m", "vr_pc"]
REPO = Path(__file__).resolve().parents[2]


def test_help_is_complete(capsys) -> None:
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    for flag in (
        "--port", "--controller", "--rate", "--exchange-hz", "--exchange-every", "--operator",
        "--seconds", "--log", "--watchdog", "--foot-switch", "--calibration", "--calibrate",
        "--pwm", "--device", "--replay-log", "--scene", "--max-force-percent", "--keys",
        "decaff-a", "decaff-b", "traditional", "braking-pulse", "passivity", "exit codes",
        "--version", "--verbose", "--quiet", "--stats-json", "--realtime PRIO|off",
        "READY haptic_pc port=PORT pid=PID",
    ):  # fmt: skip
        assert flag in text, flag
    assert "--duration" not in text  # the deprecated alias works but is not offered


def test_exchange_options_are_exclusive_and_validated(capsys) -> None:
    p = build_parser()
    for argv in (
        ["--port", "x", "--exchange-hz", "29", "--exchange-every", "10"],
        ["--port", "x", "--rate", "0"],
        ["--port", "x", "--controller", "pid"],
        ["--rate", "1000"],
    ):
        with pytest.raises(SystemExit) as exc:
            p.parse_args(argv)
        assert exc.value.code == 2


def test_configuration_errors_exit_2_with_a_message(capsys, tmp_path) -> None:
    assert main(["--port", "x", "--foot-switch", "soon:up"]) == 2
    assert "foot switch event" in capsys.readouterr().err
    assert main(["--port", "x", "--device", "replay"]) == 2
    assert "--replay-log" in capsys.readouterr().err
    bad = tmp_path / "cal.json"
    bad.write_text(
        '{"format": "decaff-haptic-calibration", "version": 1, '
        '"finger": {"v_low": 1.0, "v_high": 1.0}, "drum": {"angles_deg": [0, 180], '
        '"volts": [0, 5]}}'
    )
    assert main(["--port", "x", "--calibration", str(bad)]) == 2
    assert "calibration refused" in capsys.readouterr().err


def test_loop_url_echo_is_refused_not_a_handshake(capsys) -> None:
    """Issue 11, item 7: on ``loop://`` haptic-pc handshook with itself and ran."""
    rc = main(["--port", "loop://", "--calibrate", "nominal", "--seconds", "1", "--no-keys"])
    err = capsys.readouterr().err
    assert rc == ExitCode.HANDSHAKE == 6, err  # no handshake (4 before the one shell)
    assert "returns what haptic_pc sends" in err and "loop://" in err
    assert "handshake done" not in err


def test_unavailable_port_exits_3_with_a_message(capsys, tmp_path) -> None:
    rc = main(["--port", str(tmp_path / "no-such-tty"), "--calibrate", "nominal"])
    assert rc == 3
    assert "cannot open serial port" in capsys.readouterr().err


@pytest.mark.integration
def test_no_peer_handshake_timeout_exits_6(socat_pair, spawn) -> None:
    a, _ = socat_pair
    child = spawn([*HAPTIC, "--port", a, "--calibrate", "nominal", "--handshake-timeout", "0.5"])
    child.wait_for_line("READY ", timeout_s=30)
    assert child.wait(30) == ExitCode.HANDSHAKE == 6  # vr-pc's code for it too (was 4)
    assert "no HELLO_ACK" in child.stderr()


@pytest.mark.integration
def test_full_run_against_vr_pc(socat_pair, spawn, tmp_path) -> None:
    a, b = socat_pair

    def start_vr(name: str):
        vr = spawn([*VR, "--port", b, "--surface", "60", "--stiffness", "7142", "--damping",
                    "650", "--no-window"], name=name)  # fmt: skip
        vr.wait_for_line("READY", timeout_s=30)
        return vr

    vr = start_vr("vr")
    log = tmp_path / "run.csv"
    cal = tmp_path / "cal.json"
    hp = spawn(
        [*HAPTIC, "--port", a, "--controller", "decaff-a", "--operator", "slow",
         "--operator-param", "speed_deg_s=200", "--operator-param", "target_deg=90",
         "--exchange-hz", "29", "--seconds", "1.5", "--log", str(log),
         "--save-calibration", str(cal), "--report-every", "0.5",
         "--watchdog", "2"],  # a stalled CI machine must not trip the watchdog here
        name="haptic",
    )  # fmt: skip
    ready = hp.wait_for_line("READY ", timeout_s=60)
    assert "controller=decaff-a" in ready and "exchange_every=34" in ready
    assert hp.wait(60) == 0, hp.stderr()
    stats = json.loads(hp.wait_for_line("STATS ").removeprefix("STATS "))
    # 1.5 s of monotonic time: 1500 slots, each run or (on a loaded machine) skipped
    assert stats["cycles"] + stats["skipped"] >= 1500 and stats["cycles"] <= 1500
    assert stats["exit_code"] == 0 and stats["invalid_bytes"] == 0
    assert "rate" in hp.stderr() and "p99" in hp.stderr()
    assert "coding decaff-a: vr-pc follows it" in hp.stderr()
    rows = list(csv.DictReader(open(log)))
    assert len(rows) == stats["cycles"] + 1  # and the final safe command
    assert rows[-1]["drive"] == "off" and rows[-1]["motor_on"] == "0"
    assert rows[0].keys() >= {"t_s", "beta_deg", "drum_deg", "force_pct", "motor_on"}
    held = [r for r in rows if r["mode"] == "hold"]
    assert held, "DECAFF-A never latched the surface"
    assert max(float(r["beta_deg"]) for r in rows) <= 62.0  # stopped at the wall
    assert json.loads(cal.read_text())["source"] == "scripted"
    # the run's metadata beside the log: what produced it
    meta = json.loads((tmp_path / "run.meta.json").read_text())
    assert meta["controller"] == "decaff-a" and meta["device"] == "simulated"
    assert meta["exchange_every"] == 34 and meta["exchange_hz"] == pytest.approx(1000 / 34)
    assert meta["operator"] == "slow" and meta["operator_params"]["target_deg"] == 90
    assert meta["version"] == "0.1.0" and meta["surface_from"] is None
    assert meta["surface_deg"] is None  # vr-pc's, not on the wire; no --scene here
    # vr-pc ended at haptic-pc's STOP (a clean stop in both programs, issue 26) ...
    assert vr.wait(10) == 0, vr.stderr()
    # ... so the recorded run is replayed, with the same calibration, against a new one
    start_vr("vr2")
    hp2 = spawn(
        [*HAPTIC, "--port", a, "--device", "replay", "--replay-log", str(log),
         "--calibration", str(cal), "--seconds", "0"],
        name="replay",
    )  # fmt: skip
    hp2.wait_for_line("READY ", timeout_s=30)
    assert hp2.wait(60) == 0, hp2.stderr()
    assert "replay of run.csv ended" in hp2.stderr()


def _wait_for_progress(child, timeout_s: float = 20.0) -> None:
    """Until the loop has printed a progress line (it is running)."""
    deadline = time.monotonic() + timeout_s
    while "rate " not in child.stderr():
        assert time.monotonic() < deadline, child.stderr()
        time.sleep(0.05)


@pytest.mark.integration
def test_sigterm_is_a_clean_stop(socat_pair, spawn) -> None:
    a, b = socat_pair
    vr = spawn([*VR, "--port", b, "--surface", "60", "--no-window"], name="vr")
    vr.wait_for_line("READY", timeout_s=30)
    hp = spawn([*HAPTIC, "--port", a, "--calibrate", "nominal", "--seconds", "0",
                "--report-every", "0.2"], name="haptic")  # fmt: skip
    hp.wait_for_line("READY ", timeout_s=30)
    _wait_for_progress(hp)
    hp.signal(signal.SIGTERM)
    assert hp.wait(20) == 0
    assert "stopped by SIGTERM" in hp.stderr()
    assert json.loads(hp.wait_for_line("STATS ").removeprefix("STATS "))["exit_code"] == 0


@pytest.mark.integration
def test_link_loss_exits_4_with_a_message(spawn, tmp_path) -> None:
    a, b = str(tmp_path / "ttyA"), str(tmp_path / "ttyB")
    socat = spawn(["bash", str(REPO / "tools" / "socat_pair.sh"), a, b], name="socat")
    socat.wait_for_line("PAIR ", timeout_s=10)
    vr = spawn([*VR, "--port", b, "--surface", "60", "--no-window"], name="vr")
    vr.wait_for_line("READY", timeout_s=30)
    hp = spawn([*HAPTIC, "--port", a, "--calibrate", "nominal", "--seconds", "0",
                "--report-every", "0.2"], name="haptic")  # fmt: skip
    hp.wait_for_line("READY ", timeout_s=30)
    _wait_for_progress(hp)
    socat.stop()  # the cable is pulled
    assert hp.wait(20) == ExitCode.LINK_LOST == 4  # vr-pc's code for it too (was 3)
    assert "link lost" in hp.stderr()


@pytest.mark.parametrize(
    "extra, name, attrs",
    [
        ([], "decaff-a", {"alpha_star_deg": 30.0, "alpha_max_deg": 50.0}),
        (["--alpha-star", "20"], "decaff-a", {"alpha_star_deg": 20.0}),
        ([], "decaff-b", {"alpha_star_deg": 10.0, "half_sample_correction": True}),
        (["--no-half-sample-correction"], "decaff-b", {"half_sample_correction": False}),
        (["--lead", "1.0"], "traditional", {"lead_deg": 1.0}),
        (["--k-pulse", "300", "--k-v", "6.5"], "braking-pulse",
         {"k_pulse_n_per_m": 300.0, "k_v_n_s_per_m": 6.5}),
        ([], "passivity", {"lead_deg": 0.5}),
    ],
)  # fmt: skip
def test_controller_options_reach_the_controller(extra, name, attrs) -> None:
    from haptic_pc.cli import build_controller

    args = build_parser().parse_args(["--port", "x", "--controller", name, *extra])
    ctl = build_controller(args)
    assert ctl.name == name
    for key, value in attrs.items():
        assert getattr(ctl, key) == value, key


# -- every numeric flag checked: finite, in its stated range, one line, exit 2 ---------------

from haptic_pc.cli import FLAG_RANGES  # noqa: E402


def _one_line(text: str) -> str:
    return " ".join(text.split())


def test_help_states_every_numeric_flags_range(capsys) -> None:
    assert main(["--help"]) == 0
    text = _one_line(capsys.readouterr().out)
    for flag, rng in FLAG_RANGES.items():
        assert rng.describe() in text, flag
    # the one exit-code table (vr-pc's too) stays in the help
    assert "exit codes (the same in haptic-pc and vr-pc):" in text
    for code, meaning in EXIT_MEANINGS.items():
        assert f"{int(code)} {_one_line(meaning)}" in text, code


def test_help_states_every_operator_parameters_range(capsys) -> None:
    from simulation.operator import PARAM_RANGES

    assert main(["--help"]) == 0
    text = _one_line(capsys.readouterr().out)
    stated = text[text.index("ranges: ") + 8 : text.index("--drum-slew DEG/S simulated")]
    groups = {}  # "start_deg, target_deg -10..190 deg; ..." -> {key: range text}
    for group in stated.split(";"):
        words = group.strip().split(" ")
        names = [w.rstrip(",") for w in words if w.rstrip(",") in PARAM_RANGES]
        for name in names:
            groups[name] = " ".join(words[len(names) :])
    assert set(groups) == set(PARAM_RANGES)
    for key, rng in PARAM_RANGES.items():
        assert groups[key] == rng.describe(), key


@pytest.mark.parametrize("flag", sorted(FLAG_RANGES))
@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e308", "-1e308", "abc"])
def test_bad_numeric_flag_is_one_line_naming_it_exit_2(capsys, flag, value) -> None:
    # f86380c: --seconds/--rate 1e308 -> OverflowError (exit 1); --drum-slew nan|inf and
    # --watchdog 1e308 were accepted
    assert main(["--port", "x", flag, value]) == ExitCode.CONFIG == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(f"haptic-pc: error: argument {flag}: '{value}' ")
    assert FLAG_RANGES[flag].describe().replace("%%", "%") in err


@pytest.mark.parametrize(
    ("flag", "value"),
    [
        ("--seconds", "1000001"), ("--rate", "0.5"), ("--rate", "20001"), ("--watchdog", "61"),
        ("--watchdog", "0"), ("--baud", "-1"), ("--baud", "0"), ("--baud", "9600.5"),
        ("--exchange-every", "0"), ("--exchange-every", "2.5"), ("--max-force-percent", "101"),
        ("--lead", "1.5"), ("--alpha-max", "51"), ("--drum-slew", "-1"),
        ("--handshake-timeout", "0"),
    ],
)  # fmt: skip
def test_numeric_flag_outside_its_range_exits_2(capsys, flag, value) -> None:
    assert main(["--port", "x", flag, value]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"argument {flag}: '{value}'" in err


def test_numeric_flags_at_their_range_ends_are_accepted() -> None:
    p = build_parser()
    for flag, rng in FLAG_RANGES.items():
        for end in (rng.hi,) if rng.lo_open else (rng.lo, rng.hi):
            text = str(int(end)) if rng.whole else repr(float(end))
            args = p.parse_args(["--port", "x", flag, text])
            assert getattr(args, flag[2:].replace("-", "_")) == end, flag


@pytest.mark.parametrize(
    ("param", "message"),
    [
        ("peak_speed_deg_s=nan", "--operator-param peak_speed_deg_s = nan is not finite"),
        ("peak_speed_deg_s=inf", "--operator-param peak_speed_deg_s = inf is not finite"),
        ("peak_speed_deg_s=1e308", "peak_speed_deg_s = 1e308 is out of range"),
        ("peak_speed_deg_s=0", "a positive number up to 20000 deg/s"),
        ("target_deg=-1e9", "target_deg = -1e9 is out of range; expected -10..190 deg"),
        ("start_s=fast", "start_s = fast is not a number"),
        ("warp=2", "warp: unknown parameter of 'fast_grasp'; known: start_deg"),
    ],
)
def test_bad_operator_param_is_one_line_exit_2(capsys, param, message) -> None:
    # f86380c: peak_speed_deg_s=nan|inf ran with beta NaN for the whole run, no message
    assert main(["--port", "x", "--operator-param", param]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert "calibrating" not in err  # refused before anything ran


def test_operator_param_taps_must_be_whole(capsys) -> None:
    assert main(["--port", "x", "--operator", "tap", "--operator-param", "taps=2.5"]) == 2
    assert "taps = 2.5 is not a whole number" in capsys.readouterr().err


def test_good_operator_params_reach_the_script(capsys) -> None:
    from haptic_pc.cli import operator_params

    got = operator_params("tap", [("taps", "20"), ("rate_hz", "2.5")])
    assert got == {"taps": 20, "rate_hz": 2.5} and isinstance(got["taps"], int)
    with pytest.raises(ValueError, match="unknown; known: edge"):
        operator_params("moonwalk", [])


@pytest.mark.integration
def test_port_held_by_cat_without_a_lock_exits_3_naming_it(socat_pair, spawn) -> None:
    # f86380c: a `cat` holding the pty was not detected; haptic-pc shared its bytes with it
    a, _ = socat_pair
    cat = spawn(["cat", a], name="cat")
    from shared.link import port_holders

    deadline = time.monotonic() + 10
    while not port_holders(a) and time.monotonic() < deadline:
        time.sleep(0.02)  # waiting for cat to have opened the pty, not a timed assertion
    hp = spawn([*HAPTIC, "--port", a, "--calibrate", "nominal", "--no-keys", "--seconds", "1"])
    assert hp.wait(30) == 3
    err = hp.stderr()
    assert f"pid {cat.pid} (cat " in err and "without a lock" in err and "Traceback" not in err
    assert not [ln for ln in hp.lines if ln.startswith("READY")]


def test_alpha_star_above_alpha_max_names_both_flags(capsys) -> None:
    assert main(["--port", "x", "--no-keys", "--alpha-star", "40", "--alpha-max", "30"]) == 2
    err = capsys.readouterr().err
    assert "--alpha-star 40 is above --alpha-max 30" in err and err.count("\n") == 1
