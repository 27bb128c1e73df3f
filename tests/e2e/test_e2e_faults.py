"""Fault injection on the running system: each fault a test, real processes on real ptys.

* vr-pc SIGKILLed in contact -> haptic-pc's watchdog puts it in the safe state;
* vr-pc restarted on the same pty -> a new HELLO is acknowledged, exchanges resume;
* socat killed -> both programs report link loss (exit 4, the one table of both --help);
* invalid bytes (every value, then random ones) in each direction -> counted, ignored;
* the foot switch released -> motor off in the same cycle;
* malformed scene files and bad flags -> a clear message and a non-zero exit.

Fault times are read from haptic-pc's own log (its time base), never from a
wall clock: e.g. "vr-pc was killed after the log showed hold for 0.3 s".
"""

from __future__ import annotations

import collections
import json
import math
import random
import signal
import sys
import time

import pytest

import protocol
from protocol import StatusCode
from shared.app import ExitCode
from shared.link import open_link

pytestmark = pytest.mark.integration

WATCHDOG_S = 0.25  # haptic-pc's default --watchdog
RETRACT_S = 0.3  # and --retract
GRASP_SOON = ("--operator", "grasp", "--operator-param", "start_s=0.3")


def _start_vr(spawn, e2e, port, stats=None, name="vr", *extra):
    vr = spawn(e2e.vr_args(port, stats, *e2e.RIGID, *extra), name=name)
    vr.wait_for_line("READY", 20)
    return vr


def _holding(row) -> bool:
    return row["mode"] == "hold" and row["motor_on"] == "1"


def _no_traceback(*children) -> None:
    for c in children:
        assert "Traceback" not in c.stderr(), c.stderr()[-3000:]


def test_vr_killed_in_contact_puts_haptic_in_safe_state_within_the_watchdog(
    socat_pair, spawn, e2e, tmp_path
) -> None:
    a, b = socat_pair
    log = tmp_path / "haptic.csv"
    vr = _start_vr(spawn, e2e, a)
    hp = spawn(e2e.haptic_args(b, log, 2.5, *GRASP_SOON), name="haptic")
    hp.wait_for_line("READY", 30)
    first = e2e.wait_for_row(log, _holding, 20, "the finger held at the surface")
    e2e.wait_for_row(
        log, lambda r: float(r["t_s"]) > float(first["t_s"]) + 0.3, 20, "0.3 s of contact"
    )
    vr.signal(signal.SIGKILL)
    vr.wait(10)
    t_kill = float(e2e.last_row(log)["t_s"])  # at or just after the kill, in log time
    assert hp.wait(30) == 0  # the pty stays up (socat): silence, not link loss
    _no_traceback(hp)
    rows = e2e.read_rows(log)
    t = rows.floats("t_s")
    wd = rows.flags("watchdog")
    k_kill = next(i for i, ti in enumerate(t) if ti >= t_kill)
    assert rows.cols["mode"][k_kill] == "hold"  # it was in contact when vr-pc died
    k_wd = wd.index(True)
    assert k_wd > k_kill and all(wd[k_wd:])  # tripped after the kill and stayed tripped
    # within the watchdog time: at most watchdog + one exchange period (the last
    # answer may have come up to one period before the kill) after the kill
    every = int(hp.wait_for_line("READY").split("exchange_every=")[1].split()[0])
    period_s = every / 1000.0
    reports_between = sum(1 for i in rows.report_rows() if k_kill <= i < k_wd)
    assert reports_between <= math.ceil((WATCHDOG_S + period_s) / period_s) + 1
    assert t[k_wd] - t_kill <= WATCHDOG_S + period_s + 0.01
    # the safe state: mode safe from that very cycle; the drum retracted to beta + 50
    assert all(m == "safe" for m in rows.cols["mode"][k_wd:])
    beta, gamma = rows.floats("beta_deg"), rows.floats("gamma_deg")
    assert gamma[k_wd] >= min(beta[k_wd] + 49.0, 179.0)
    # ... by position control for --retract, then the motor off for good
    for i in range(k_wd, len(rows)):
        if t[i] >= t[k_wd] + RETRACT_S + 0.002:
            assert rows.cols["motor_on"][i] == "0" and rows.cols["drive"][i] == "off"
    assert t[-1] > t[k_wd] + RETRACT_S + 0.1  # (the run lasted long enough to see it)
    err = hp.stderr()
    assert "link watchdog: no valid byte" in err and "safe state" in err


