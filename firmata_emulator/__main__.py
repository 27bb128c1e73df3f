"""``python -m firmata_emulator``: an emulated StandardFirmata board, the simulated rig behind it.

Runs on one end of a serial pair (a socat pty, or any pyserial port/URL) and
answers what a host's Firmata client sends (:mod:`firmata_emulator.board`);
the simulated finger, drum, motor, pots and pedal (:mod:`simulation`) are
wired to the pins as the pin map file says (:mod:`firmata_emulator.rig`).
The world runs on the emulator's own clock, from the moment the host first
enables analog reporting; analog values are sent every sampling interval.

Pacing (default on): ptys ignore the baud rate, so every byte is given its
wire time, 10 bits / baud, in both directions: an answer leaves when its last
byte would have left the UART (after the bytes queued before it), a host byte
is acted on when it would have arrived. As on the Arduino, the firmware's loop
blocks while its 64-byte transmit buffer is full, so a sampling interval the
wire cannot carry slows the samples down instead of queueing them forever.

On start it sends what StandardFirmata's ``setup()`` sends unasked: the
protocol version and the firmware report (a host that opens the port later
loses them to pyserial's flush on open and asks, as pyfirmata2 does).

Prints ``READY port=... baud=... pace=...`` on stdout once the port is open;
logs to stderr; with ``--status FILE`` writes the pins and the world as JSON
(at most every 50 ms while they change, and at exit). Exit codes: 0 stopped
(SIGINT/SIGTERM, or the host's end of the pair closed), 2 bad arguments,
3 port unavailable.

Faults for tests: ``--fault garbage`` (a board that is not Firmata: random
bytes in answer to everything and a stream of them), ``--fault mute`` (sends
nothing), ``--silent-after S`` (stops sending S s after reporting started,
still obeys the host's writes).
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import random
import select
import signal
import sys
import time
from pathlib import Path

from .board import startup_messages

EXIT_OK, EXIT_USAGE, EXIT_PORT = 0, 2, 3
TX_BUFFER_BYTES = 64  # the ATmega328's HardwareSerial transmit buffer
TX_QUEUE_MAX = 64  # messages waiting for a pty that is full (a host that stopped reading)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m firmata_emulator",
        description="An emulated Arduino Uno running StandardFirmata, with the simulated finger "
        "rig behind its pins. Exit codes: 0 stopped, 2 bad arguments, 3 port unavailable.",
    )
    p.add_argument("--port", required=True, help="serial port or pyserial URL (a socat pty end)")
    p.add_argument(
        "--pin-map", metavar="FILE", help="the wiring (TOML; default: docs/hardware.md's)"
    )
    p.add_argument("--baud", type=int, help="serial rate (default: the pin map's, 115200)")
    p.add_argument(
        "--no-pace", dest="pace", action="store_false", help="do not model the wire time"
    )
    p.add_argument("--operator", default="tap", help="simulated operator (haptic-pc's names)")
    p.add_argument(
        "--operator-param", action="append", default=[], metavar="KEY=VALUE", type=_key_value
    )
    p.add_argument("--scene", metavar="FILE", help="simulated world from a scene file (TOML)")
    p.add_argument("--status", metavar="FILE", type=Path, help="write pin and world state here")
    p.add_argument("--fault", choices=("none", "garbage", "mute"), default="none")
    p.add_argument("--silent-after", type=float, metavar="S", help="stop sending S s into the run")
    p.add_argument("--seed", type=int, default=1, help="random seed of --fault garbage")
    p.add_argument(
        "--realtime",
        action="store_true",
        help="ask for SCHED_FIFO 40 (below haptic-pc's 50); off by default: on a shared "
        "machine two real-time processes can starve the socat that carries the bytes",
    )
    p.add_argument(
        "--timing-log",
        metavar="FILE",
        type=Path,
        help="benchmarks: one line per analog report sent ('a CHANNEL T') and per analog "
        "write acted on ('w COUNT T'), T = CLOCK_MONOTONIC seconds when sampled / acted on",
    )
    return p


def _key_value(text: str) -> tuple[str, float]:
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{key}: {value!r} is not a number") from None


def _say(text: str) -> None:
    print(f"firmata-emulator: {text}", file=sys.stderr, flush=True)


class Emulator:
    """The process: port, pacing, the board's clock, the rig."""

    def __init__(self, args: argparse.Namespace, pin_map, rig, sp) -> None:
        self.args = args
        self.pm = pin_map
        self.rig = rig
        self.board = rig.board
        self.sp = sp
        self.fd = sp.fileno()
        self.baud = args.baud or pin_map.baud
        self.byte_s = 10.0 / self.baud if args.pace else 0.0
        self.tx: collections.deque[tuple[float, bytes]] = collections.deque()
        self.tx_free_at = 0.0
        self.rx: collections.deque[tuple[float, bytes]] = collections.deque()
        self.rx_free_at = 0.0
        self.t_start: float | None = None
        self.next_sample = 0.0
        self.stop = False
        self.reason = "stopped"
        self.bytes_in = self.bytes_out = self.samples = 0
        self.status_dirty = True
        self.status_at = 0.0
        self.rng = random.Random(args.seed)
        self.timing = open(args.timing_log, "w") if args.timing_log else None  # noqa: SIM115

    # ---------------------------------------------------------------- timing
    def world_t(self, now: float) -> float:
        return 0.0 if self.t_start is None else now - self.t_start

    def silent(self, now: float) -> bool:
        if self.args.fault == "mute":
            return True
        s = self.args.silent_after
        return s is not None and self.t_start is not None and now - self.t_start >= s

    def send(self, data: bytes, now: float) -> None:
        if not data or self.silent(now):
            return
        at = max(now, self.tx_free_at) + len(data) * self.byte_s
        self.tx_free_at = at
        self.tx.append((at, data))

    def tx_backlog(self, now: float) -> int:
        if self.byte_s == 0:
            return 0
        return int(max(0.0, self.tx_free_at - now) / self.byte_s)

    def tx_blocked(self, now: float) -> bool:
        """The firmware's loop would block: its transmit buffer (or the pty) is full."""
        return self.tx_backlog(now) > TX_BUFFER_BYTES - 6 or len(self.tx) >= TX_QUEUE_MAX

    # ------------------------------------------------------------------ work
    def on_host_bytes(self, data: bytes, now: float) -> None:
        if self.args.fault == "garbage":
            self.send(bytes(self.rng.randrange(256) for _ in range(2 * len(data) + 3)), now)
            return
        writes = self.board.analog_writes
        answer = self.board.feed(data)
        self.send(answer, now)
        if self.timing is not None and self.board.analog_writes != writes:
            self.timing.write(f"w {self.board.analog_writes - writes} {now:.6f}\n")
        if self.board.just_enabled:
            if self.t_start is None:
                self.t_start = now
                self.next_sample = now
                _say("the host enabled analog reporting: the simulated world starts")
            chans = set(self.board.just_enabled)
            self.board.just_enabled.clear()
            msg = self.board.sample(self.rig.counts(self.world_t(now)), chans)
            self.log_samples(msg, now)
            self.send(msg, now)
        self.send(self.board.digital_report(self.rig.input_levels()), now)
        self.rig.apply_outputs(self.world_t(now))
        self.status_dirty = True

    def on_sample(self, now: float) -> None:
        t = self.world_t(now)
        counts = self.rig.counts(t)
        msg = self.board.sample(counts)
        self.log_samples(msg, now)
        self.send(msg, now)
        self.send(self.board.digital_report(self.rig.input_levels()), now)
        if msg:
            self.samples += 1

    def log_samples(self, msg: bytes, now: float) -> None:
        if self.timing is None or self.silent(now):
            return
        for i in range(0, len(msg), 3):
            self.timing.write(f"a {msg[i] & 0x0F} {now:.6f}\n")

    def garbage_chatter(self, now: float) -> None:
        # a sketch that is not Firmata, printing away
        self.send(bytes(self.rng.randrange(256) for _ in range(6)), now)

    def write_status(self, now: float, final: bool = False) -> None:
        path = self.args.status
        if path is None:
            return
        doc = self.rig.status()
        doc.update(
            t_s=self.world_t(now),
            bytes_in=self.bytes_in,
            bytes_out=self.bytes_out,
            samples_sent=self.samples,
            baud=self.baud,
            paced=bool(self.byte_s),
            final=final,
            reason=self.reason if final else None,
        )
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(doc) + "\n")
        os.replace(tmp, path)
        self.status_dirty = False
        self.status_at = now

    def run(self) -> None:
        clock = time.monotonic
        interval = lambda: self.board.sampling_interval_ms / 1e3  # noqa: E731
        chatter_at = clock()
        if self.args.fault != "garbage":  # StandardFirmata's setup(): version, then firmware
            self.send(startup_messages(), chatter_at)
        while not self.stop:
            now = clock()
            while self.tx and self.tx[0][0] <= now:
                _, data = self.tx.popleft()
                try:
                    n = os.write(self.fd, data)
                except BlockingIOError:
                    n = 0
                except OSError as exc:
                    self.reason = f"the host's end closed ({exc.strerror})"
                    return
                self.bytes_out += n
                if n < len(data):  # the pty is full (the host is not reading): retry the rest
                    self.tx.appendleft((now + 1e-3, data[n:]))
                    break
            while self.rx and self.rx[0][0] <= now:
                _, data = self.rx.popleft()
                self.on_host_bytes(data, now)
            if self.args.fault == "garbage" and now >= chatter_at:
                self.garbage_chatter(now)
                chatter_at = now + 1e-3
            elif self.t_start is not None and now >= self.next_sample:
                # the firmware's loop blocks while its transmit buffer is full
                if not self.tx_blocked(now):
                    self.on_sample(now)
                    self.next_sample += interval()
                    if self.next_sample < now - interval():
                        self.next_sample = now
            if self.status_dirty and now - self.status_at >= 0.05:
                self.write_status(now)
            wake = [now + 0.05]
            if self.tx:
                wake.append(self.tx[0][0])
            if self.rx:
                wake.append(self.rx[0][0])
            if self.t_start is not None:
                wake.append(
                    self.next_sample
                    if not self.tx_blocked(now)
                    else now + max(6 * self.byte_s, 1e-3)
                )
            if self.args.fault == "garbage":
                wake.append(chatter_at)
            timeout = max(0.0, min(wake) - clock())
            try:
                ready, _, _ = select.select([self.fd], [], [], timeout)
            except InterruptedError:
                continue
            if ready:
                try:
                    data = os.read(self.fd, 4096)
                except OSError as exc:
                    self.reason = f"the host's end closed ({exc.strerror})"
                    self.drain_rx()
                    return
                if not data:
                    self.reason = "the host's end closed"
                    self.drain_rx()
                    return
                now = clock()
                self.bytes_in += len(data)
                at = max(now, self.rx_free_at) + len(data) * self.byte_s
                self.rx_free_at = at
                self.rx.append((at, data))

    def read_pending(self) -> None:
        """On a stop: take in what the host already sent (its last pin writes)."""
        try:
            while True:
                data = os.read(self.fd, 4096)
                if not data:
                    break
                self.bytes_in += len(data)
                self.rx.append((time.monotonic(), data))
        except OSError:
            pass
        self.drain_rx()

    def drain_rx(self) -> None:
        """The host is gone: act on what it sent before it went (its last pin writes)."""
        while self.rx:
            at, data = self.rx.popleft()
            self.on_host_bytes(data, at)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from haptic_pc.firmata_pins import PinMapError, load_pin_map

    try:
        pin_map = load_pin_map(args.pin_map, baud=args.baud)
    except PinMapError as exc:
        _say(f"error: {exc}")
        return EXIT_USAGE
    if args.silent_after is not None and not args.silent_after >= 0:
        _say("error: --silent-after must be >= 0")
        return EXIT_USAGE
    from shared.blas import pin_blas_threads

    pin_blas_threads()
    import serial

    from haptic_pc.simulated import open_simulated

    from .board import EmulatedBoard
    from .rig import Rig

    try:
        device = open_simulated(
            args.operator, scene=args.scene, operator_params=dict(args.operator_param)
        )
    except (ValueError, TypeError, OSError) as exc:
        _say(f"error: the simulated rig: {exc}")
        return EXIT_USAGE
    try:
        sp = serial.serial_for_url(args.port, baudrate=pin_map.baud, timeout=0)
    except (serial.SerialException, OSError, ValueError) as exc:
        _say(f"error: cannot open {args.port}: {exc}")
        return EXIT_PORT
    os.set_blocking(sp.fileno(), False)
    emu = Emulator(args, pin_map, Rig(device, EmulatedBoard(), pin_map), sp)

    def on_signal(signum: int, _frame: object) -> None:
        emu.stop = True
        emu.reason = f"stopped by {signal.Signals(signum).name}"

    if args.realtime:
        from shared.app import request_realtime_priority

        _say(f"scheduling: {request_realtime_priority(40)}")
    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    print(
        f"READY port={args.port} baud={emu.baud} pace={'on' if emu.byte_s else 'off'} "
        f"fault={args.fault}",
        flush=True,
    )
    try:
        emu.run()
        if emu.stop:
            emu.read_pending()
    finally:
        now = time.monotonic()
        emu.write_status(now, final=True)
        _say(
            f"{emu.reason}: {emu.bytes_in} bytes in, {emu.bytes_out} out, "
            f"{emu.samples} samples, {emu.board.dropped} dropped"
        )
        if emu.timing is not None:
            emu.timing.close()
        try:
            sp.close()
        except OSError:
            pass
    return EXIT_OK


if __name__ == "__main__":
    raise SystemExit(main())
