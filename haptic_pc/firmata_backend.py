"""The ``firmata`` backend: an Arduino running StandardFirmata as the data-acquisition board.

Rules of this module: it is imported only when the backend is opened; the
Firmata client, `pyfirmata2 <https://github.com/berndporr/pyFirmata2>`_ (the
optional extra ``firmata``), is imported inside :func:`open_firmata`, so a
missing library is a clear :class:`~haptic_pc.backends.BackendUnavailable`
and never breaks ``import haptic_pc``. Everything the controllers see passes
through :class:`~shared.device.Device`: volts in, validated commands out.

What it does on the board (pins from :class:`~haptic_pc.firmata_pins.PinMap`):

* open the port (any pyserial port or URL), wait ``reset_wait_s`` (an Uno
  resets when the port opens), ask for the protocol version (0xF9), the
  firmware name (sysex 0x79) and the capabilities (sysex 0x6B), and refuse a
  board that does not answer as Firmata within ``answer_timeout_s``;
* check that the pin map fits the capabilities (analog channels exist, the
  servo pin can be a servo, the outputs can be outputs, the foot switch can
  have its pull-up) — otherwise :class:`~haptic_pc.firmata_pins.PinMapError`;
* relay and force-select as outputs, written LOW first (motor unpowered);
  foot switch as input with pull-up (pedal to ground: LOW = pressed),
  reported on change; the two pots reported every ``sampling_interval_ms``;
* the servo is attached only with the first command, at that command's
  set-point (no pulse reaches the servo amplifier before a valid command);
* ``read``: the latest pot samples (10-bit, ``vref_v`` full scale). A board
  that has sent no analog sample for ``silence_timeout_s`` raises
  :class:`BoardSilent`, a :class:`~shared.device.DeviceError`: the loop
  goes safe and stops;
* ``write``: only what changed is sent (servo pulse in µs, 3 bytes; the port
  holding relay and force-select, 3 bytes);
* ``close`` (exit and every fault): relay open and force-select LOW, servo
  detached (SET_PIN_MODE OUTPUT, which StandardFirmata drives LOW), reporting
  off, port closed.

Why pyfirmata2: it speaks StandardFirmata, which every Arduino IDE ships
(``File > Examples > Firmata``), and is made for "Arduino as a data
acquisition card" (callbacks at a fixed sampling interval). Telemetrix needs
its own firmware (Telemetrix4Arduino) instead of StandardFirmata. Two
pyfirmata2 details are worked around here: its ``Board`` opens only device
paths (``serial.Serial``) and busy-waits 5 s, and its capability parser does
not recognise StandardFirmata 2.5's INPUT, PULLUP, OUTPUT order (it finds no
digital pins), so the port is opened with ``serial_for_url`` and the layout is
built from the capability response here; reading, parsing and pin writes are
the library's own. Its reader thread polls with a 1 ms sleep; this backend
reads with a blocking read on its own thread instead, which saves up to 1 ms
of latency per sample.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from shared.device import ActuatorCommand, Device, DeviceError, DriveMode, SensorReading

from .firmata_pins import BoardCapabilities, PinMap, load_pin_map

__all__ = ["BoardNotFirmata", "BoardSilent", "BoardUnavailable", "FirmataDevice", "open_firmata"]

#: what pyfirmata2's parser raises on a message cut short (``ord(b"")`` after a read
#: timeout) or malformed (a handler given too few bytes)
_MALFORMED = (TypeError, ValueError, IndexError, KeyError)

FIRMATA_INSTALL_HINT = "pip install 'decaff[firmata]' (or pip install pyfirmata2)"


class BoardUnavailable(DeviceError):
    """The board's serial port cannot be opened."""


class BoardNotFirmata(DeviceError):
    """The port answered, but not as a StandardFirmata board."""


class BoardSilent(DeviceError):
    """The board stopped sending samples."""


def _client():
    try:
        import pyfirmata2
    except ImportError as exc:
        from .backends import BackendUnavailable

        raise BackendUnavailable(
            f"the firmata backend needs the pyfirmata2 library ({exc}); {FIRMATA_INSTALL_HINT}"
        ) from None
    return pyfirmata2


def layout_from_capabilities(caps: BoardCapabilities) -> dict[str, tuple[int, ...]]:
    """A pyfirmata2 board layout (``digital``, ``analog``, ``pwm``, ``disabled``) from ``caps``."""
    from .firmata_pins import MODE_PWM

    n = len(caps.modes)
    return {
        "digital": tuple(range(n)),
        "analog": tuple(range(len(caps.analog_pins))),
        "pwm": tuple(p for p in range(n) if MODE_PWM in caps.modes[p]),
        "disabled": tuple(p for p in range(n) if not caps.modes[p]),
        "use_ports": True,  # type: ignore[dict-item]
    }