def test_vr_restarted_on_the_same_pty_handshakes_and_exchanges_resume(
    socat_pair, spawn, e2e, tmp_path
) -> None:
    a, b = socat_pair
    log = tmp_path / "haptic.csv"
    stats2 = tmp_path / "vr2.json"
    vr = _start_vr(spawn, e2e, a, None, "vr1")
    taps = ("--operator", "tap", "--operator-param", "taps=20")  # contact twice a second
    # 8 s: the kill, the watchdog, the probe's handshake and a new vr-pc's start take
    # 2-4 s beside another test's programs, and the re-armed device needs taps after it
    hp = spawn(e2e.haptic_args(b, log, 8.0, *taps), name="haptic")
    hp.wait_for_line("READY", 30)
    e2e.wait_for_row(log, _holding, 20, "contact")
    vr.signal(signal.SIGKILL)
    vr.wait(10)
    e2e.wait_for_row(log, lambda r: r["watchdog"] == "1", 10, "the watchdog trip")
    # the restarted peer's handshake: HELLO on the same pty, haptic-pc acknowledges
    probe = open_link(a)
    got = bytearray()
    try:
        deadline = time.monotonic() + 5.0
        while StatusCode.HELLO_ACK not in got and time.monotonic() < deadline:
            probe.send(int(StatusCode.HELLO))
            got += probe.receive(0.05)
    finally:
        probe.close()
    assert StatusCode.HELLO_ACK in got  # haptic-pc answered the new HELLO
    t_restart = float(e2e.last_row(log)["t_s"])
    vr2 = _start_vr(spawn, e2e, a, stats2, "vr2")
    t_ready = float(e2e.last_row(log)["t_s"])  # vr2 answers from here on (log time)
    assert hp.wait(30) == 0
    vr2.signal(signal.SIGTERM)
    assert vr2.wait(10) == 0
    _no_traceback(hp, vr2)
    rows = e2e.read_rows(log)
    t, wd, modes = rows.floats("t_s"), rows.flags("watchdog"), rows.cols["mode"]
    after = [i for i, ti in enumerate(t) if ti > t_restart]
    assert any(wd[i] for i in range(after[0])), "the watchdog tripped while vr-pc was gone"
    assert not wd[-1]  # recovered ...
    assert "hold" in [modes[i] for i in after if not wd[i]]  # ... re-armed, contact again
    err = hp.stderr()
    assert "link recovered" in err and err.count("armed: finger outside") >= 2
    # the new vr-pc answered what it was sent after it opened the port
    # the new vr-pc answered every report sent once it was up (one may be in flight
    # as its READY line is read), and none from before it opened the port
    reports_after = sum(1 for i in rows.report_rows() if t[i] > t_restart)
    reports_ready = sum(1 for i in rows.report_rows() if t[i] > t_ready)
    betas2 = json.loads(stats2.read_text())["betas"]
    assert reports_ready > 20
    assert reports_ready - 1 <= betas2 <= reports_after


def test_socat_killed_both_sides_report_link_loss_and_haptic_is_safe(spawn, e2e, tmp_path) -> None:
    a, b = str(tmp_path / "ttyA"), str(tmp_path / "ttyB")
    socat = spawn(["bash", e2e.SOCAT_PAIR, a, b], name="socat")
    socat.wait_for_line("PAIR ", 10)
    log = tmp_path / "haptic.csv"
    vr = _start_vr(spawn, e2e, a)
    hp = spawn(e2e.haptic_args(b, log, 10.0, *GRASP_SOON), name="haptic")
    hp.wait_for_line("READY", 30)
    e2e.wait_for_row(log, _holding, 20, "contact")
    socat.signal(signal.SIGKILL)  # socat and its wrapper script: the cable is cut
    # the one table of both --help texts: 4 = the link went away while running (haptic-pc
    # said 3 before the one shell)
    assert hp.wait(20) == ExitCode.LINK_LOST == 4
    assert vr.wait(20) == ExitCode.LINK_LOST
    _no_traceback(hp, vr)
    stats = e2e.stats_line(hp.lines)
    assert stats["exit_code"] == 4 and stats["reason"].startswith("link lost")
    assert "link lost" in hp.stderr() and "safe state: motor off" in hp.stderr()
    assert "link lost" in vr.stderr()
    rows = e2e.read_rows(log)
    assert not rows.torn  # the log is complete up to the loss
    assert rows.cols["mode"][-1] == "hold"  # it was holding the finger when the cable went


