"""The real-time loop for a hand: :class:`RealTimeLoop` with N fingers per cycle.

Rules of this module: the timing, the sender thread, the stop rules and the
safe end are :class:`~haptic_pc.loop.RealTimeLoop`'s, unchanged; a hand
replaces only the per-cycle steps: read the whole hand once
(:meth:`~shared.device.HandDevice.read_hand`), run :class:`HandCore`, write
every finger's command at once, send one report frame per exchange (and an
announcement frame of every finger's mode when one changed), log one hand
row, and summarise each finger in the progress line. With one finger agreed
on the link (a hand of one) the bytes are today's single bytes.
"""

from __future__ import annotations

from protocol import Status
from shared.device import HandDevice, HandReading, safe_command

from .hand import HandCore, HandCycleResult
from .loop import RealTimeLoop
from .progress import IntervalSummary

__all__ = ["HandLoop", "HandSummary"]


class HandSummary:
    """One :class:`IntervalSummary` per finger: the progress line has a part per finger."""

    def __init__(self, fingers: int) -> None:
        self.fingers = [IntervalSummary() for _ in range(fingers)]

    def add(self, res: HandCycleResult) -> None:
        for s, r in zip(self.fingers, res.fingers, strict=True):
            s.add(r.mode, r.beta_deg, r.force_percent)

    def line(self) -> str:
        """``finger 1: ...; finger 2: ...`` (each as the one-finger line), then reset."""
        return "; ".join(f"finger {i + 1}: {s.line()}" for i, s in enumerate(self.fingers))


class HandLoop(RealTimeLoop):
    """Runs a :class:`HandCore` against a :class:`HandDevice` (see the module docstring).

    The arguments are :class:`RealTimeLoop`'s, with ``core`` a :class:`HandCore`,
    ``device`` a :class:`HandDevice` and ``log`` a
    :class:`~haptic_pc.hand_log.HandCycleLog`; ``on_cycle`` gets each
    :class:`HandCycleResult`.
    """

    core: HandCore
    device: HandDevice

    def __init__(self, core: HandCore, device: HandDevice, endpoint: object | None, **kw) -> None:
        if device.fingers != core.fingers:
            raise ValueError(f"the device has {device.fingers} fingers, the core {core.fingers}")
        super().__init__(core, device, endpoint, **kw)  # type: ignore[arg-type]

    def _read(self, t_s: float) -> HandReading:  # type: ignore[override]
        return self.overrides.apply(self.device.read_hand(t_s))  # type: ignore[arg-type]

    def _step(self, reading, received: list, heard: bool) -> HandCycleResult:  # type: ignore[override]
        res = self.core.cycle(reading, received, heard=heard)
        self.device.write_hand(res.commands)
        return res

    def _outgoing(self, res: HandCycleResult) -> bytes:  # type: ignore[override]
        if res.report_frame is None:
            return b""
        ep = self.endpoint
        if ep.connection.fingers == 1:  # a hand of one: today's single bytes
            r = res.fingers[0]
            data = ep.prepare(r.report_byte)
            if r.mode_report is not None:
                data += ep.prepare(r.mode_report)
            return data
        data = ep.prepare_frame(res.report_frame)
        if res.mode_frame is not None:
            data += ep.prepare_announcement_frame(tuple(Status(c) for c in res.mode_frame))
        return data

    def _new_summary(self) -> HandSummary:  # type: ignore[override]
        return HandSummary(self.core.fingers)

    def _summarise(self, summary: HandSummary, res: HandCycleResult) -> None:  # type: ignore[override]
        summary.add(res)

    def _write_safe(self, last: HandCycleResult | None) -> object:  # type: ignore[override]
        if last is None:
            cmds = tuple(safe_command(v) for v in self.device.servo_max_v)
        else:
            cmds = tuple(safe_command(c.servo_target_v) for c in last.commands)
        self.device.write_hand(cmds)
        return cmds

    def _safe_row(self, last: HandCycleResult, reason: str) -> HandCycleResult:  # type: ignore[override]
        return last.made_safe(last.t_s + self.period_s, f"end of run: {reason}")