def _board_class(pf):
    """pyfirmata2's ``Board`` on an already open pyserial port (built lazily)."""

    class _Board(pf.Board):
        def __init__(self, sp) -> None:  # noqa: D401 - no super().__init__: see module doc
            self.sp = sp
            self.samplerThread = None
            self.name = sp.port
            self._layout = None
            # the handlers index these before the layout is known (garbage may look like data)
            self.analog: list = []
            self.digital: list = []
            self.digital_ports: list = []
            self.capabilities: BoardCapabilities | None = None
            self.caps_error: str | None = None
            self.firmata_version = None
            self.firmware = None
            self.firmware_version = None

        def _on_capabilities(self, *data: int) -> None:
            try:
                self.capabilities = BoardCapabilities.from_response(list(data))
            except ValueError as exc:
                self.caps_error = str(exc)

        def handshake(self, timeout_s: float) -> None:
            """Version, firmware and capability queries, answered within ``timeout_s``."""
            self._set_default_handlers()
            self.add_cmd_handler(pf.CAPABILITY_RESPONSE, self._on_capabilities)
            self.sp.write(bytes([pf.REPORT_VERSION]))
            self.send_sysex(pf.REPORT_FIRMWARE, [])
            self.send_sysex(pf.CAPABILITY_QUERY, [])
            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline:
                if self.firmware is not None and self.capabilities is not None:
                    break
                try:
                    self.iterate()
                except _MALFORMED:
                    pass  # a message cut short (read timeout) or malformed: keep listening

        def exit(self) -> None:  # pyfirmata2 calls it from __del__ too
            sp = getattr(self, "sp", None)
            if sp is not None and sp.is_open:
                sp.close()

    return _Board