@pytest.mark.parametrize("mode", ["invalid-only", "alpha-then-invalid"])
def test_invalid_command_bytes_are_counted_and_never_move_the_actuator(
    socat_pair, spawn, e2e, tmp_path, mode
) -> None:
    """A fake vr_pc (a real process) answers every beta with invalid command bytes:
    every invalid value once, then random invalid ones. With ``alpha-then-invalid``
    each burst follows a valid alpha = 50 ("nothing in range"), so haptic-pc arms."""
    a, b = socat_pair
    log = tmp_path / "haptic.csv"
    peer = spawn(
        [sys.executable, e2e.FAKE_PEER, "--port", a, "--mode", mode, "--burst", "16"], name="peer"
    )
    peer.wait_for_line("READY", 20)
    # an exchange every 100 cycles: the last burst arrives 100 ms before the run ends,
    # so every byte the peer sent is read (and counted) by haptic-pc
    hp = spawn(e2e.haptic_args(b, log, 2.0, *GRASP_SOON, "--exchange-every", "100"), name="haptic")
    assert hp.wait(40) == 0
    assert peer.wait(20) == 0
    _no_traceback(hp, peer)
    sent = json.loads(peer.lines[-1])
    assert sent["every_invalid_value_sent"] and sent["stop_received"]
    stats = e2e.stats_line(hp.lines)
    assert stats["invalid_bytes"] == sent["invalid_sent"] > 100  # every one counted
    rows = e2e.read_rows(log)
    modes = set(rows.cols["mode"])
    assert "force" not in modes and "hold" not in modes
    assert set(rows.cols["force_pct"]) == {""}
    assert all(d == 0.0 for d in rows.floats("duty"))
    assert "force" not in set(rows.cols["drive"])
    if mode == "invalid-only":
        # no valid command ever arrived: the safe start never passed, motor off throughout
        assert modes == {"safe"} and set(rows.cols["cmd_byte"]) == {""}
        assert set(rows.cols["motor_on"]) == {"0"} and set(rows.cols["drive"]) == {"off"}
        assert set(rows.cols["watchdog"]) == {"0"}  # never armed, so never "lost"
    else:
        # only the valid byte is ever the latest command; free motion, position control
        assert set(rows.cols["cmd_byte"]) <= {"", str(protocol.ALPHA_MAX_DEG)}
        assert "free" in modes and set(rows.cols["watchdog"]) == {"0"}


def _handshake(link) -> None:
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        link.send(int(StatusCode.HELLO))
        if StatusCode.HELLO_ACK in link.receive(0.05):
            return
    raise AssertionError("vr-pc did not acknowledge HELLO")


def _drain(link, quiet_s: float = 0.3) -> bytes:
    """Everything that arrives until the link has been quiet for ``quiet_s``."""
    out = bytearray()
    while True:
        chunk = link.receive(quiet_s)
        if not chunk:
            return bytes(out)
        out += chunk


