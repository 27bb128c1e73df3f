"""vr-pc as a program: --help, exit codes, the READY line, a real process on socat ptys."""

import io
import json
import re
import signal
import subprocess
import sys
import time

import pytest

from protocol import Invalid, StatusCode, decode_command
from shared.app import EXIT_MEANINGS, ExitCode
from vr_pc import cli

READY = re.compile(
    r"^READY vr_pc port=(?P<port>\S+) pid=(?P<pid>\d+) surface_deg=(?P<s>\S+) "
    r"stiffness_n_per_m=(?P<k>\S+) damping_n_s_per_m=(?P<b>\S+) coding=(?P<coding>\S+) "
    r"window=(?P<window>none|headless|display)$"
)


def test_help_is_complete(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    for flag in (
        "--port", "--surface", "--stiffness", "--damping", "--menu", "--scene", "--coding",
        "--f-max", "--fingertip-length", "--headless", "--no-window", "--screenshot",
        "--screenshot-every", "--fps", "--handshake-timeout", "--seconds", "--stats-json",
        "READY vr_pc port=PORT", "exit codes (the same in haptic-pc and vr-pc):",
        "keys in the window", "--version", "--verbose", "--quiet", "--realtime PRIO|off",
    ):  # fmt: skip
        assert flag in out, flag
    assert "--duration" not in out  # the deprecated alias works but is not offered
    text = " ".join(out.split())
    for code, meaning in EXIT_MEANINGS.items():
        assert f"{int(code)} {' '.join(meaning.split())}" in text, code


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        ([], "--port"),
        (["--port", "x", "--surface", "abc"], "not a number"),
        (["--port", "x", "--coding", "decaff-c"], "invalid choice"),
        (["--port", "x", "--surface", "181", "--no-window"], "argument --surface: '181'"),
        (["--port", "x", "--stiffness", "-1", "--no-window"], "argument --stiffness: '-1'"),
        (["--port", "x", "--alpha-max", "60", "--no-window"], "argument --alpha-max: '60'"),
        (["--port", "x", "--no-window", "--screenshot", "a.png"], "needs a window"),
        (["--port", "x", "--screenshot-every", "2"], "needs --screenshot"),
        (["--port", "x", "--scene", "/nonexistent.toml", "--no-window"], "cannot read"),
    ],
)
def test_usage_errors_exit_2(capsys, argv, message):
    assert cli.main(argv) == ExitCode.CONFIG
    assert message in capsys.readouterr().err


def test_port_unavailable_exits_3(capsys):
    assert cli.main(["--port", "/nonexistent/ttyVR", "--no-window"]) == ExitCode.PORT
    err = capsys.readouterr()
    assert "cannot open serial port '/nonexistent/ttyVR'" in err.err
    assert err.out == ""  # no READY


def test_menu_with_no_input_exits_2(capsys, monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.StringIO(""))
    assert cli.main(["--port", "x", "--menu", "--no-window"]) == ExitCode.CONFIG
    assert "menu aborted" in capsys.readouterr().err


def test_menu_talks_on_stderr_and_stdout_stays_clean():
    answers = "abc\n45\n\n\n\n\n\ny\n"  # a bad entry, 45 deg, keep the rest, confirm
    res = subprocess.run(
        [sys.executable, "-m", "vr_pc", "--port", "/nonexistent/ttyVR", "--menu", "--no-window"],
        input=answers, capture_output=True, text=True, timeout=30,
    )  # fmt: skip
    assert res.returncode == ExitCode.PORT
    assert res.stdout == ""
    assert "Surface position (0..180 deg) [60]:" in res.stderr
    assert "'abc' is not a number" in res.stderr
    assert "surface 45 deg, K 7142 N/m" in res.stderr


