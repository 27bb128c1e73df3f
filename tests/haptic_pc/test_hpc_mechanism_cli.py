"""haptic-pc --mechanism: flags, exit codes, and real runs over a socat pair.

The display end is ``tests/haptic_pc/mechanism_display_peer.py``: a real process
with :class:`protocol.DisplayConnection` (``mechanism=M``) answering every report
frame from the scene's rigid wall (per-joint distances, zones or forces). What is
asserted: counts, positions (the tip against the wall from haptic-pc's own log),
exit codes and messages; never timings.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from haptic_pc.cli import main
from haptic_pc.mechanism_log import read_mechanism_log
from shared.app import ExitCode
from simulation.mechanisms.scene import load_multidof

HAPTIC = [sys.executable, "-m", "haptic_pc"]
PEER = str(Path(__file__).with_name("mechanism_display_peer.py"))
REPO = Path(__file__).resolve().parents[2]


def _peer(port: str, scene: str, *extra: str) -> list[str]:
    return [sys.executable, PEER, "--port", port, "--scene", str(REPO / scene),
            "--timeout", "20", *extra]  # fmt: skip


def _haptic(port: str, mech: str, *extra: str) -> list[str]:
    return [*HAPTIC, "--port", port, "--mechanism", mech, "--no-keys", "--realtime", "off",
            "--report-every", "0", *extra]  # fmt: skip


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--mechanism", "rrr", "--fingers", "3"], "drop --fingers 3"),
        (["--mechanism", "rrr", "--operator", "grasp"], "--operator is the finger's"),
        (["--mechanism", "rrr", "--alpha-star", "3"], "--alpha-star is the finger's"),
        (["--mechanism", "rrr", "--controller", "braking-pulse"], "a finger's law"),
        (["--mechanism", "rrr", "--device", "replay"], "needs the simulated one"),
        (["--brake"], "--brake needs --mechanism"),
        (["--joint-fault", "1:0.5"], "--joint-fault needs --mechanism"),
        (["--mechanism", "rrr", "--scene", "multidof_prismatic_wall"], "is a prismatic scene"),
        (["--mechanism", "rrr", "--scene", "hard_grazing_tap"], "not a mechanism scene"),
        (["--mechanism", "rrr", "--scene", "no_such_scene.toml"], "--scene"),
        (["--mechanism", "rrr", "--controller", "traditional", "--brake"], "no stops to brake"),
        (["--mechanism", "prismatic", "--joint-fault", "2:1.0"], "joint 2 does not exist"),
        (["--mechanism", "prismatic", "--joint-fault", "1:1.0:hot"], "KIND is one of"),
        (["--mechanism", "tentacle"], "--mechanism"),
    ],
)
def test_mechanism_configuration_errors_exit_2_in_one_line(capsys, argv, says) -> None:
    rc = main(["--port", "x", "--no-keys", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == ExitCode.CONFIG == 2, err
    assert len(err) == 1 and says in err[0], err


def test_help_names_the_mechanism_flags(capsys) -> None:
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    for flag in ("--mechanism", "--brake", "--joint-fault", "multidof_M_wall"):
        assert flag in text, flag


def _signed_distances(log_path: Path, scene: str) -> np.ndarray:
    cols = read_mechanism_log(log_path)
    shapes = load_multidof(REPO / scene).shapes
    tip = np.stack([cols["tip_x_m"], cols["tip_y_m"], cols["tip_z_m"]], axis=1)
    tip = tip[np.all(np.isfinite(tip), axis=1)]
    return np.array([min(s.signed_distance_m(tuple(p)) for s in shapes) for p in tip])


def _run_wall(socat_pair, spawn, tmp_path, controller: str) -> tuple[dict, np.ndarray]:
    a, b = socat_pair
    scene = "scenes/multidof_rrr_wall.toml"
    display = spawn(_peer(a, scene, "--controller", controller), name="display")
    display.wait_for_line("READY ")
    log = tmp_path / f"{controller}.csv"
    hp = spawn(_haptic(b, "rrr", "--controller", controller, "--seconds", "2.5",
                       "--log", str(log), "--watchdog", "2"), name="haptic")  # fmt: skip
    assert "mechanism=rrr" in hp.wait_for_line("READY ", timeout_s=60)
    assert hp.wait(90) == 0, hp.stderr()
    assert display.wait(30) == 0, display.stderr()
    stats = json.loads(hp.wait_for_line("STATS ").removeprefix("STATS "))
    shown = json.loads(display.lines[-1])
    assert shown["accepted"] is True and shown["mechanism"] == "rrr"
    assert shown["frames_lost"] == 0 and shown["invalid"] == 0
    assert stats["mechanism"] == "rrr" and stats["controller"] == controller
    assert stats["invalid_bytes"] == 0 and stats["unexpected_slots"] == 0
    assert stats["exchanges"] >= 30 and stats["mode_frames"] == 2  # SAFE at start, FREE
    assert stats["frames_sent"] == stats["exchanges"] + stats["mode_frames"]
    # every reply paired with its report, none stale; the last few may still be on their
    # way when the run ends (the RRR runs in slow motion: a reply can take 2-3 exchanges)
    assert stats["link"]["unpaired_replies"] == 0 and stats["link"]["stale_replies"] == 0
    assert shown["frames"] >= stats["replies"] >= 0.8 * stats["exchanges"]
    assert stats["replies_applied"] >= 20
    assert stats["safe_reason"] is None and "loop_misses" in stats
    cols = read_mechanism_log(log)
    assert cols["exchange"].sum() == stats["exchanges"]
    assert cols["reply"].sum() == stats["replies_applied"]
    # the safe start until the first reply that the tip is free, the final safe row
    armed = int(np.argmax(cols["reply"] == 1.0))
    assert cols["safe"][-1] == 1.0 and cols["safe"][armed:-1].sum() == 0
    assert armed <= 2 * 34 + 10 and cols["safe"][:armed].all()
    return stats, _signed_distances(log, scene)


@pytest.mark.integration
def test_rrr_decaff_a_stops_at_the_wall_and_traditional_penetrates_3x_more(
    socat_pair, spawn, tmp_path
) -> None:
    """The issue's claim, live: two real processes over a socat pair each."""
    _, sd_a = _run_wall(socat_pair, spawn, tmp_path, "decaff-a")
    pen_a = max(0.0, -sd_a.min())
    assert sd_a.max() > 0.015  # it started 20 mm off and came to the wall
    assert pen_a < 1e-3, pen_a
    _, sd_t = _run_wall(socat_pair, spawn, tmp_path, "traditional")
    pen_t = max(0.0, -sd_t.min())
    assert pen_t >= 3 * max(pen_a, 1e-4), (pen_a, pen_t)