def test_invalid_report_bytes_are_counted_and_get_no_reply(socat_pair, spawn, e2e, tmp_path):
    """A fake haptic_pc (this test, on the pty) sends vr-pc every invalid report value,
    then a seeded random stream of all 256 values; invalid ones are counted and
    never answered, every beta gets exactly one reply and every HELLO its ACK."""
    a, b = socat_pair
    stats = tmp_path / "vr.json"
    vr = _start_vr(spawn, e2e, a, stats)
    invalid = [x for x in range(256) if isinstance(protocol.decode_report(x), protocol.Invalid)]
    # 181 betas; 50 report-direction status codes: 12 for one finger (issue 24 added the
    # local coding's announcement), for several the 4 finger-count offers and the 10
    # frame codes (8 starts, announce, end), the 20 exchange-period codes (12 first
    # codes, 8 second codes) and the 4 mechanism offers
    assert len(invalid) == 256 - 181 - 50
    link = open_link(b)
    try:
        _handshake(link)
        _drain(link)
        for x in invalid:
            link.send(x)
        assert _drain(link) == b""  # no reply to any of them
        link.send(30)  # a valid beta is answered (alpha = 60 - 30), so vr-pc is alive
        first = _drain(link)  # the reply, then the surface-class announcement (not a reply)
        assert first == bytes([30, int(StatusCode.SURFACE_RIGID)])
        rng = random.Random(6)
        stream = [rng.randrange(256) for _ in range(3000)]
        kinds = collections.Counter(type(protocol.decode_report(x)).__name__ for x in stream)
        hellos = stream.count(StatusCode.HELLO)
        # a coding announcement right after a HELLO is answered too (CODING_ACCEPTED)
        codings = {int(c) for c in protocol.CODING_NAMES}
        answered = sum(
            1
            for x, y in zip(stream, stream[1:], strict=False)
            if x == StatusCode.HELLO and y in codings
        )
        # ... and a finger-count or mechanism offer right after those two is refused
        # (a one-finger vr-pc)
        offers = {int(c) for c in (*protocol.OFFER_FINGERS, *protocol.OFFER_MECHANISMS)}
        answered += sum(
            1
            for x, y, z in zip(stream, stream[1:], stream[2:], strict=False)
            if x == StatusCode.HELLO and y in codings and z in offers
        )
        t0 = time.monotonic()
        for x in stream:
            link.send(x)
        replies = _drain(link, 0.5)
        elapsed_s = time.monotonic() - t0
    finally:
        link.close()
    vr.signal(signal.SIGTERM)
    assert vr.wait(10) == 0
    _no_traceback(vr)
    doc = json.loads(stats.read_text())
    random_invalid = collections.Counter(x for x in stream if x in invalid)
    assert doc["invalid"] == len(invalid) + kinds["Invalid"]
    want = collections.Counter(invalid) + random_invalid
    assert {int(k): v for k, v in doc["invalid_by_byte"].items()} == dict(want)
    assert doc["betas"] == 1 + kinds["FingerAngle"]
    # one reply per beta, one HELLO_ACK per HELLO and one CODING_ACCEPTED per coding
    # announcement right after a HELLO; nothing for the invalid bytes; surface-class
    # announcements are not replies: one after each STOP or HELLO (the model starts
    # afresh), else at most one a second (under the local coding, which a random HELLO +
    # CODING_LOCAL pair switches on, each carries the surface's K and B after the class:
    # those bytes belong to the announcement, issue 24)
    classes = (StatusCode.SURFACE_RIGID, StatusCode.SURFACE_SOFT)
    announced = sum(1 for x in replies if x in classes)
    assert replies.count(StatusCode.STIFFNESS) <= announced  # K and B only with a class
    assert announced <= stream.count(StatusCode.STOP) + hellos + math.ceil(elapsed_s) + 1
    replies = bytes(x for x in replies if x not in protocol.ANNOUNCEMENTS)
    assert len(replies) == kinds["FingerAngle"] + hellos + answered
    assert replies.count(StatusCode.HELLO_ACK) == hellos


def test_foot_switch_released_turns_the_motor_off_in_the_same_cycle(
    socat_pair, spawn, e2e, tmp_path
) -> None:
    a, b = socat_pair
    log = tmp_path / "haptic.csv"
    vr = _start_vr(spawn, e2e, a)
    hp = spawn(e2e.haptic_args(b, log, 2.0, *GRASP_SOON, "--foot-switch", "1.5:up"), name="haptic")
    assert hp.wait(40) == 0
    vr.signal(signal.SIGTERM)
    assert vr.wait(10) == 0
    _no_traceback(hp, vr)
    rows = e2e.read_rows(log)
    foot = rows.flags("foot_switch")
    k = foot.index(False)
    assert rows.floats("t_s")[k] >= 1.5 and all(not f for f in foot[k:])
    assert rows.cols["mode"][k - 1] == "hold" and rows.cols["motor_on"][k - 1] == "1"
    # off in the very cycle the pedal reads released, and it stays off
    assert set(rows.cols["motor_on"][k:]) == {"0"}
    assert set(rows.cols["drive"][k:]) == {"off"} and set(rows.cols["mode"][k:]) == {"safe"}
    assert "motor off: foot switch released" in hp.stderr()


MALFORMED_TOML = "[world\ninitial_deg = 20\n"
BAD_VALUE_TOML = '[surface]\nposition_deg = "sixty"\n'


