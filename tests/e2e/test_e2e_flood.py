"""Random bytes into each program at full pty speed (issue 11, items 2 and 3).

100,000 bytes a flood in ``./run test`` (about 2 s of flood a run); ``./run
bench e2e_flood`` runs the same tests at 1,000,000 (``--flood-bytes``).

A flooding peer (``e2e_flood_peer.py``, a real process that opens the pty
itself) writes random bytes — every value but STOP — then one STOP:

* haptic-pc: every invalid byte is counted (its STATS equal what the peer
  sent), the actuator only ever acts on valid commands, the final STOP ends
  the run wherever it falls, and the loop keeps >= 95 % of the rate of a
  quiet run (a rate ratio measured in the same test, not a time);
* vr-pc: every invalid byte counted, every beta answered;
* both as one stream and in chunks of random size: the same counts.
"""

from __future__ import annotations

import json
import signal
import sys
from pathlib import Path

import pytest

import protocol

pytestmark = pytest.mark.integration

FLOOD = str(Path(__file__).resolve().parent / "e2e_flood_peer.py")
VALID_COMMANDS = {str(b) for b in range(256) if not isinstance(protocol.decode_command(b),
                                                                protocol.Invalid)}  # fmt: skip
#: the share of byte values invalid as commands (uniform random bytes hit it that often)
INVALID_SHARE = 1 - len(VALID_COMMANDS) / 256


def _haptic_under(socat_pair, spawn, e2e, tmp_path, name: str, *flood: str):
    a, b = socat_pair
    peer = spawn([sys.executable, FLOOD, "--port", a, "--role", "vr", *flood], name=f"{name}-p")
    peer.wait_for_line("READY", 20)
    log = tmp_path / f"{name}.csv"
    hp = spawn(e2e.haptic_args(b, log, 0, "--operator", "hold", "--report-every", "0"), name=name)
    assert hp.wait(120) == 0, hp.stderr()
    assert peer.wait(30) == 0
    assert "Traceback" not in hp.stderr() + peer.stderr()
    return e2e.stats_line(hp.lines), json.loads(peer.lines[-1]), e2e.read_rows(log), hp.stderr()


@pytest.fixture
def flood_bytes(request: pytest.FixtureRequest) -> int:
    n = request.config.getoption("--flood-bytes")
    assert n >= 10_000, "a flood of under 10,000 bytes measures nothing"
    return n


@pytest.mark.timeout(300)
def test_haptic_pc_under_random_bytes(socat_pair, spawn, e2e, tmp_path, flood_bytes) -> None:
    N = flood_bytes
    quiet, _, _, _ = _haptic_under(
        socat_pair, spawn, e2e, tmp_path, "quiet", "--bytes", "0", "--hold", "4"
    )
    assert quiet["reason"] == "the display machine sent STOP"
    runs = {}
    for chunks in ("stream", "random"):
        stats, sent, rows, err = _haptic_under(
            socat_pair, spawn, e2e, tmp_path, chunks, "--bytes", str(N), "--chunks", chunks
        )
        # the STOP after the flood ends the run, however the bytes were grouped
        assert stats["reason"] == "the display machine sent STOP" and stats["exit_code"] == 0
        assert sent["sent"] == N
        # every invalid byte counted; the bound deferred bytes, it never dropped any
        assert stats["invalid_bytes"] == sent["invalid"]
        # within 4 binomial sd of the byte map's share (0.0058 at 100,000 bytes, 0.0018 at
        # a million; two codes more or fewer move it by 0.008)
        sd = (INVALID_SHARE * (1 - INVALID_SHARE) / N) ** 0.5
        assert abs(sent["invalid"] / N - INVALID_SHARE) < 4 * sd
        assert stats["link"]["deferred_bytes"] > 0 and stats["link"]["stop_runs"] == 1
        # only valid commands ever reach the controller
        assert set(rows.cols["cmd_byte"]) - {""} <= VALID_COMMANDS
        assert rows.final is not None and rows.final["motor_on"] == "0"
        # the loop's rate under the flood, against the quiet run's on this machine
        ratio = stats["achieved_hz"] / quiet["achieved_hz"]
        assert ratio >= 0.95, (chunks, stats["achieved_hz"], quiet["achieved_hz"])
        runs[chunks] = (stats["invalid_bytes"], stats["link"]["stop_runs"])
        print(f"{chunks}: {stats['achieved_hz']:.1f} Hz vs quiet {quiet['achieved_hz']:.1f} Hz,"
              f" flood {sent['flood_s']:.1f} s, {stats['link']}")  # fmt: skip
    assert runs["stream"] == runs["random"]  # the same decisions however grouped


@pytest.mark.timeout(300)
def test_vr_pc_under_random_bytes(socat_pair, spawn, e2e, tmp_path, flood_bytes) -> None:
    N = flood_bytes
    a, b = socat_pair
    counts = {}
    for chunks in ("stream", "random"):
        stats_path = tmp_path / f"vr-{chunks}.json"
        vr = spawn(e2e.vr_args(b, stats_path), name=f"vr-{chunks}")
        vr.wait_for_line("READY", 30)
        peer = spawn(
            [sys.executable, FLOOD, "--port", a, "--role", "haptic", "--bytes", str(N),
             "--chunks", chunks],
            name=f"flood-{chunks}",
        )  # fmt: skip
        assert peer.wait(180) == 0, peer.stderr()
        sent = json.loads(peer.lines[-1])
        vr.signal(signal.SIGTERM)
        assert vr.wait(30) == 0, vr.stderr()
        st = json.loads(stats_path.read_text())
        betas = sent["kinds"]["FingerAngle"]
        assert st["invalid"] == sent["invalid"]  # every invalid byte counted
        assert st["betas"] == betas  # every beta answered ...
        assert sent["received_back"] >= betas  # ... and the answers came back
        err = vr.stderr()
        assert err.count("haptic_pc sent STOP") >= 1 and "Traceback" not in err
        counts[chunks] = (st["invalid"], st["betas"])
    assert counts["stream"] == counts["random"]
