"""Chapter 4 of the source, re-run with simulated subjects: a 2^3 factorial over K, B, S.

The source's study (§4.2): 12 subjects, 8 surfaces (K, B, S at two levels,
Table 4.1) under each controller, the surface placed at random 40-70 deg;
the subject extends the finger fully, then flexes "until they felt contact"
and reports where the surface began. Recorded: the error in perceived
contact position, the oscillation amplitude (max - min of the prior 10
finger positions when the edge is reported) and a forced choice "which felt
more like a wall".

**The simulated subjects** (:mod:`experiments.subject_model`: every number from
published human data, cited there, or marked as an assumption; none fitted to
the source's chapter 4 outcomes):

* The subject flexes from 10 deg toward a target 25 deg past the surface (they
  do not know where it is) along a minimum-jerk path at their own peak speed.
* Contact is perceived as a rise of the fingertip force above a running
  baseline by the force JND (7 %, floor 0.18 N), held for 20 ms, or as the
  force itself above four floors; forces felt while the subject is still
  speeding up on the first approach are taken for the device's inertia. The
  felt edge is the finger's true angle where that rise began.
* One reaction time later the subject acts: holds there (``stop``) or 2 deg
  past (``press``); on a soft boundary (the force still under two floors) backs
  off 8 deg and crosses again, up to twice, and reports the mean of the
  crossings straight away; on a surface that pushes back and forth (3 force
  reversals within 0.5 s) backs off 2 deg short of the edge (adaptation).
* The reported edge is the felt edge plus the subject's position-sense bias and
  this trial's position-sense scatter (index-MCP joint-position sense). The
  trial ends at the report (the display sends STOP); a single touch is reported
  1.2 s after the hold begins, so the last 10 positions sent at 11 Hz no longer
  include the approach. The oscillation is the max - min of the last 10 finger
  angles sent to the VR side (whole degrees, one per exchange) at the report.
* Hand stiffness and damping vary per subject: 300-800 N/m and 3-8 N s/m
  (log-uniform). That is stiffer than the simulation's nominal relaxed hand
  (100 N/m): a subject probing for an edge co-contracts, and fingertip
  stiffness rises with the force applied (Hajian and Howe 1994, cited in the
  source's chapter 2).

**Wall-likeness proxy for the forced choice.** The same subject also
touches a *real* wall (an immovable stop at the surface; chapter 2's "real
finger on a real wall"). For each controller the felt force-time profile
over the 400 ms after first contact is compared with that reference:
``d = rms(F - F_real) / rms(F_real)``. The subject chooses the controller
with the smaller ``d``, or "same" when the two differ by less than a 10 %
Weber fraction of the larger.

Everything here runs in lockstep (:func:`lockstep.run_lockstep`):
the real haptic core and controllers, vr_pc's contact model and the wire
codec, the simulated world; no serial port, no sleeping. Each trial is a
pure function of a JSON-able scene, so :mod:`experiments.sweep` runs them in
parallel and caches them.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from simulation.operator import OperatorScript

from .stats import effect_names, effects
from .subject_model import ASSUMED, SimSubject, make_subjects, proprioceptive_error_deg

__all__ = [
    "FACTOR_LEVELS",
    "EdgeFindingOperator",
    "SimSubject",
    "make_subjects",
    "run_trial",
    "study_scenes",
    "surface_levels",
    "trial_point",
]

#: Table 4.1 (N/m, N s/m, Hz). B depends on S: (value at 11 Hz, value at 29 Hz).
FACTOR_LEVELS = {
    "K": (71.42, 7142.0),
    "B": ((6.5, 2.46), (650.0, 246.0)),
    "S": (11.0, 29.0),
}
TRIAL_VERSION = "chapter4-v5"


def surface_levels(run: int) -> dict[str, float]:
    """K, B, S of run ``run`` (0..7) in standard (Yates) order: K fastest, then B, then S."""
    if not 0 <= run < 8:
        raise ValueError(f"run must be 0..7, got {run}")
    k_hi, b_hi, s_hi = run & 1, (run >> 1) & 1, (run >> 2) & 1
    s = FACTOR_LEVELS["S"][s_hi]
    b = FACTOR_LEVELS["B"][b_hi][s_hi]
    return {"K": FACTOR_LEVELS["K"][k_hi], "B": b, "S": s}


class EdgeFindingOperator(OperatorScript):
    """The subject's closed-loop intent: flex until contact is felt, then act on it.

    The senses and strategies are those of :mod:`experiments.subject_model`. It reads
    the force the device applies to the fingertip from the world on each operator
    tick (``world`` is set after the world is built). The fingertip-metre intent for
    the world comes from :meth:`simulation.operator.OperatorScript.intent_m`.
    """

    start_deg = 10.0
    overshoot_deg = 25.0
    settle_s = 1.2

    def __init__(self, subject: SimSubject, surface_deg: float) -> None:
        self.subject = subject
        self.target_deg = min(surface_deg + self.overshoot_deg, 178.0)
        self.world = None
        self.crossings: list[float] = []
        self.perceived_s: float | None = None
        self.perceived_deg: float | None = None
        self.adapted_s: float | None = None
        self.report_s: float | None = None
        self._seg = (0.2, self.start_deg, self.target_deg)  # (t0, from, to): rest 0.2 s first
        self._hold_deg: float | None = None
        self._reset_detector()
        self._baseline_n = 0.0
        self._last_t_s: float | None = None
        self._force_n = 0.0
        self._hold_s: float | None = None
        self._extreme_n = 0.0
        self._direction = 0
        self._reversals: list[float] = []

    # -- timing -------------------------------------------------------------------
    def _move_s(self, a: float, b: float) -> float:
        return 1.875 * abs(b - a) / self.subject.peak_speed_deg_s

    @classmethod
    def worst_case_s(cls, subject: SimSubject, surface_deg: float) -> float:
        """Longest trial the strategies can make: every crossing and the adaptation."""
        op = cls(subject, surface_deg)
        one = op._move_s(op.start_deg, op.target_deg)
        extra = ASSUMED["max_extra_crossings"] * (
            2 * op._move_s(0.0, ASSUMED["crossing_backoff_deg"] + cls.overshoot_deg)
            + subject.reaction_s
        )
        return 0.2 + one + extra + subject.reaction_s + ASSUMED["adapt_window_s"] + cls.settle_s

    # -- sensing ------------------------------------------------------------------
    def _reset_detector(self) -> None:
        self.above_since_s: float | None = None
        self.cross_deg: float | None = None
        self._pending: tuple[float, float] | None = None

    def _sense(self, t_s: float) -> None:
        if self.world is None:
            return
        force = self.world.contact_force_n() + (
            self.world.wall.force_n if self.world.wall is not None else 0.0
        )
        self._force_n = force
        dt = 0.0 if self._last_t_s is None else max(0.0, t_s - self._last_t_s)
        self._last_t_s = t_s
        rise = force - self._baseline_n
        threshold = self.subject.detection_threshold_n(self._baseline_n)
        if self.above_since_s is None:  # held while a rise is being confirmed
            self._baseline_n += (force - self._baseline_n) * min(
                1.0, dt / ASSUMED["baseline_time_constant_s"]
            )
        if self._pending is None and self._hold_deg is None and self._armed(t_s):
            absolute = ASSUMED["absolute_floors"] * self.subject.force_floor_n
            if rise >= threshold or force >= absolute:
                if self.above_since_s is None:
                    self.above_since_s = t_s
                    self.cross_deg = self.world.finger_deg
                elif t_s - self.above_since_s >= self.subject.dwell_s:
                    self._pending = (self.above_since_s, float(self.cross_deg))
                    self.crossings.append(float(self.cross_deg))
                    if self.perceived_s is None:
                        self.perceived_s = self.above_since_s
            else:
                self.above_since_s = None
                self.cross_deg = None
        if self._hold_s is not None and self.adapted_s is None and self.subject.adapts:
            self._track_reversals(t_s, force)

    def _armed(self, t_s: float) -> bool:
        """Forces felt while the subject is still speeding up are taken for the
        device's inertia (an internal model of the tool, learned in practice:
        Shadmehr and Mussa-Ivaldi 1994, "Adaptive representation of dynamics during
        learning of a motor task"); contact is looked for once the subject's own
        intended speed has peaked (half-way along the first approach; assumption).
        Re-approaches after backing off are short and armed throughout."""
        t0, a, b = self._seg
        if b < a or getattr(self, "_then", None) is not None:  # backing off: not looking
            return False
        if self.crossings:  # a short re-approach to a boundary already felt
            return True
        return t_s - t0 >= 0.5 * self._move_s(a, b)

    def _track_reversals(self, t_s: float, force: float) -> None:
        floor = self.subject.force_floor_n
        if self._direction >= 0 and force > self._extreme_n:
            self._extreme_n = force
        elif self._direction <= 0 and force < self._extreme_n:
            self._extreme_n = force
        if self._direction >= 0 and force < self._extreme_n - floor:
            self._direction, self._extreme_n = -1, force
            self._reversals.append(t_s)
        elif self._direction <= 0 and force > self._extreme_n + floor:
            self._direction, self._extreme_n = 1, force
            self._reversals.append(t_s)
        recent = [r for r in self._reversals if t_s - r <= ASSUMED["adapt_window_s"]]
        if len(recent) >= ASSUMED["adapt_reversals"]:
            self.adapted_s = t_s
            self._hold_deg = float(self.perceived_deg) - ASSUMED["adapt_backoff_deg"]
            self.report_s = t_s + self.settle_s

    # -- acting -------------------------------------------------------------------
    def _decide(self, t_s: float) -> None:
        """One reaction time after feeling contact: stop there, or cross again."""
        t_felt, at_deg = self._pending
        if t_s < t_felt + self.subject.reaction_s:
            return
        self._pending = None
        soft = self._force_n < ASSUMED["soft_floors"] * self.subject.force_floor_n
        extra = len(self.crossings) - 1
        if soft and self.subject.crosses_soft_boundaries and extra < ASSUMED["max_extra_crossings"]:
            here = self._path(t_s)[0]
            back = at_deg - ASSUMED["crossing_backoff_deg"]
            self._seg = (t_s, here, back)
            self._then = (back, self.target_deg)
            self._reset_detector()
            return
        self.perceived_deg = float(np.mean(self.crossings))
        extra_deg = ASSUMED["press_deg"] if self.subject.strategy == "press" else 0.0
        self._hold_deg = float(self.crossings[-1]) + extra_deg
        self._hold_s = t_s
        self._extreme_n, self._direction = self._force_n, 1  # contact: the force was rising
        # a single touch: rest, then report; after repeated crossings: report at once
        self.report_s = t_s + (self.settle_s if len(self.crossings) == 1 else 0.0)

    def _path(self, t_s: float) -> tuple[float, float]:
        t0, a, b = self._seg
        dur = self._move_s(a, b)
        tau = (t_s - t0) / dur if dur > 0 else 1.0
        if tau >= 1 and getattr(self, "_then", None) is not None:
            a2, b2 = self._then
            self._then = None
            self._seg = (t0 + dur, a2, b2)
            return self._path(t_s)
        if tau <= 0:
            return a, 0.0
        if tau >= 1:
            return b, 0.0
        d = b - a
        pos = a + d * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
        vel = d * (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / dur
        return pos, vel

    def intent_deg(self, t_s: float) -> tuple[float, float]:
        self._sense(t_s)
        if self._pending is not None:
            self._decide(t_s)
        if self._hold_deg is not None:
            return self._hold_deg, 0.0
        return self._path(t_s)


def _world_params(subject: SimSubject, drum: str, surface_deg: float):
    from simulation.params import FingerParams, WorldParams

    finger = dataclasses.replace(
        FingerParams(),
        hand_stiffness_n_per_m=subject.hand_stiffness_n_per_m,
        hand_damping_n_s_per_m=subject.hand_damping_n_s_per_m,
    )
    return WorldParams(
        finger=finger,
        drum=drum,
        fixed_drum_deg=surface_deg,
        initial_deg=EdgeFindingOperator.start_deg,
    )


#: The drum's slew limit in the study (m/s at the fingertip, about 1100 deg/s):
#: a geared DC motor of the era, and what keeps the servo from overshooting on
#: the large start-up swing.
DRUM_SLEW_M_PER_S = 1.5


def _felt_profile(t_s: np.ndarray, force_n: np.ndarray, window_s: float = 0.4) -> np.ndarray:
    """Force over ``window_s`` after the first touch, on a 1 ms grid from first contact."""
    idx = np.flatnonzero(force_n > 0.05)
    grid = np.arange(0.0, window_s, 1e-3)
    if not idx.size:
        return np.zeros_like(grid)
    t0 = t_s[idx[0]]
    return np.interp(t0 + grid, t_s, force_n, right=force_n[-1])


def trial_seconds(subject: SimSubject, surface_deg: float) -> float:
    """Long enough for the whole path, every strategy and the rest before the report."""
    return round(EdgeFindingOperator.worst_case_s(subject, surface_deg) + 0.2, 3)


def run_real_wall(subject: SimSubject, surface_deg: float, seconds: float | None = None) -> dict:
    """The subject against an immovable stop at the surface (the reference)."""
    from simulation.world import World

    op = EdgeFindingOperator(subject, surface_deg)
    params = _world_params(subject, "fixed", surface_deg)
    world = World(params, op.intent_m(params.finger.radius_m))
    op.world = world
    seconds = trial_seconds(subject, surface_deg) if seconds is None else seconds
    n = int(seconds * 1000)
    t = np.arange(1, n + 1) * 1e-3
    force = np.empty(n)
    for i, ti in enumerate(t):
        world.advance_to(float(ti))
        force[i] = world.contact_force_n()
    return {
        "profile": _felt_profile(t, force).tolist(),
        "perceived_deg": op.perceived_deg,
        "finite": bool(np.all(np.isfinite(force))),
    }


def run_trial(
    subject: SimSubject,
    controller: str,
    surface_deg: float,
    stiffness_n_per_m: float,
    damping_n_s_per_m: float,
    exchange_hz: float,
    *,
    proprio_noise_deg: float = 0.0,
    seconds: float | None = None,
    rate_hz: float = 1000.0,
) -> dict:
    """One subject, one surface, one controller: the three responses and the felt force.

    The reported edge is where contact was felt (the mean over crossings) plus the
    subject's position-sense bias and this trial's ``proprio_noise_deg``."""
    from lockstep import build_lockstep
    from protocol import StatusCode
    from simulation.device import SimulatedDevice
    from simulation.world import World
    from vr_pc.contact_model import Surface

    op = EdgeFindingOperator(subject, surface_deg)
    seconds = trial_seconds(subject, surface_deg) if seconds is None else seconds
    params = _world_params(subject, "servo", surface_deg)
    world = World(params, op.intent_m(params.finger.radius_m), slew_limit_m_per_s=DRUM_SLEW_M_PER_S)
    op.world = world
    rig = build_lockstep(
        controller,
        Surface(surface_deg, stiffness_n_per_m, damping_n_s_per_m),
        SimulatedDevice(world),
        exchange_hz=exchange_hz,
        rate_hz=rate_hz,
    )
    model = rig.model

    def probe(d: SimulatedDevice) -> dict[str, float]:
        return {"true_deg": d.world.finger_deg, "force_n": d.world.finger_force_n()}

    local = rig.controller.coding == "local"

    def peer(beta_byte: int, t_s: float) -> int | tuple[int, ...] | None:
        # the subject has reported: the trial ends (the display sends STOP)
        if op.report_s is not None and t_s > op.report_s + 0.05:
            return int(StatusCode.STOP)
        if not local:  # the source's study: betas answered, nothing announced
            return model.respond(beta_byte, t_s)
        # the local coding: the reply, then the surface class and its K and B when due
        if not 0 <= beta_byte <= 180:
            return None
        st = model.update(beta_byte, t_s)
        extra = () if st.announcement is None else (st.announcement, *st.impedance)
        return (st.reply_byte, *extra)

    res = rig.run(seconds, peer=peer, probe=probe)
    t = res.t_s
    true_deg = res.probes["true_deg"]
    force = res.probes["force_n"]
    perceived = op.perceived_deg is not None
    sense_error = subject.proprio_bias_deg + proprio_noise_deg
    if perceived:
        felt = float(op.perceived_deg)
        t_report = min(float(op.report_s), float(t[-1]))
    else:  # never felt it: reports the deepest point reached
        felt = float(np.max(true_deg))
        t_report = float(t[-1])
    reported = felt + sense_error
    upto_v = t <= t_report
    velocity = np.gradient(true_deg, t) if t.size > 1 else np.zeros_like(t)
    upto = t <= t_report
    sent = res.report_byte[upto]
    sent = sent[(sent >= 0) & (sent <= 180)]
    oscillation = float(np.ptp(sent[-10:])) if sent.size >= 2 else 0.0
    return {
        "perceived": perceived,
        "reported_deg": reported,
        "error_deg": abs(reported - surface_deg),
        "signed_error_deg": reported - surface_deg,
        "display_error_deg": abs(felt - surface_deg),
        "crossings": len(op.crossings),
        "adapted": op.adapted_s is not None,
        "peak_velocity_deg_s": float(np.max(np.abs(velocity[upto_v]))) if t.size > 1 else 0.0,
        "oscillation_deg": oscillation,
        "peak_penetration_deg": float(max(0.0, np.max(true_deg) - surface_deg)),
        "peak_force_n": float(np.max(force)),
        "profile": _felt_profile(t, force).tolist(),
        "finite": bool(np.all(np.isfinite(true_deg)) and np.all(np.isfinite(force))),
    }


# -- the study as sweep points ------------------------------------------------


def study_scenes(
    n_subjects: int = 12, seed: int = 4, controllers: Sequence[str] = ("decaff-a", "traditional")
) -> list[dict]:
    """Every trial of the study as a JSON-able scene (subject x surface x controller),
    plus one real-wall reference per subject and surface."""
    subjects = make_subjects(n_subjects, seed)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5A4F]))
    scenes = []
    noise_rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x1A95]))
    for subj in subjects:
        for run in range(8):
            surface = float(np.round(rng.uniform(40.0, 70.0), 2))
            lv = surface_levels(run)
            base = {
                "subject": dataclasses.asdict(subj),
                "run": run,
                "surface_deg": surface,
                "K": lv["K"],
                "B": lv["B"],
                "S": lv["S"],
            }
            scenes.append({**base, "controller": "real-wall"})
            for c in controllers:
                noise = round(proprioceptive_error_deg(noise_rng), 3)
                scenes.append({**base, "controller": c, "proprio_noise_deg": noise})
    return scenes


def trial_point(scene: dict) -> dict:
    """Sweep entry point: run one scene of :func:`study_scenes`."""
    subj = SimSubject(**scene["subject"])
    if scene["controller"] == "real-wall":
        return run_real_wall(subj, scene["surface_deg"])
    return run_trial(
        subj,
        scene["controller"],
        scene["surface_deg"],
        scene["K"],
        scene["B"],
        scene["S"],
        proprio_noise_deg=scene.get("proprio_noise_deg", 0.0),
    )


def wall_likeness(profile: Sequence[float], reference: Sequence[float]) -> float:
    """``rms(F - F_real) / rms(F_real)`` over the felt profiles (0 = identical)."""
    p, r = np.asarray(profile), np.asarray(reference)
    ref = float(np.sqrt(np.mean(r**2)))
    return float(np.sqrt(np.mean((p - r) ** 2)) / ref) if ref > 0 else math.inf


def forced_choice(d_decaff: float, d_trad: float, weber: float = 0.10) -> str:
    """ "decaff", "traditional" or "same" (see the module docstring)."""
    if abs(d_decaff - d_trad) < weber * max(d_decaff, d_trad):
        return "same"
    return "decaff" if d_decaff < d_trad else "traditional"


@dataclass
class StudyResult:
    """Per-trial results and the per-surface means in Yates order."""

    scenes: list[dict]
    results: list[dict]
    controllers: tuple[str, ...]

    def trials(self, controller: str) -> list[tuple[dict, dict]]:
        return [
            (s, r)
            for s, r in zip(self.scenes, self.results, strict=True)
            if s["controller"] == controller and r is not None
        ]

    def surface_means(self, controller: str, response: str) -> np.ndarray:
        """Mean over subjects of ``response`` per run, in Yates order (length 8)."""
        sums = np.zeros(8)
        counts = np.zeros(8)
        for s, r in self.trials(controller):
            sums[s["run"]] += r[response]
            counts[s["run"]] += 1
        return sums / np.maximum(counts, 1)

    def replicates(self, controller: str, response: str) -> np.ndarray:
        """``response`` per run (rows, Yates order) and subject (columns): shape (8, n)."""
        cols: dict[int, list[float]] = {}
        for s, r in self.trials(controller):
            cols.setdefault(s["run"], []).append(r[response])
        n = min(len(v) for v in cols.values()) if len(cols) == 8 else 0
        return np.array([cols[run][:n] for run in range(8)]) if n else np.zeros((8, 0))

    def significant_by_replicates(
        self, controller: str, response: str, confidence: float = 0.95
    ) -> tuple[str, ...]:
        """Effects whose magnitude exceeds the t half-width from the between-subject
        scatter (:func:`experiments.stats.replicate_standard_error`)."""
        from .stats import half_width, replicate_standard_error

        se, dof = replicate_standard_error(self.replicates(controller, response))
        hw = half_width(se, dof, confidence)
        return tuple(k for k, v in self.effects(controller, response).items() if abs(v) > hw)

    def overall_mean(self, controller: str, response: str) -> float:
        vals = [r[response] for _, r in self.trials(controller)]
        return float(np.mean(vals)) if vals else math.nan

    def effects(self, controller: str, response: str) -> dict[str, float]:
        return effects(self.surface_means(controller, response), ("K", "B", "S"))

    def combined_effects(self, response: str, controllers=("decaff-a", "traditional")):
        """The 2^4 design with the controller as the first factor C (C- = traditional)."""
        lo, hi = controllers[1], controllers[0]
        y = np.empty(16)
        y[0::2] = self.surface_means(lo, response)
        y[1::2] = self.surface_means(hi, response)
        return effects(y, ("C", "K", "B", "S"))

    def choices(self, decaff: str = "decaff-a") -> list[dict]:
        """Forced choice per subject and surface."""
        ref = {}
        by = {}
        for s, r in zip(self.scenes, self.results, strict=True):
            if r is None:
                continue
            key = (s["subject"]["index"], s["run"])
            if s["controller"] == "real-wall":
                ref[key] = r["profile"]
            else:
                by.setdefault(key, {})[s["controller"]] = (s, r)
        out = []
        for key, d in by.items():
            if key not in ref or decaff not in d or "traditional" not in d:
                continue
            s = d[decaff][0]
            dd = wall_likeness(d[decaff][1]["profile"], ref[key])
            dt = wall_likeness(d["traditional"][1]["profile"], ref[key])
            out.append(
                {
                    "subject": key[0],
                    "run": key[1],
                    "K": s["K"],
                    "B": s["B"],
                    "S": s["S"],
                    "d_decaff": dd,
                    "d_traditional": dt,
                    "choice": forced_choice(dd, dt),
                }
            )
        return out

    def choice_shares(self, decaff: str = "decaff-a") -> dict[str, dict[str, float]]:
        """Share of each answer by factor level (as the source's figure 4.1)."""
        ch = self.choices(decaff)
        groups = {
            "high K": [c for c in ch if c["K"] > 1000],
            "low K": [c for c in ch if c["K"] < 1000],
            "high B": [c for c in ch if c["B"] > 100],
            "low B": [c for c in ch if c["B"] < 100],
            "high S": [c for c in ch if c["S"] > 20],
            "low S": [c for c in ch if c["S"] < 20],
            "all": ch,
        }
        out = {}
        for name, cs in groups.items():
            n = max(len(cs), 1)
            out[name] = {
                a: sum(c["choice"] == a for c in cs) / n for a in ("decaff", "same", "traditional")
            } | {"n": len(cs)}
        return out


__all__ += ["StudyResult", "effect_names", "forced_choice", "wall_likeness"]
