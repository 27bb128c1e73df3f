"""The real-time loop for a mechanism: :class:`RealTimeLoop` with J joints a cycle.

Rules of this module: the timing, the sender thread, the stop rules and the
safe end are :class:`~haptic_pc.loop.RealTimeLoop`'s, unchanged (as for the
hand, :mod:`haptic_pc.hand_loop`); a mechanism replaces only the per-cycle
steps: read the device (joint positions and carriers, SI), run
:class:`~haptic_pc.mechanism_core.MechanismCore`, write its checked command,
send one report frame per exchange (and an announcement frame of
``MODE_SAFE`` / ``MODE_FREE`` when the safe state begins or ends), log one
row, and summarise the tip in the progress line.
"""

from __future__ import annotations

import math

from protocol import Status

from .loop import RealTimeLoop
from .mechanism_core import MechanismCore, MechanismCycleResult, MechanismInputs

__all__ = ["MechanismLoop", "MechanismSummary"]


class MechanismSummary:
    """The progress line's part for a mechanism: the tip's range, stop contacts,
    replies applied and safe cycles in the interval."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.n = 0
        self.lo = [math.inf] * 3
        self.hi = [-math.inf] * 3
        self.contact = 0
        self.replies = 0
        self.safe = 0

    def add(self, res: MechanismCycleResult) -> None:
        self.n += 1
        for i, v in enumerate(res.tip_m):
            if math.isfinite(v):
                self.lo[i] = min(self.lo[i], v)
                self.hi[i] = max(self.hi[i], v)
        self.contact += any(res.stop_contacts)
        self.replies += res.reply
        self.safe += res.safe

    def line(self) -> str:
        """``tip x a..b y ... mm, stop contact p %, replies r, safe s %``, then reset."""
        if self.n == 0:
            return "no cycles"
        parts = []
        for axis, lo, hi in zip("xyz", self.lo, self.hi, strict=True):
            parts.append(f"{axis} {1e3 * lo:.1f}..{1e3 * hi:.1f}" if lo <= hi else f"{axis} -")
        text = (
            f"tip {' '.join(parts)} mm, stop contact {100 * self.contact / self.n:.0f} %, "
            f"replies {self.replies}, safe {100 * self.safe / self.n:.0f} %"
        )
        self.reset()
        return text


class MechanismLoop(RealTimeLoop):
    """Runs a :class:`MechanismCore` against a mechanism device (see the module docstring).

    The arguments are :class:`RealTimeLoop`'s, with ``core`` a
    :class:`MechanismCore`, ``device`` a
    :class:`~simulation.mechanisms.device.MechanismDevice` (or anything with its
    ``read`` / ``write`` / ``write_safe`` / ``stop_contacts``) and ``log`` a
    :class:`~haptic_pc.mechanism_log.MechanismCycleLog`.
    """

    core: MechanismCore

    def __init__(self, core: MechanismCore, device, endpoint: object | None, **kw) -> None:
        if device.n_joints != core.n_joints:
            raise ValueError(f"the device has {device.n_joints} joints, the core {core.n_joints}")
        super().__init__(core, device, endpoint, **kw)  # type: ignore[arg-type]

    def _read(self, t_s: float) -> MechanismInputs:  # type: ignore[override]
        r = self.device.read(t_s)
        ov = self.overrides
        foot = ov.foot_switch_pressed and (not ov.foot_switch_script or ov._scripted(t_s))
        return MechanismInputs(
            t_s=r.t_s,
            q=r.q,
            carriers=r.carriers,
            stop_contacts=self.device.stop_contacts(),
            foot_switch=foot,
            kill=ov.kill,
        )

    def _step(self, reading, received: list, heard: bool) -> MechanismCycleResult:  # type: ignore[override]
        res = self.core.cycle(reading, received, heard=heard)
        c = res.command
        self.device.write(c.targets, c.brakes, c.link_forces, c.park)
        return res

    def _outgoing(self, res: MechanismCycleResult) -> bytes:  # type: ignore[override]
        if res.report_frame is None:
            return b""
        ep = self.endpoint
        data = ep.prepare_frame(res.report_frame)
        if res.mode_frame is not None:
            data += ep.prepare_announcement_frame(tuple(Status(c) for c in res.mode_frame))
        return data

    def _new_summary(self) -> MechanismSummary:  # type: ignore[override]
        return MechanismSummary()

    def _summarise(self, summary: MechanismSummary, res: MechanismCycleResult) -> None:  # type: ignore[override]
        summary.add(res)

    def _write_safe(self, last: MechanismCycleResult | None) -> object:  # type: ignore[override]
        self.device.write_safe()
        return None

    def _safe_row(self, last: MechanismCycleResult, reason: str) -> MechanismCycleResult:  # type: ignore[override]
        return last.made_safe(last.t_s + self.period_s, f"end of run: {reason}")