@pytest.mark.integration
def test_real_process_answers_over_socat(socat_pair, spawn, vrkit, tmp_path):
    a, b = socat_pair
    stats = tmp_path / "stats.json"
    vr = spawn(
        [*vrkit.VR, "--port", a, "--surface", "60", "--stiffness", "7142", "--damping", "0",
         "--no-window", "--stats-json", str(stats)],
        name="vr",
    )  # fmt: skip
    m = READY.match(vr.wait_for_line("READY", timeout_s=30))
    assert m, vr.lines
    assert m["port"] == a and int(m["pid"]) == vr.pid and m["window"] == "none"
    assert (m["s"], m["k"], m["b"], m["coding"]) == ("60", "7142", "0", "decaff-a")
    assert len([ln for ln in vr.lines if ln.strip()]) == 1  # nothing else on stdout

    peer = vrkit.Peer(b)
    try:
        peer.handshake()
        assert peer.exchange(40) == 20  # alpha = 20 deg
        assert peer.exchange(59) == 1
        assert peer.exchange(60) == 51  # the 1 deg switch-over: F = 0 %
        assert peer.exchange(61) == 151  # 9.97 N -> 100 %
        assert peer.exchange(int(StatusCode.HELLO)) == int(StatusCode.HELLO_ACK)  # re-handshake
        peer.link.send(int(StatusCode.MODE_HOLD))
        peer.link.send(200 - 5)  # reserved: counted as invalid
        assert peer.receive_all(0.2) == b""  # no reply to status or invalid bytes
        assert peer.exchange(45) == 15
        vr.signal(signal.SIGTERM)
        assert vr.wait(10) == ExitCode.OK
        assert int(StatusCode.STOP) in peer.receive_all(0.3)  # a clean stop says so
    finally:
        peer.close()
    doc = json.loads(stats.read_text())
    # the same statistics on stdout, the last line after READY
    assert vr.lines[-1].startswith("STATS ") and json.loads(vr.lines[-1][6:]) == doc
    assert doc["betas"] == 5 and doc["invalid"] == 1 and doc["hellos"] == 2
    assert doc["reply_latency"]["count"] == 5
    assert doc["reply_latency"]["median_s"] <= doc["reply_latency"]["max_s"]
    assert "5 betas answered; reply latency median" in vr.stderr()


@pytest.mark.integration
def test_link_lost_exits_4(spawn, vrkit, tmp_path):
    a, b = str(tmp_path / "A"), str(tmp_path / "B")
    socat = spawn(["bash", str(vrkit.REPO / "tools" / "socat_pair.sh"), a, b], name="socat")
    socat.wait_for_line("PAIR ", timeout_s=10)
    vr = spawn([*vrkit.VR, "--port", a, "--no-window"], name="vr")
    vr.wait_for_line("READY", timeout_s=30)
    socat.stop()  # the cable is pulled
    assert vr.wait(10) == ExitCode.LINK_LOST == 4
    assert vr.stderr().count("link lost") == 1  # said once, by the CLI with the exit code


@pytest.mark.integration
def test_no_hello_exits_6(socat_pair, spawn, vrkit):
    a, _ = socat_pair
    vr = spawn([*vrkit.VR, "--port", a, "--no-window", "--handshake-timeout", "0.3"], name="vr")
    vr.wait_for_line("READY", timeout_s=30)
    assert vr.wait(10) == ExitCode.HANDSHAKE == 6
    assert "no HELLO" in vr.stderr()


@pytest.mark.integration
@pytest.mark.parametrize("flag", ["--seconds", "--duration"])
def test_seconds_ends_a_scripted_run(socat_pair, spawn, vrkit, tmp_path, flag):
    a, _ = socat_pair
    scene = tmp_path / "scene.toml"
    scene.write_text('[surface]\nposition_deg = 45\n[contact]\ncoding = "decaff-b"\n')
    vr = spawn([*vrkit.VR, "--port", a, "--no-window", "--scene", str(scene),
                flag, "0.3"], name="vr")  # fmt: skip
    m = READY.match(vr.wait_for_line("READY", timeout_s=30))
    assert m and m["s"] == "45" and m["coding"] == "decaff-b"
    assert vr.wait(10) == ExitCode.OK
    deprecated = "vr-pc: warning: --duration is deprecated: use --seconds"
    assert (deprecated in vr.stderr()) == (flag == "--duration")