@pytest.mark.integration
def test_stop_in_the_same_write_as_a_reply_frame_ends_the_run(socat_pair, spawn, tmp_path) -> None:
    a, b = socat_pair
    scene = "scenes/multidof_prismatic_wall.toml"
    display = spawn(_peer(a, scene, "--stop-after", "20"), name="display")
    display.wait_for_line("READY ")
    log = tmp_path / "p.csv"
    hp = spawn(_haptic(b, "prismatic", "--seconds", "30", "--log", str(log)), name="haptic")
    assert hp.wait(90) == 0, hp.stderr()
    assert display.wait(30) == 0
    stats = json.loads(hp.wait_for_line("STATS ").removeprefix("STATS "))
    assert stats["reason"] == "the display machine sent STOP"
    assert stats["replies"] == 20 and stats["exchanges"] in (20, 21)
    cols = read_mechanism_log(log)
    assert cols["reply"].sum() == stats["replies_applied"] >= 15
    # the 20th reply, paired in the same read as STOP, was applied before the run ended
    assert cols["reply"][-2] == 1.0 or cols["reply"][-3:].sum() >= 1


@pytest.mark.integration
def test_an_out_of_range_position_goes_safe_and_the_display_is_told(
    socat_pair, spawn, tmp_path
) -> None:
    a, b = socat_pair
    scene = "scenes/multidof_revolute_wall.toml"
    display = spawn(_peer(a, scene), name="display")
    display.wait_for_line("READY ")
    log = tmp_path / "r.csv"
    hp = spawn(_haptic(b, "revolute", "--seconds", "2", "--log", str(log),
                       "--joint-fault", "1:0.5:range"), name="haptic")  # fmt: skip
    assert hp.wait(90) == 0, hp.stderr()
    assert display.wait(30) == 0
    stats = json.loads(hp.wait_for_line("STATS ").removeprefix("STATS "))
    assert stats["safe_reason"].startswith("sensor fault: joint theta reads")
    assert "outside the report's range" in stats["safe_reason"]
    err = hp.stderr()
    assert "sensor fault: joint theta" in err and "motors off, brakes open" in err
    cols = read_mechanism_log(log)
    late = cols["t_s"] >= 0.5
    early = ~late
    assert late.sum() > 100 and early.sum() > 100
    armed = int(np.argmax(cols["reply"] == 1.0))
    assert np.all(cols["safe"][late] == 1.0) and np.all(cols["safe"][armed:][early[armed:]] == 0)
    assert np.all(cols["link_force0"][late] == 0.0) and np.all(cols["brake0"][late] == 0.0)
    assert np.all(np.isnan(cols["target0"][late]))  # parked: nothing driven
    shown = json.loads(display.lines[-1])
    assert [203] in shown["mode_frames"]  # MODE_SAFE in every slot
    assert shown["frames"] > 30  # reports went on (the last valid position)
    assert shown["last_q"][0] is not None and abs(shown["last_q"][0]) < 1.0


@pytest.mark.integration
@pytest.mark.parametrize(
    ("peer_args", "says"),
    [
        (("--fingers", "2"), "refuses the prismatic mechanism"),
        (("--mechanism", "3p"), "refuses the prismatic mechanism"),
    ],
)
def test_a_display_of_fingers_or_another_mechanism_refuses_exit_6(
    socat_pair, spawn, peer_args, says
) -> None:
    a, b = socat_pair
    display = spawn(_peer(a, "scenes/multidof_prismatic_wall.toml", *peer_args), name="display")
    display.wait_for_line("READY ")
    hp = spawn(_haptic(b, "prismatic", "--seconds", "5"), name="haptic")
    assert hp.wait(90) == ExitCode.HANDSHAKE == 6, hp.stderr()
    errors = [ln for ln in hp.stderr().splitlines() if "error" in ln]
    assert len(errors) == 1 and says in errors[0], errors
    display.stop()


@pytest.mark.integration
def test_no_display_exits_6(socat_pair, spawn) -> None:
    _, b = socat_pair
    hp = spawn(_haptic(b, "rrr", "--handshake-timeout", "1"), name="haptic")
    assert hp.wait(60) == ExitCode.HANDSHAKE == 6, hp.stderr()
    errors = [ln for ln in hp.stderr().splitlines() if "error" in ln]
    assert len(errors) == 1, errors