class FirmataDevice(Device):
    """A StandardFirmata board wired as :class:`PinMap` says (see the module docstring).

    Use :func:`open_firmata`; ``clock`` (s, monotonic) is injectable for tests.
    """

    name = "firmata"

    def __init__(
        self,
        port: str,
        pin_map: PinMap,
        *,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        pf = _client()
        import serial

        self.port = port
        self.pin_map = pin_map
        self.servo_min_v = pin_map.min_v
        self.servo_max_v = pin_map.max_v
        self._clock = clock
        self._pf = pf
        self.closed = False
        self.summary = ""
        self.malformed = 0
        self._reader: threading.Thread | None = None
        self._stop = threading.Event()
        self._reader_error: BaseException | None = None
        try:
            sp = serial.serial_for_url(port, baudrate=pin_map.baud, timeout=0.05)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise BoardUnavailable(
                f"no board at {port}: {exc} (is the Arduino plugged in, and the port right?)"
            ) from None
        try:
            if pin_map.reset_wait_s > 0:
                time.sleep(pin_map.reset_wait_s)
            board = _board_class(pf)(sp)
            self.board = board
            board.handshake(pin_map.answer_timeout_s)
            missing = [
                what
                for what, got in (
                    ("firmware name (sysex 0x79)", board.firmware),
                    ("capability response (sysex 0x6C)", board.capabilities),
                )
                if got is None
            ]
            if missing:
                extra = f"; capability response unreadable: {board.caps_error}" if (
                    board.caps_error
                ) else ""
                raise BoardNotFirmata(
                    f"the board at {port} did not answer as Firmata within "
                    f"{pin_map.answer_timeout_s:g} s at {pin_map.baud} baud: no "
                    + " and no ".join(missing)
                    + extra
                    + " (is StandardFirmata uploaded, at this baud rate?)"
                )
            caps = board.capabilities
            assert caps is not None
            pin_map.check_fits(caps)
            board.setup_layout(layout_from_capabilities(caps))
            self.firmware = f"{board.firmware} {board.firmware_version}"
            self._configure()
        except BaseException:
            self._abandon(sp)
            raise

    # ------------------------------------------------------------------ set-up
    def _configure(self) -> None:
        pf, pm, board = self._pf, self.pin_map, self.board
        self._relay = board.digital[pm.relay]
        self._force = board.digital[pm.force_select]
        for pin in (self._relay, self._force):
            pin.mode = pf.OUTPUT
            pin.value = 0
        self._write_ports({self._relay.port, self._force.port})
        self._outputs = (False, False)
        self._servo = board.digital[pm.servo]
        self._servo_pulse: int | None = None  # None: not attached
        self._foot = board.digital[pm.foot_switch]
        self._samples: dict[int, tuple[float, float]] = {}
        #: analog reports received per channel since the open
        self.samples_received: dict[int, int] = {}
        board.setSamplingInterval(pm.sampling_interval_ms)
        for ch in (pm.finger_pot, pm.drum_pot):
            pin = board.analog[ch]
            pin.register_callback(self._sample_callback(ch))
            pin.enable_reporting()
        self._foot.mode = pf.INPUT_PULLUP  # SET_PIN_MODE + REPORT_DIGITAL for its port
        self._reader = threading.Thread(target=self._pump, name="firmata-reader", daemon=True)
        self._reader.start()
        deadline = self._clock() + pm.answer_timeout_s
        while self._clock() < deadline:
            if len(self._samples) == 2 and self._foot.value is not None:
                break
            if self._reader_error is not None:
                break
            time.sleep(0.002)
        else:
            got = ", ".join(f"A{c}" for c in sorted(self._samples)) or "no analog channel"
            foot = "" if self._foot.value is not None else ", no foot-switch report"
            raise BoardNotFirmata(
                f"the board at {self.port} answered the queries but sends no samples "
                f"within {pm.answer_timeout_s:g} s (got {got}{foot})"
            )
        if self._reader_error is not None:
            raise BoardSilent(f"board at {self.port}: {self._reader_error}")

    def _sample_callback(self, ch: int) -> Callable[[float], None]:
        clock, samples, counts = self._clock, self._samples, self.samples_received
        counts[ch] = 0

        def on_sample(value: float) -> None:
            samples[ch] = (value, clock())
            counts[ch] += 1

        return on_sample

    def _pump(self) -> None:
        board = self.board
        while not self._stop.is_set():
            try:
                board.iterate()
            except _MALFORMED:
                self.malformed += 1  # cut short or malformed; the parser resynchronises
            except Exception as exc:  # noqa: BLE001 - port gone: report it to read()
                if not self._stop.is_set():
                    self._reader_error = exc
                return

    def _write_ports(self, ports: set) -> None:
        for port in ports:
            port.write()

    # -------------------------------------------------------- Device interface
    def read(self, t_s: float) -> SensorReading:
        if self._reader_error is not None:
            raise BoardSilent(f"lost the board at {self.port}: {self._reader_error}")
        now = self._clock()
        pm = self.pin_map
        (vf, tf) = self._samples[pm.finger_pot]
        (vd, td) = self._samples[pm.drum_pot]
        age = now - min(tf, td)
        if age > pm.silence_timeout_s and self._reader_behind():
            (vf, tf) = self._samples[pm.finger_pot]
            (vd, td) = self._samples[pm.drum_pot]
            age = self._clock() - min(tf, td)
        if age > pm.silence_timeout_s:
            raise BoardSilent(
                f"the board at {self.port} sent no analog sample for {1e3 * age:.0f} ms "
                f"(limit board.silence_timeout_s = {pm.silence_timeout_s:g} s)"
            )
        foot = self._foot.value
        return SensorReading(
            t_s,
            vf * pm.vref_v,
            vd * pm.vref_v,
            foot_switch_pressed=(foot is False),
            kill=False,
        )

    def _reader_behind(self) -> bool:
        """Bytes wait unparsed: our reader thread, not the board, is late (the main thread
        held the interpreter, e.g. a garbage collection before the loop). Give it up to one
        silence timeout to catch up; True once a new sample of each pot arrived and the
        queue is drained (the last one parsed is the board's latest)."""
        try:
            if not self.board.sp.in_waiting:
                return False
        except (OSError, ValueError):
            return False
        pm = self.pin_map
        seen = dict(self.samples_received)
        deadline = self._clock() + pm.silence_timeout_s
        while self._clock() < deadline:
            fresh = all(self.samples_received[c] > seen[c] for c in (pm.finger_pot, pm.drum_pot))
            try:
                drained = self.board.sp.in_waiting < 6  # less than one sample still queued
            except (OSError, ValueError):
                return False
            if fresh and drained:
                return True
            time.sleep(2e-4)
        return False

    def write(self, cmd: ActuatorCommand) -> None:
        relay = cmd.mode is not DriveMode.OFF and cmd.motor_on
        force = cmd.mode is DriveMode.FORCE
        pulse = self.pin_map.volts_to_pulse_us(cmd.servo_target_v)
        try:
            if pulse != self._servo_pulse:
                if self._servo_pulse is None:
                    # attach at this set-point: SERVO_CONFIG then one write of the pulse
                    self.board.servo_config(
                        self.pin_map.servo,
                        self.pin_map.min_pulse_us,
                        self.pin_map.max_pulse_us,
                        pulse,
                    )
                else:
                    self._servo.write(pulse)
                self._servo_pulse = pulse
            if (relay, force) != self._outputs:
                self._relay.value = int(relay)
                self._force.value = int(force)
                # the relay's port first: opening the relay never waits for another write
                self._write_ports({self._relay.port})
                if self._force.port is not self._relay.port:
                    self._write_ports({self._force.port})
                self._outputs = (relay, force)
        except (OSError, ValueError) as exc:
            raise DeviceError(f"writing to the board at {self.port} failed: {exc}") from exc

    def close(self) -> None:
        """Relay open, force-select LOW, servo detached, reporting off, port closed."""
        if self.closed:
            return
        self.closed = True
        board = self.board
        try:
            self._relay.value = 0
            self._force.value = 0
            self._write_ports({self._relay.port, self._force.port})
            self._servo.mode = self._pf.OUTPUT  # SET_PIN_MODE OUTPUT detaches the servo
            self._servo_pulse = None
            for ch in (self.pin_map.finger_pot, self.pin_map.drum_pot):
                board.analog[ch].disable_reporting()
            self._foot.port.disable_reporting()
            board.sp.flush()
        except Exception:  # noqa: BLE001, S110 - best effort: the port may be gone
            pass
        finally:
            self._stop.set()
            try:
                board.sp.cancel_read()
            except Exception:  # noqa: BLE001 - not every port type can cancel
                pass
            if self._reader is not None:
                self._reader.join(1.0)
            board.exit()

    def _abandon(self, sp) -> None:
        """A failed open: outputs LOW if they were configured, then close the port."""
        self._stop.set()
        if self._reader is not None:
            try:
                sp.cancel_read()
            except Exception:  # noqa: BLE001
                pass
            self._reader.join(1.0)
        try:
            if hasattr(self, "_relay"):
                self._relay.value = 0
                self._force.value = 0
                self._write_ports({self._relay.port, self._force.port})
            sp.flush()
        except Exception:  # noqa: BLE001
            pass
        sp.close()
        self.closed = True


def sampling_interval_for(loop_rate_hz: float, baud: int) -> int:
    """The sampling interval (whole ms) for a loop at ``loop_rate_hz``: one sample per cycle,
    or the shortest interval the wire carries at ``baud`` (two pots, one finger)."""
    from .firmata_budget import budget

    want = max(1, int(round(1e3 / loop_rate_hz))) if loop_rate_hz > 0 else 1
    return max(want, budget(baud).min_interval_ms())


def open_firmata(
    board: str,
    *,
    pin_map: str | None = None,
    baud: int | None = None,
    sampling_interval_ms: int | None = None,
    reset_wait_s: float | None = None,
    loop_rate_hz: float = 1000.0,
) -> FirmataDevice:
    """Open the ``firmata`` backend on port ``board`` with the pin map file ``pin_map``.

    ``baud``, ``sampling_interval_ms`` and ``reset_wait_s`` override the file.
    Without a sampling interval in the file or the arguments, it is set for
    the loop (:func:`sampling_interval_for`). Raises :class:`BoardUnavailable`,
    :class:`BoardNotFirmata`, :class:`~haptic_pc.firmata_pins.PinMapError` (a
    ``ValueError``).
    """
    from .firmata_budget import budget

    if not board:
        raise ValueError("the firmata backend needs --board PORT")
    pm = load_pin_map(pin_map, baud=baud, reset_wait_s=reset_wait_s)
    if sampling_interval_ms is None and not _file_sets(pin_map, "sampling_interval_ms"):
        sampling_interval_ms = sampling_interval_for(loop_rate_hz, pm.baud)
    pm = load_pin_map(
        pin_map, baud=baud, reset_wait_s=reset_wait_s, sampling_interval_ms=sampling_interval_ms
    )
    dev = FirmataDevice(board, pm)
    b = budget(pm.baud)
    use = b.usage(1e3 / pm.sampling_interval_ms)
    dev.summary = (
        f"{dev.firmware} at {board}, {pm.baud} baud; A{pm.finger_pot} A{pm.drum_pot} every "
        f"{pm.sampling_interval_ms} ms ({b.board_bytes_per_sample} bytes per sample, "
        f"{100 * use:.0f} % of the wire)"
        + ("; WARNING: more than the wire carries, samples will lag" if use > 1 else "")
    )
    return dev


def _file_sets(path: str | None, key: str) -> bool:
    if path is None:
        return False
    import tomllib

    try:
        with open(path, "rb") as f:
            return key in tomllib.load(f).get("board", {})
    except (OSError, tomllib.TOMLDecodeError, AttributeError):
        return False  # load_pin_map reports it