# -- every numeric flag checked: finite, in its stated range, one line, exit 2 ---------------


def test_help_states_every_numeric_flags_range(capsys):
    assert cli.main(["--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for flag, rng in cli.FLAG_RANGES.items():
        assert rng.describe() in text, flag
    assert "320x240 to 8192x8192 pixels" in text


@pytest.mark.parametrize("flag", sorted(cli.FLAG_RANGES))
@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e308", "-1e308", "abc"])
def test_bad_numeric_flag_is_one_line_naming_it_exit_2(capsys, flag, value):
    # f86380c: --fingertip-length 1e308 ran (the responder died on the second beta)
    assert cli.main(["--port", "x", "--no-window", flag, value]) == ExitCode.CONFIG == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(f"vr-pc: error: argument {flag}: '{value}' ")
    assert cli.FLAG_RANGES[flag].describe() in err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        # f86380c: "check the path and that nothing else holds the port"
        (["--baud", "-1"], "argument --baud: '-1' is out of range; expected a whole number 50.."),
        # f86380c: accepted
        (["--baud", "0"], "argument --baud: '0' is out of range"),
        (["--baud", "9600.5"], "argument --baud: '9600.5' is not a whole number"),
        # f86380c: "size must be at least 320x240"
        (["--size", "99999x99999"], "'99999x99999' is out of range; expected 320x240 to 8192x8192"),
        (["--size", "100x100"], "'100x100' is out of range; expected 320x240 to 8192x8192"),
        (["--fingertip-length", "1e308"], "'1e308' is out of range; expected 0.01..0.5 m"),
        (["--fingertip-length", "0"], "'0' is out of range; expected 0.01..0.5 m"),
        (["--f-max", "0"], "a positive number up to 1000 N"),
        (["--stiffness", "1e8"], "expected 0..10000000 N/m"),
        (["--realtime", "100"], "a whole number 1..99 or off"),
        (["--realtime", "inf"], "argument --realtime: 'inf' is not finite"),
        # --seconds 0 = until stopped (the old --duration refused 0)
        (["--seconds", "-1"], "argument --seconds: '-1' is out of range; expected 0..1000000 s"),
        (["--duration", "nan"], "argument --duration: 'nan' is not finite"),
    ],
)
def test_flags_outside_their_range_name_the_range(capsys, argv, message):
    assert cli.main(["--port", "x", "--no-window", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert "check the path" not in err


def test_flags_at_their_range_ends_are_accepted():
    p = cli.build_parser()
    for flag, rng in cli.FLAG_RANGES.items():
        for end in (rng.hi,) if rng.lo_open else (rng.lo, rng.hi):
            text = str(int(end)) if rng.whole else repr(float(end))
            args = p.parse_args(["--port", "x", flag, text])
            assert getattr(args, flag[2:].replace("-", "_")) == end, flag
    assert p.parse_args(["--port", "x", "--size", "8192x8192"]).size == (8192, 8192)
    assert p.parse_args(["--port", "x", "--size", "320x240"]).size == (320, 240)


def test_flag_ranges_are_the_contact_models_own():
    from vr_pc.contact_model import ContactParams, Surface

    r = cli.FLAG_RANGES
    # the ends the CLI accepts, the model accepts; one step past, it refuses
    Surface(r["--surface"].hi, r["--stiffness"].hi, r["--damping"].hi)
    ContactParams(f_max_n=r["--f-max"].hi, fingertip_length_m=r["--fingertip-length"].hi)
    ContactParams(fingertip_length_m=r["--fingertip-length"].lo, zone_depth_deg=180.0)
    for bad in (
        lambda: Surface(60, r["--stiffness"].hi * 1.01, 0),
        lambda: Surface(60, 0, r["--damping"].hi * 1.01),
        lambda: ContactParams(fingertip_length_m=1e308),
        lambda: ContactParams(f_max_n=r["--f-max"].hi * 1.01),
    ):
        with pytest.raises(ValueError):
            bad()


def test_extreme_settings_answer_every_beta_with_a_valid_command():
    # the issue's --fingertip-length 1e308 died on the second beta; at the stated
    # extremes every beta, however fast it follows the last, gets a valid command
    from vr_pc.contact_model import ContactModel, ContactParams, Surface

    r = cli.FLAG_RANGES
    for length in (r["--fingertip-length"].lo, r["--fingertip-length"].hi):
        for coding in ("decaff-a", "decaff-b"):
            model = ContactModel(
                Surface(0.0, r["--stiffness"].hi, r["--damping"].hi),
                ContactParams(
                    f_max_n=r["--f-max"].lo + 1e-3, fingertip_length_m=length, coding=coding
                ),
            )
            t = 0.0
            for k in range(2000):
                beta = (k * 97) % 181
                t += 1e-6 if k % 2 else 1.0
                byte = model.respond(beta, t)
                assert byte is not None and 0 <= byte <= 255
                assert not isinstance(decode_command(byte), Invalid)


@pytest.mark.integration
def test_port_held_by_cat_without_a_lock_exits_3_naming_it(socat_pair, spawn, vrkit):
    # f86380c: a `cat` holding the pty was not detected
    from shared.link import port_holders

    a, _ = socat_pair
    cat = spawn(["cat", a], name="cat")
    deadline = time.monotonic() + 10
    while not port_holders(a) and time.monotonic() < deadline:
        time.sleep(0.02)  # waiting for cat to have the pty open, not a timed assertion
    vr = spawn([*vrkit.VR, "--port", a, "--no-window"], name="vr")
    assert vr.wait(30) == ExitCode.PORT
    err = vr.stderr()
    assert f"pid {cat.pid} (cat " in err and "without a lock" in err and "Traceback" not in err
    assert not [ln for ln in vr.lines if ln.startswith("READY")]


@pytest.mark.parametrize("port", ["loop://", "LOOP://?logging=debug"])
def test_a_loopback_port_is_refused_in_one_line(capsys, port):
    """Issue 26: vr-pc waited for ever on loop:// for a HELLO that can never come."""
    assert cli.main(["--port", port, "--no-window"]) == ExitCode.HANDSHAKE
    err = capsys.readouterr()
    lines = [ln for ln in err.err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "loopback returns what vr_pc sends" in lines[0], lines
    assert err.out == ""  # no READY


@pytest.mark.integration
def test_stop_from_haptic_pc_ends_vr_pc_cleanly_and_silences_are_counted(
    socat_pair, spawn, vrkit, tmp_path
):
    a, b = socat_pair
    stats = tmp_path / "stats.json"
    vr = spawn([*vrkit.VR, "--port", a, "--no-window", "--stats-json", str(stats)], name="vr")
    vr.wait_for_line("READY", timeout_s=30)
    peer = vrkit.Peer(b)
    try:
        peer.handshake()
        assert peer.exchange(40) == 20
        time.sleep(0.7)  # longer than vr-pc's watchdog (0.5 s): one silence
        assert peer.exchange(41) == 19
        peer.link.send(int(StatusCode.STOP))
        assert vr.wait(10) == ExitCode.OK  # a clean stop, as in haptic-pc
    finally:
        peer.close()
    err = vr.stderr()
    assert err.count("haptic_pc sent STOP") == 1
    # the silence before the STOP was said; after the deliberate STOP nothing is
    assert err.count("peer silent") == 1 and err.index("peer silent") < err.index("sent STOP")
    doc = json.loads(stats.read_text())
    assert doc["silences"] == 1 and doc["peer_stopped"] is True and doc["betas"] == 2
