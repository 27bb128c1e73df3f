"""The emulated board as a real process on a socat pair: the client library, the backend,
haptic-pc and vr-pc against it; faults (garbage, mute, missing, silent, a pin map that
does not fit) and the safe exit, checked on the emulator's own pin state."""

from __future__ import annotations

import json
import re
import signal
import sys
import time
from pathlib import Path

import pytest

pf = pytest.importorskip("pyfirmata2")

from haptic_pc.firmata_backend import BoardNotFirmata, BoardUnavailable, open_firmata  # noqa: E402
from haptic_pc.firmata_pins import PinMapError  # noqa: E402

pytestmark = pytest.mark.integration

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
HAPTIC = str(BIN / "haptic-pc")
VR = str(BIN / "vr-pc")
EXIT_USAGE, EXIT_DEVICE = 2, 5
OUTPUT, SERVO = 1, 4


def start_board(spawn, port: str, tmp_path: Path, *extra: str):
    status = tmp_path / "board_status.json"
    child = spawn(
        [sys.executable, "-m", "firmata_emulator", "--port", port, "--status", str(status), *extra],
        name="board",
    )
    child.wait_for_line("READY", timeout_s=30)
    return child, status


def _status(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def final_status(child, status: Path, *, host_closed: bool = True) -> dict:
    """The emulator's last pin state: once it shows the host's close (reporting off, the
    last thing the backend sends), stop the emulator and read what it wrote at exit."""
    child.signal(signal.SIGCONT)
    if host_closed:
        wait_until(
            lambda: _status(status).get("analog_reporting") == [], "the host's close on the board"
        )
    child.signal(signal.SIGTERM)
    assert child.wait(30) == 0, child.stderr()
    doc = json.loads(status.read_text())
    assert doc["final"] is True
    return doc


def wait_until(pred, what: str, timeout_s: float = 10.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = pred()
        if got:
            return got
        time.sleep(0.01)
    raise AssertionError(f"no {what} within {timeout_s} s")


def pyfirmata_iterate_until(board, pred, what: str) -> None:
    def step():
        while board.bytes_available():
            board.iterate()
        return pred()

    wait_until(step, what)


# -- the client library's own expectations -------------------------------------------------


def test_pyfirmata2_arduino_against_the_emulator(spawn, socat_pair, tmp_path, monkeypatch) -> None:
    a, b = socat_pair
    emu, status = start_board(spawn, a, tmp_path, "--baud", "57600")
    # pyfirmata2 waits 5 s for an Uno's reset; the emulator has none
    monkeypatch.setattr(pf.pyfirmata2, "BOARD_SETUP_WAIT_TIME", 0.1)
    board = pf.Arduino(b)  # the library's documented use: Uno layout, 57600 baud
    try:
        board.sp.write(bytes([pf.REPORT_VERSION]))
        board.send_sysex(pf.REPORT_FIRMWARE, [])
        pyfirmata_iterate_until(board, lambda: board.firmware is not None, "firmware report")
        assert board.get_firmata_version() == (2, 5)
        assert board.firmware == "StandardFirmata.ino" and board.firmware_version == (2, 5)
        # the library's capability query and its own handler
        board._layout = None
        board.add_cmd_handler(pf.CAPABILITY_RESPONSE, board._handle_report_capability_response)
        board.send_sysex(pf.CAPABILITY_QUERY, [])
        pyfirmata_iterate_until(board, lambda: board._layout, "capability response")
        assert board._layout["analog"] == tuple(range(6))

        samples: list[float] = []
        board.samplingOn(10)  # the library's sampler thread and SAMPLING_INTERVAL
        board.analog[0].register_callback(samples.append)
        board.analog[0].enable_reporting()
        foot = board.get_pin("d:2:u")
        wait_until(lambda: len(samples) >= 20 and foot.value is not None, "20 samples")
        assert all(0.0 < v < 1.0 for v in samples)
        assert foot.value is False  # the operator's pedal is down: the pin is pulled LOW
        board.get_pin("d:9:s").write(90)  # 90 deg on the default 544..2400 us servo
        board.get_pin("d:7:o").write(1)
        wait_until(
            lambda: json.loads(status.read_text()).get("servo_pulse_us") == 1472
            if status.exists()
            else False,
            "servo pulse in the board's state",
        )
    finally:
        board.exit()
    doc = final_status(emu, status)  # pyfirmata2's exit turns reporting off too
    assert doc["servo_attached"] is False  # pyfirmata2's exit detaches servos
    assert doc["relay"] == 1  # ... and leaves outputs as they are (our backend does not)
    assert doc["dropped"] == 0  # every byte the library sent was understood
    assert doc["analog_reporting"] == [] and doc["sampling_interval_ms"] == 10


# -- our backend ---------------------------------------------------------------------------


def test_backend_handshake_drive_and_safe_close(spawn, socat_pair, tmp_path) -> None:
    from shared.device import ActuatorCommand, DriveMode

    a, b = socat_pair
    emu, status = start_board(spawn, a, tmp_path)
    dev = open_firmata(b, reset_wait_s=0)
    try:
        assert dev.firmware == "StandardFirmata.ino (2, 5)"
        assert "115200 baud" in dev.summary and "every 1 ms" in dev.summary
        r = dev.read(0.0)
        assert 0.3 < r.finger_pot_v < 4.7 and r.foot_switch_pressed and not r.kill
        # the servo drives the simulated drum to the set-point's pot voltage
        for target in (2.5, 1.8):
            wait_until(
                lambda t=target: dev.write(ActuatorCommand(DriveMode.POSITION, t, True))
                or abs(dev.read(0.0).drum_pot_v - t) < 0.03,
                f"drum at {target} V",
            )
        dev.write(ActuatorCommand(DriveMode.FORCE, 1.8, True))
        wait_until(
            lambda: json.loads(status.read_text())["drive"] == "force", "force drive on the pins"
        )
        assert dev.malformed == 0
    finally:
        dev.close()
    doc = final_status(emu, status)
    assert (doc["relay"], doc["force_select"]) == (0, 0)
    assert doc["servo_attached"] is False and doc["servo_pin_mode"] == OUTPUT
    assert doc["analog_reporting"] == [] and doc["digital_reporting"] == []
    assert doc["drive"] == "off" and doc["dropped"] == 0


def test_a_board_that_answers_garbage_is_refused(spawn, socat_pair, tmp_path) -> None:
    a, b = socat_pair
    start_board(spawn, a, tmp_path, "--fault", "garbage")
    with pytest.raises(BoardNotFirmata, match="did not answer as Firmata within 2 s"):
        open_firmata(b, reset_wait_s=0)
    # and through haptic-pc: one line, exit 5 (device failure), before any link is opened
    hp = spawn([HAPTIC, "--port", str(tmp_path / "unused"), "--device", "firmata", "--board", b,
                "--calibrate", "nominal", "--no-keys"], name="haptic")
    assert hp.wait(60) == EXIT_DEVICE
    errors = [ln for ln in hp.stderr().splitlines() if "error" in ln]
    assert len(errors) == 1 and "did not answer as Firmata" in errors[0], hp.stderr()
    assert "Traceback" not in hp.stderr()


def test_a_mute_board_and_a_missing_board(spawn, socat_pair, tmp_path) -> None:
    a, b = socat_pair
    start_board(spawn, a, tmp_path, "--fault", "mute")
    with pytest.raises(BoardNotFirmata, match="no firmware name .* and no capability response"):
        open_firmata(b, reset_wait_s=0)
    with pytest.raises(BoardUnavailable, match="no board at /nonexistent/ttyACM0"):
        open_firmata("/nonexistent/ttyACM0", reset_wait_s=0)
    hp = spawn([HAPTIC, "--port", "/nonexistent/tty", "--device", "firmata", "--board",
                "/nonexistent/ttyACM0", "--calibrate", "nominal", "--no-keys"], name="haptic")
    assert hp.wait(60) == EXIT_DEVICE
    assert "no board at /nonexistent/ttyACM0" in hp.stderr()
    assert "Traceback" not in hp.stderr()


def test_a_pin_map_that_does_not_fit_the_board(spawn, socat_pair, tmp_path) -> None:
    a, b = socat_pair
    emu, status = start_board(spawn, a, tmp_path)
    pins = tmp_path / "pins.toml"
    pins.write_text("[pins]\nfinger_pot = 7\n[board]\nreset_wait_s = 0\n")
    with pytest.raises(PinMapError, match="pins.finger_pot = 7: the board has 6 analog"):
        open_firmata(b, pin_map=str(pins))
    hp = spawn([HAPTIC, "--port", "/nonexistent/tty", "--device", "firmata", "--board", b,
                "--pin-map", str(pins), "--calibrate", "nominal", "--no-keys"], name="haptic")
    assert hp.wait(60) == EXIT_USAGE
    assert "pins.finger_pot = 7: the board has 6 analog channels (A0..A5)" in hp.stderr()
    doc = final_status(emu, status, host_closed=False)
    # nothing was configured or driven on the refused board
    assert doc["relay"] == 0 and doc["servo_attached"] is False and doc["writes"] == 0


# -- the whole system: haptic-pc on the board, vr-pc on the other pair ----------------------


@pytest.fixture
def calibration(tmp_path) -> Path:
    from haptic_pc.calibration import save_calibration
    from haptic_pc.simulated import simulated_calibration

    path = tmp_path / "cal.json"
    save_calibration(simulated_calibration(), path)
    return path


def start_system(spawn, tmp_path, calibration, seconds: float, *board_extra: str):
    pairs = []
    for name in ("board", "link"):
        x, y = str(tmp_path / f"{name}A"), str(tmp_path / f"{name}B")
        spawn(["bash", str(REPO / "tools" / "socat_pair.sh"), x, y],
              name=f"socat_{name}").wait_for_line("PAIR ")
        pairs.append((x, y))
    (board_a, board_b), (vr_port, hp_port) = pairs
    emu, status = start_board(spawn, board_a, tmp_path, *board_extra)
    vr = spawn([VR, "--port", vr_port, "--no-window", "--surface", "60", "--stiffness", "7142",
                "--damping", "650"], name="vr")
    vr.wait_for_line("READY", timeout_s=30)
    log = tmp_path / "run.csv"
    hp = spawn([HAPTIC, "--port", hp_port, "--device", "firmata", "--board", board_b,
                "--calibration", str(calibration), "--seconds", f"{seconds:g}", "--no-keys",
                "--no-realtime", "--log", str(log)], name="haptic")
    hp.wait_for_line("READY", timeout_s=30)
    return emu, status, hp, log


def test_safe_exit_servo_detached_relay_open(spawn, tmp_path, calibration) -> None:
    emu, status, hp, log = start_system(spawn, tmp_path, calibration, 3.0)
    assert hp.wait(60) == 0, hp.stderr()
    stats = json.loads(hp.wait_for_line("STATS ")[6:])
    # run length is 3 s of monotonic time: cycle slots a late cycle skipped are counted apart
    assert stats["exit_code"] == 0 and stats["elapsed_s"] >= 3.0
    assert stats["cycles"] <= 3000 and stats["cycles"] + stats["skipped"] >= 3000
    rows = log.read_text().splitlines()
    header = rows[0].split(",")
    drive = [r.split(",")[header.index("drive")] for r in rows[1:]]
    assert drive.count("position") > 1000  # the board drove the drum for most of the run
    doc = final_status(emu, status)
    assert (doc["relay"], doc["force_select"]) == (0, 0)
    assert doc["servo_attached"] is False and doc["servo_pin_mode"] == OUTPUT
    assert doc["analog_reporting"] == [] and doc["drive"] == "off"


def test_a_board_that_goes_silent_sends_the_loop_safe(spawn, tmp_path, calibration) -> None:
    emu, status, hp, log = start_system(spawn, tmp_path, calibration, 30.0)
    wait_until(lambda: "armed" in hp.stderr(), "the loop armed", timeout_s=30)
    emu.signal(signal.SIGSTOP)  # the board hangs: no more samples, writes pile up unread
    assert hp.wait(60) == EXIT_DEVICE, hp.stderr()
    err = hp.stderr()
    m = re.search(r"device failed: the board at \S+ sent no analog sample for (\d+) ms", err)
    assert m, err
    watchdog_ms = 250  # haptic-pc's default link watchdog
    assert int(m.group(1)) < watchdog_ms
    assert "safe state: motor off" in err
    doc = final_status(emu, status)  # SIGCONT: the board now reads the host's last writes
    assert (doc["relay"], doc["force_select"]) == (0, 0)
    assert doc["servo_attached"] is False and doc["analog_reporting"] == []


def test_a_late_reader_is_not_a_silent_board(spawn, socat_pair, tmp_path) -> None:
    """The main thread holds the interpreter (as a garbage collection before the loop can):
    the samples queue unparsed, and the first read waits for the reader, not a fault."""
    a, b = socat_pair
    emu, status = start_board(spawn, a, tmp_path)
    dev = open_firmata(b, reset_wait_s=0)
    try:
        before = dev.samples_received[0]
        old = sys.getswitchinterval()
        sys.setswitchinterval(5.0)
        try:
            t_end = time.monotonic() + 0.3  # 3 silence timeouts without a thread switch
            while time.monotonic() < t_end:
                pass
        finally:
            sys.setswitchinterval(old)
        r = dev.read(0.0)
        assert dev.samples_received[0] > before + 100  # the queued samples were all parsed
        assert 0.3 < r.finger_pot_v < 4.7
    finally:
        dev.close()
    final_status(emu, status)


def test_the_board_says_its_version_and_firmware_unasked(socat_pair, spawn, tmp_path) -> None:
    """As StandardFirmata's setup() does: a host listening when the board starts (an
    auto-reset board starts when its host opens the port) sees the protocol version and
    the firmware report within 1 s without asking. The client is the pty itself (raw
    mode, os.read): nothing of pyfirmata2's or ours, and it writes nothing."""
    import os
    import tty

    host, board_end = socat_pair
    fd = os.open(host, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    try:
        tty.setraw(fd)
        child, _ = start_board(spawn, board_end, tmp_path)
        got = bytearray()
        deadline = time.monotonic() + 1.0
        want_name = "StandardFirmata.ino"
        while time.monotonic() < deadline and want_name.encode() not in bytes(got[7::2]):
            try:
                got += os.read(fd, 256)
            except BlockingIOError:
                time.sleep(0.005)
    finally:
        os.close(fd)
    assert got[:3] == bytes([0xF9, 2, 5]), got.hex(" ")  # REPORT_VERSION 2.5
    sysex = got[3 : got.index(0xF7) + 1]
    assert sysex[:4] == bytes([0xF0, 0x79, 2, 5]), got.hex(" ")  # REPORT_FIRMWARE 2.5
    name = "".join(chr(lo | hi << 7) for lo, hi in zip(sysex[4:-1:2], sysex[5:-1:2], strict=True))
    assert name == want_name
    child.signal(signal.SIGTERM)
    assert child.wait(30) == 0, child.stderr()
