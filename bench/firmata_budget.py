"""The Firmata board's serial budget, worked out and measured through the emulated board.

For each baud rate (57600, StandardFirmata's default, and 115200) and 1..3 fingers
(two pots each: 2, 4, 6 analog channels of the Uno), at the shortest sampling
interval the wire carries (and, as a warning, 1 ms at 57600, which it does not):

* worked out (:mod:`haptic_pc.firmata_budget`): bytes per sample, the wire's
  maximum sample rate and the fastest sampling interval that fits;
* measured, with the emulator pacing every byte at 10 bits / baud and the real
  backend (pyfirmata2's parser, :class:`haptic_pc.firmata_backend.FirmataDevice`)
  reading it: samples per second per channel, the fraction of 1 kHz host cycles
  that saw a new sample, and the added latency board -> host (from the moment
  the emulated board sampled its ADC to the backend's callback) and host ->
  board (from the host's servo write to the board acting on it). Both
  processes stamp with CLOCK_MONOTONIC, the same clock system-wide.

The host cycles once per sampling interval and writes the worst case every
cycle: a servo pulse and a relay toggle (6 bytes) per finger. The emulator runs
with ``--realtime`` (SCHED_FIFO 40): a microcontroller has a core of its own.

    python bench/firmata_budget.py [--seconds 4]

Writes ``out/bench/firmata_budget.json`` and ``.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
OUT = REPO / "out" / "bench"
sys.path.insert(0, str(REPO))

from haptic_pc.firmata_backend import open_firmata  # noqa: E402
from haptic_pc.firmata_budget import budget  # noqa: E402
from shared.device import ActuatorCommand, DriveMode  # noqa: E402
from shared.latency import percentile  # noqa: E402


def _start(cmd: list[str], prefix: str) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, start_new_session=True
    )
    assert proc.stdout is not None
    line = proc.stdout.readline()
    if not line.startswith(prefix):
        proc.kill()
        raise RuntimeError(f"{cmd[:3]} did not start: {line!r}")
    return proc, line


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(20)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def one_run(baud: int, fingers: int, seconds: float, interval_ms: int, host_hz: float) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix="firmatabench-"))
    a, b = str(tmp / "board"), str(tmp / "host")
    timing = tmp / "timing.txt"
    socat, _ = _start(["bash", str(REPO / "tools" / "socat_pair.sh"), a, b], "PAIR")
    emu = None
    try:
        emu, _ = _start(
            [
                sys.executable,
                "-m",
                "firmata_emulator",
                "--port",
                a,
                "--baud",
                str(baud),
                "--operator",
                "tap",
                "--timing-log",
                str(timing),
                "--realtime",
            ],
            "READY",
        )
        dev = open_firmata(b, reset_wait_s=0, sampling_interval_ms=interval_ms)
        sp = dev.board.sp
        # the other fingers: their pots reported, their servo and relay written every cycle
        for ch in range(2, 2 * fingers):
            sp.write(bytes([0xC0 | ch, 1]))
        recv: list[float] = []
        finger_pin = dev.board.analog[dev.pin_map.finger_pot]
        cb = finger_pin.callback

        def on_sample(value: float) -> None:
            recv.append(time.monotonic())
            cb(value)

        before = dev.samples_received[dev.pin_map.finger_pot]  # received before the swap
        finger_pin.register_callback(on_sample)
        sent: list[float] = []
        period = 1.0 / host_hz
        n = int(seconds / period)
        fresh = 0
        last_seen = 0
        t0 = time.monotonic()
        for k in range(n):
            dev.read(k * period)
            if len(recv) != last_seen:
                fresh += 1
                last_seen = len(recv)
            target = 2.0 + 0.5 * (k % 2)
            dev.write(ActuatorCommand(DriveMode.FORCE, target, bool(k % 2)))
            sent.append(time.monotonic())  # the backend's own servo write is the first
            for f in range(1, fingers):
                pulse = 1000 + (k % 2) * 100 + f
                sp.write(bytes([0xE0 | (9 + f), pulse & 0x7F, pulse >> 7, 0x91, k % 2, 0]))
            left = t0 + (k + 1) * period - time.monotonic()
            if left > 0:
                time.sleep(left)
        elapsed = time.monotonic() - t0
        n_recv_window = sum(1 for t in recv if t >= t0)
        dev.close()
        _stop(emu)
        emu = None
        lines = [ln.split() for ln in timing.read_text().splitlines() if ln]
        sampled = [float(x[2]) for x in lines if x[0] == "a" and x[1] == "0"]
        acted = [float(x[2]) for x in lines if x[0] == "w"]
        counts = [int(x[1]) for x in lines if x[0] == "w"]
        # board -> host: the k-th finger-pot report sampled vs received
        sampled = sampled[before:]
        m = min(len(sampled), len(recv))
        up = (np.array(recv[:m]) - np.array(sampled[:m]))[m // 10 :]  # skip the start-up
        # host -> board: match the backend's servo writes (the first write of each cycle)
        acted_first = []
        total = 0
        for t, c in zip(acted, counts, strict=True):
            for _ in range(c):
                if total % fingers == 0:
                    acted_first.append(t)
                total += 1
        m2 = min(len(acted_first), len(sent))
        down = (np.array(acted_first[:m2]) - np.array(sent[:m2]))[m2 // 10 :]
    finally:
        if emu is not None:
            _stop(emu)
        _stop(socat)
    theory = budget(baud, fingers)
    return {
        "baud": baud,
        "fingers": fingers,
        "channels": 2 * fingers,
        "interval_ms": interval_ms,
        "host_hz_set": host_hz,
        "host_bytes_per_s": theory.host_bytes_per_cycle_worst * host_hz,
        "wire_bytes_per_s": theory.bytes_per_s,
        "bytes_per_sample": theory.board_bytes_per_sample,
        "host_bytes_per_cycle": theory.host_bytes_per_cycle_worst,
        "theory_max_sample_hz": theory.max_sample_hz,
        "theory_max_loop_hz": theory.max_loop_hz,
        "theory_min_interval_ms": theory.min_interval_ms(),
        "measured_sample_hz": n_recv_window / elapsed,
        "host_cycles_hz": n / elapsed,
        "fresh_fraction": fresh / n,
        "up_latency_ms_p50": 1e3 * percentile(sorted(up.tolist()), 50),
        "up_latency_ms_p99": 1e3 * percentile(sorted(up.tolist()), 99),
        "down_latency_ms_p50": 1e3 * percentile(sorted(down.tolist()), 50),
        "down_latency_ms_p99": 1e3 * percentile(sorted(down.tolist()), 99),
        "wire_ms_per_sample": theory.sample_wire_ms,
    }


#: (baud, fingers, sampling interval ms); the host cycles once per sample. The first row
#: is over the wire on purpose (1 kHz at 57600 needs 6000 bytes/s each way, 5760 fit).
CONFIGS = (
    (57600, 1, 1),
    (57600, 1, 2),
    (57600, 2, 3),
    (57600, 3, 4),
    (115200, 1, 1),
    (115200, 2, 2),
    (115200, 3, 2),
)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=4.0)
    args = p.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    rows = []
    for baud, fingers, interval_ms in CONFIGS:
        r = one_run(baud, fingers, args.seconds, interval_ms, 1e3 / interval_ms)
        rows.append(r)
        print(json.dumps(r), flush=True)
    (OUT / "firmata_budget.json").write_text(json.dumps(rows, indent=2) + "\n")
    head = (
        "| baud | fingers | interval | host cycles/s | bytes/sample | wire max samples/s | "
        "measured samples/s | cycles with a new sample | board->host p50 / p99 | "
        "host->board p50 / p99 |\n"
        "|---|---|---|---|---|---|---|---|---|---|\n"
    )
    body = "".join(
        f"| {r['baud']} | {r['fingers']} | {r['interval_ms']} ms | {r['host_cycles_hz']:.0f} | "
        f"{r['bytes_per_sample']} | "
        f"{r['theory_max_sample_hz']:.0f} | {r['measured_sample_hz']:.0f} | "
        f"{100 * r['fresh_fraction']:.0f} % | "
        f"{r['up_latency_ms_p50']:.2f} / {r['up_latency_ms_p99']:.2f} ms | "
        f"{r['down_latency_ms_p50']:.2f} / {r['down_latency_ms_p99']:.2f} ms |\n"
        for r in rows
    )
    (OUT / "firmata_budget.md").write_text(head + body)
    print(head + body)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
