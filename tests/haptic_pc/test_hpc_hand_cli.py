"""haptic-pc --fingers N: flags, exit codes, and real runs over a socat pair.

The display end is ``python -m shared.framed_peer --role display`` (a real
process answering every report frame, finger i's slot by
``framed_peer.reply_for(i, beta)``), so a reply that reached the wrong finger
is seen in that finger's log column.
"""

from __future__ import annotations

import json
import sys

import pytest

import protocol
from haptic_pc.cli import main
from haptic_pc.hand_log import finger_rows
from shared.app import ExitCode
from shared.framed_peer import reply_for

HAPTIC = [sys.executable, "-m", "haptic_pc"]


def _peer(port: str, *extra: str) -> list[str]:
    return [sys.executable, "-m", "shared.framed_peer", "--port", port, "--role", "display",
            "--timeout", "30", *extra]  # fmt: skip


def test_help_names_the_hand_flags(capsys) -> None:
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    for flag in ("--fingers N", "--finger-stagger", "--finger-param", "--sensor-fault",
                 "finger1_beta_deg", "one foot switch"):  # fmt: skip
        assert flag in text, flag


@pytest.mark.parametrize("value", ["0", "6", "2.5", "nan", "inf", "three"])
def test_bad_finger_counts_exit_2_naming_the_flag(capsys, value) -> None:
    assert main(["--port", "x", "--fingers", value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--fingers" in err[0], err


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--fingers", "3", "--device", "firmata", "--board", "x"], "drives one finger"),
        (["--fingers", "2", "--device", "replay", "--replay-log", "x"], "drives one finger"),
        (["--fingers", "3", "--scene", "hard_grazing_tap"], "a --scene describes one finger"),
        (["--fingers", "3", "--finger-param", "4:press_deg=70"], "finger 4 does not exist"),
        (["--fingers", "3", "--sensor-fault", "5:1.0"], "finger 5 does not exist with --fingers 3"),
        (["--fingers", "2", "--finger-param", "1:press_deg=500"], "press_deg"),
        (["--fingers", "2", "--finger-param", "1:bogus=1"], "bogus"),
        (["--fingers", "2", "--sensor-fault", "1:soon"], "--sensor-fault 1"),
        (["--fingers", "2", "--sensor-fault", "1:0.5:stuk"], "unknown kind 'stuk'"),
        (["--fingers", "2", "--sensor-fault", "2:inf:nan"], "--sensor-fault 2:T"),
        (["--sensor-fault", "1:0.5"], "it needs --fingers 2..5"),  # was taken and ignored
        (["--fingers", "2", "--calibrate", "nominal"], "calibrated scripted"),
    ],
)
def test_hand_configuration_errors_exit_2_in_one_line(capsys, argv, says) -> None:
    rc = main(["--port", "x", "--no-keys", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == ExitCode.CONFIG == 2, err
    assert len(err) == 1 and says in err[0], err


def test_finger_items_are_checked_by_argparse(capsys) -> None:
    for bad in ("x:press_deg=1", "0:press_deg=1", "6:press_deg=1", "press_deg=1"):
        assert main(["--port", "x", "--fingers", "2", "--finger-param", bad]) == 2
        assert "--finger-param" in capsys.readouterr().err


@pytest.mark.integration
def test_three_fingers_against_a_framed_display_each_reply_to_its_finger(
    socat_pair, spawn, tmp_path
) -> None:
    """Real processes: frames flow both ways; every command a finger acted on is the
    display's answer for that finger and one of its own betas; finger 2's sensor
    fails at 1.0 s and only finger 2 goes safe; the run ends cleanly with STOP."""
    a, b = socat_pair
    display = spawn(_peer(a), name="display")
    display.wait_for_line("READY ")
    log = tmp_path / "hand.csv"
    hp = spawn(
        [*HAPTIC, "--port", b, "--fingers", "3", "--operator", "tap", "--seconds", "2",
         "--log", str(log), "--no-keys", "--realtime", "off", "--watchdog", "2",
         "--sensor-fault", "2:1.0", "--finger-param", "3:press_deg=70"],
        name="haptic",
    )  # fmt: skip
    ready = hp.wait_for_line("READY ", timeout_s=60)
    assert "fingers=3" in ready
    assert hp.wait(90) == 0, hp.stderr()
    assert display.wait(30) == 0, display.stderr()
    stats = json.loads(hp.wait_for_line("STATS ").removeprefix("STATS "))
    assert stats["fingers"] == 3 and stats["invalid_bytes"] == 0
    link = stats["link"]
    assert link["frames_sent"] > 20 and link["frames_received"] > 20
    assert link["frames_lost"] == 0 and link["unpaired_replies"] == 0
    shown = json.loads(display.lines[-1])
    assert shown["fingers"] == 3 and shown["frames_lost"] == 0 and shown["frames"] > 20
    err = hp.stderr()
    assert "vr-pc accepts 3 fingers" in err
    assert "finger 2: channel fault: bend pot out of range" in err
    assert "finger 1: channel fault" not in err and "finger 3: channel fault" not in err
    assert "finger 1: rate" not in err and "; finger 3: " in err  # per-finger progress

    meta = json.loads((tmp_path / "hand.meta.json").read_text())
    assert meta["fingers"] == 3 and meta["finger_params"] == ["3:press_deg=70"]
    for i in range(3):
        rows = finger_rows(log, i)
        assert rows[-1]["drive"] == "off"  # the final safe row
        sent: list[int] = []
        acted = 0
        prev = ""
        for r in rows:
            if r["report_byte"]:
                sent.append(int(r["report_byte"]))
            cmd = r["cmd_byte"]
            if cmd and cmd != prev:
                mine = {protocol.encode_command(reply_for(i, beta)) for beta in sent[-8:]}
                assert int(cmd) in mine, (i, r["t_s"], cmd, sent[-8:])
                acted += 1
            prev = cmd
        assert acted > 5, (i, acted)
        late = [r for r in rows[:-1] if float(r["t_s"]) >= 1.0]
        if i == 1:
            assert late and all(r["drive"] == "off" and r["channel_fault"] == "1" for r in late)
        else:
            assert any(r["drive"] != "off" for r in late)
            assert {r["channel_fault"] for r in rows} == {"0"}


@pytest.mark.integration
def test_a_one_finger_display_refuses_a_three_finger_offer_exit_6(socat_pair, spawn) -> None:
    a, b = socat_pair
    display = spawn(_peer(a, "--fixed", "--fingers", "1"), name="display")
    display.wait_for_line("READY ")
    hp = spawn([*HAPTIC, "--port", b, "--fingers", "3", "--no-keys", "--realtime", "off"],
               name="haptic")  # fmt: skip
    assert hp.wait(90) == ExitCode.HANDSHAKE == 6, hp.stderr()
    assert display.wait(30) == 4  # framed_peer's "refused"
    last = hp.stderr().strip().splitlines()[-1]
    assert "vr_pc shows 1 finger(s) and refuses the 3" in last, last
    assert "--fingers 1" in last and "--fingers 3" in last
    assert "STATS" not in "".join(hp.lines)


class _SilentDisplayEndpoint:
    """An endpoint whose display acknowledged the hello and the coding but never answers
    the finger offer (a display that predates frames)."""

    def __init__(self, fingers: int) -> None:
        import time

        self.clock = time.monotonic
        self.connection = protocol.HapticConnection(fingers=fingers, coding_window_s=0.05)
        c = self.connection
        c.hello(self.clock())
        ack = bytes((int(protocol.StatusCode.HELLO_ACK), int(protocol.StatusCode.CODING_ACCEPTED)))
        c.receive_data(ack, self.clock())

    def poll(self, timeout_s: float) -> list:
        import time

        time.sleep(timeout_s)
        return self.connection.check(self.clock())


def test_an_unanswered_offer_is_no_handshake() -> None:
    """haptic-pc does not quietly drive one of its N fingers: it stops (exit 6)."""
    from haptic_pc.cli import _await_fingers
    from shared.endpoint import HandshakeRefused

    with pytest.raises(HandshakeRefused, match="unanswered .* drives 3 fingers"):
        _await_fingers(_SilentDisplayEndpoint(3), 3)


@pytest.mark.integration
def test_a_frozen_display_makes_every_finger_safe_and_they_recover(
    socat_pair, spawn, tmp_path
) -> None:
    """kill -STOP the display for 1 s mid-run: every finger's watchdog trips and its drive
    goes off; after -CONT every finger runs again (and no stale reply is acted on)."""
    import signal
    import time

    a, b = socat_pair
    display = spawn(_peer(a), name="display")
    display.wait_for_line("READY ")
    log = tmp_path / "hand.csv"
    hp = spawn(
        [*HAPTIC, "--port", b, "--fingers", "3", "--operator", "tap", "--seconds", "4",
         "--log", str(log), "--no-keys", "--realtime", "off", "--report-every", "0.2"],
        name="haptic",
    )  # fmt: skip
    hp.wait_for_line("READY ", timeout_s=60)
    deadline = time.monotonic() + 30
    while "rate " not in hp.stderr():
        assert time.monotonic() < deadline, hp.stderr()
        time.sleep(0.05)
    time.sleep(0.5)
    display.signal(signal.SIGSTOP)
    time.sleep(1.0)
    display.signal(signal.SIGCONT)
    assert hp.wait(60) == 0, hp.stderr()
    assert display.wait(30) == 0, display.stderr()
    err = hp.stderr()
    assert "all fingers: link watchdog" in err and "all fingers: link recovered" in err
    stats = json.loads(hp.wait_for_line("STATS ").removeprefix("STATS "))
    assert stats["link"]["silences"] == 1
    for i in range(3):
        rows = finger_rows(log, i)[:-1]
        tripped = [k for k, r in enumerate(rows) if r["watchdog"] == "1"]
        assert tripped, i
        # safe while tripped once the retract time is over, running again after it
        assert rows[tripped[-1]]["drive"] == "off"
        assert any(r["drive"] != "off" for r in rows[tripped[-1] + 1 :]), i