@pytest.mark.parametrize(
    ("program", "argv", "codes", "message"),
    [
        ("haptic", ["--scene", "{malformed}"], {2}, "not valid TOML"),
        ("haptic", ["--scene", "{bad_value}"], {2}, "unknown table"),
        ("haptic", ["--scene", "{missing}"], {2}, "missing.toml"),
        ("haptic", ["--rate", "-3"], {2}, "argument --rate"),
        ("haptic", ["--exchange-hz", "11", "--exchange-every", "10"], {2}, "not allowed with"),
        ("haptic", ["--foot-switch", "1.0:sideways"], {2}, "foot switch event"),
        ("haptic", ["--controller", "magic"], {2}, "invalid choice"),
        ("haptic", ["--operator-param", "speed"], {2}, "KEY=VALUE"),
        ("vr", ["--scene", "{malformed}"], {2}, "not valid TOML"),
        ("vr", ["--scene", "{bad_value}"], {2}, "must be a number"),
        ("vr", ["--surface", "200"], {2}, "0..180"),
        ("vr", ["--stiffness", "stiff"], {2}, "is not a number"),
        ("vr", ["--no-window", "--screenshot", "x.png"], {2}, "needs a window"),
        ("vr", ["--fps", "0"], {2}, "positive"),
        # issue 11: values that crashed or were accepted before
        ("haptic", ["--seconds", "1e308"], {2}, "argument --seconds: '1e308' is out of range"),
        ("haptic", ["--rate", "1e308"], {2}, "argument --rate: '1e308' is out of range"),
        ("haptic", ["--drum-slew", "nan"], {2}, "argument --drum-slew: 'nan' is not finite"),
        ("haptic", ["--watchdog", "1e308"], {2}, "argument --watchdog: '1e308'"),
        ("haptic", ["--operator-param", "peak_speed_deg_s=inf"], {2},
         "--operator-param peak_speed_deg_s = inf is not finite"),
        ("haptic", ["--scene", "{empty}"], {2}, "empty scene file"),
        ("haptic", ["--scene", "{binary}"], {2}, "not UTF-8 text"),
        ("haptic", ["--scene", "{directory}"], {2}, "is a directory"),
        ("vr", ["--fingertip-length", "1e308"], {2}, "argument --fingertip-length: '1e308'"),
        ("vr", ["--baud", "-1"], {2}, "argument --baud: '-1' is out of range"),
        ("vr", ["--baud", "0"], {2}, "argument --baud: '0' is out of range"),
        ("vr", ["--size", "99999x99999"], {2}, "expected 320x240 to 8192x8192"),
        ("vr", ["--scene", "{binary}"], {2}, "not UTF-8 text"),
        # the one shell's flags, the same in both programs
        ("haptic", ["--realtime", "inf"], {2}, "argument --realtime: 'inf' is not finite"),
        ("vr", ["--realtime", "inf"], {2}, "argument --realtime: 'inf' is not finite"),
        ("haptic", ["--seconds", "nan"], {2}, "argument --seconds: 'nan' is not finite"),
        ("vr", ["--seconds", "nan"], {2}, "argument --seconds: 'nan' is not finite"),
        ("vr", ["--duration", "-1"], {2}, "argument --duration: '-1' is out of range"),
    ],
)  # fmt: skip
def test_bad_scene_files_and_flags_give_a_clear_error_and_nonzero_exit(
    spawn, e2e, tmp_path, program, argv, codes, message
) -> None:
    (tmp_path / "malformed.toml").write_text(MALFORMED_TOML)
    (tmp_path / "bad_value.toml").write_text(BAD_VALUE_TOML)
    (tmp_path / "empty.toml").write_text("")
    (tmp_path / "binary.toml").write_bytes(bytes(range(256)) * 4)
    (tmp_path / "scenes").mkdir()
    names = {
        "malformed": str(tmp_path / "malformed.toml"),
        "bad_value": str(tmp_path / "bad_value.toml"),
        "missing": str(tmp_path / "missing.toml"),
        "empty": str(tmp_path / "empty.toml"),
        "binary": str(tmp_path / "binary.toml"),
        "directory": str(tmp_path / "scenes"),
    }
    argv = [x.format(**names) for x in argv]
    port = str(tmp_path / "no-such-port")  # never reached: the error comes first
    if program == "haptic":
        args = [e2e.HAPTIC, "--port", port, "--no-keys", "--seconds", "1", *argv]
    else:
        args = [e2e.VR, "--port", port, *argv]
        if "--no-window" not in argv:
            args.append("--no-window")
    child = spawn(args, name=program)
    rc = child.wait(30)
    err = child.stderr()
    assert rc in codes, err
    assert message in err
    assert "Traceback" not in err
    assert len([ln for ln in err.splitlines() if "error:" in ln]) == 1, err  # one line
    assert not [ln for ln in child.lines if ln.startswith("READY")]  # never got going


def test_vr_frozen_twice_mid_taps_relatches_only_at_the_surface(
    socat_pair, spawn, e2e, tmp_path
) -> None:
    """Issue 11, item 1, with real processes: ``kill -STOP`` / ``-CONT`` vr-pc.

    Two stalls (0.5 s and 1.0 s, both longer than the watchdog) at two moments
    of the taps. The backlog of replies arrives in one read after each; every
    latch after the link recovered must put the drum at the surface (60 deg)
    within 1 deg, for the rest of the run.
    """
    a, b = socat_pair
    log = tmp_path / "haptic.csv"
    vr = _start_vr(spawn, e2e, a, None)
    # the run: taps rest at 30 deg (alpha = alpha* = 30), so a latch made
    # after a stall is never released again: a wrong one stays for the whole run
    taps = ("--operator", "tap", "--operator-param", "taps=20")
    hp = spawn(e2e.haptic_args(b, log, 9.0, *taps), name="haptic")
    hp.wait_for_line("READY", 30)
    e2e.wait_for_row(log, _holding, 20, "contact")
    stalls = []
    for stall_s, pause_s in ((0.5, 0.77), (1.0, 0.0)):
        t0 = float(e2e.last_row(log)["t_s"])
        vr.signal(signal.SIGSTOP)
        time.sleep(stall_s)  # the stall itself (nothing is asserted about time)
        vr.signal(signal.SIGCONT)
        stalls.append((t0, float(e2e.last_row(log)["t_s"])))
        time.sleep(pause_s + 1.5)  # into another phase of a tap
    assert hp.wait(40) == 0, hp.stderr()[-3000:]
    vr.signal(signal.SIGTERM)
    assert vr.wait(10) == 0
    _no_traceback(hp, vr)
    rows = e2e.read_rows(log)
    t, wd = rows.floats("t_s"), rows.flags("watchdog")
    gamma, modes, cmd = rows.floats("gamma_deg"), rows.cols["mode"], rows.ints("cmd_byte")
    assert "link recovered" in hp.stderr()
    for start, end in stalls:
        assert any(w for w, ti in zip(wd, t, strict=True) if start <= ti <= end + 0.5)
    # from the first fresh pre-contact code after each stall on, every latch is the surface
    for _, end in stalls:
        first = next(  # a new command byte, after the stall: a fresh reply
            i for i in range(1, len(t)) if t[i] > end and not wd[i] and cmd[i] != cmd[i - 1]
            and cmd[i] is not None and cmd[i] <= protocol.ALPHA_MAX_DEG
        )  # fmt: skip
        held = [gamma[i] for i in range(first, len(t)) if modes[i] in ("hold", "force")]
        assert len(held) > 300, "the taps after the stall latched again"
        assert max(abs(g - e2e.SURFACE_DEG) for g in held) <= 1.0


def test_vr_pc_says_peer_silent_when_haptic_pc_is_killed(socat_pair, spawn, e2e, tmp_path):
    """Issue 11, item 8: vr-pc ran on for seconds after haptic-pc was SIGKILLed."""
    a, b = socat_pair
    log = tmp_path / "haptic.csv"
    vr = _start_vr(spawn, e2e, a, None)
    hp = spawn(e2e.haptic_args(b, log, 30.0, *GRASP_SOON), name="haptic")
    hp.wait_for_line("READY", 30)
    e2e.wait_for_row(log, _holding, 20, "contact")
    assert "peer silent" not in vr.stderr()
    hp.signal(signal.SIGKILL)
    hp.wait(10)
    deadline = time.monotonic() + 10.0
    while "peer silent" not in vr.stderr():
        assert time.monotonic() < deadline, vr.stderr()[-2000:]
        time.sleep(0.05)
    vr.signal(signal.SIGTERM)
    assert vr.wait(10) == 0
    assert vr.stderr().count("peer silent") == 1  # said once, not once per poll
    _no_traceback(vr)
