"""The source's published chapter-4 statistics, transcribed (targets, not inputs to the code).

Source: the dissertation's §4.3.5 "Statistical Analysis of Accuracy
Experiments" and §4.3.6 "Statistical Analysis of Amplitude Experiments"
(printed pages ~103–111), plus the overall means of §4.3.2–4.3.3. The project
never reads the source at run or test time: these constants are the copy.

Transcription notes (OCR slips corrected here, everything else as printed):

* "E(i) +1 - 2.41", "+ 7 - 1.29", "E(i) + 1.29" and the like are the OCR of
  "E(i) ± …".
* "1.8S degrees" (DECAFF mean amplitude) is 1.85, as §4.3.6 uses
  (δ = 8.34 − 1.85).
* "4 J.6" and "4*3.5*" are the section numbers 4.3.6 and 4.3.5.
* The 99 % list of the combined amplitude analysis prints "E(C) = +6.49"; the
  effect is −6.49 (printed so in its table and in the 95 % list). Kept −6.49.
* DECAFF accuracy "E(K) = -1.1" is printed with one decimal; kept as −1.10.

Printed statements kept as printed although they are inconsistent (see
``experiments/STATS-NOTES.md``): the traditional-amplitude s.e. 0.279 (±0.89),
the combined-accuracy s.e. 0.708 with ±1.80, the combined-amplitude ±1.29, the
power 0.726 (β = 0.274), "y_m … for the traditional control method is 7.51"
(7.26 everywhere else), and eq. 4.9's denominator ``n1 − n2 − 2``.

Each :class:`PublishedAnalysis` also carries ``inferred_pooled``: the source
does not say which effects it pooled into each standard error; this is the
set that reproduces its printed figures (found by trying every subset; for the
traditional-amplitude table no subset does, and the default pool is given).
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = [
    "ACCURACY_COMBINED",
    "ACCURACY_DECAFF",
    "ACCURACY_TRADITIONAL",
    "ALL_ANALYSES",
    "AMPLITUDE_COMBINED_SIGNIFICANT",
    "AMPLITUDE_COMBINED",
    "AMPLITUDE_DECAFF",
    "AMPLITUDE_TRADITIONAL",
    "MEANS",
    "POWER_ACCURACY",
    "POWER_AMPLITUDE",
    "PREDICTIVE_MODEL_TRADITIONAL_ACCURACY",
    "PublishedAnalysis",
    "PublishedPower",
]

#: Overall means across all subjects and surfaces (degrees), §4.3.2–4.3.3.
MEANS: dict[str, float] = {
    "accuracy_traditional": 7.26,
    "accuracy_decaff": 4.51,
    "amplitude_traditional": 8.34,
    "amplitude_decaff": 1.85,
}


@dataclass(frozen=True)
class PublishedAnalysis:
    """One published effect table with the standard error and intervals printed under it.

    ``half_widths`` maps a confidence (fraction) to the printed ``±`` value;
    ``significant`` lists the effects the source's text or list declares
    significant at 95 % (``significant_text`` when its prose differs).
    """

    name: str
    section: str
    factors: tuple[str, ...]
    effects: dict[str, float]
    standard_error: float
    half_widths: dict[float, float]
    significant: tuple[str, ...]
    inferred_pooled: tuple[str, ...]
    mean: float | None = None
    significant_text: tuple[str, ...] | None = None
    notes: tuple[str, ...] = field(default=())


ACCURACY_TRADITIONAL = PublishedAnalysis(
    name="accuracy, traditional control (2^3)",
    section="§4.3.5, effects list before eq. 4.4",
    factors=("K", "B", "S"),
    effects={
        "K": -3.125,
        "B": -1.02,
        "KB": -0.271,
        "S": -0.979,
        "KS": -0.396,
        "BS": +1.98,
        "KBS": +0.0208,
    },
    standard_error=0.277,
    half_widths={0.95: 0.882},
    significant=("K", "B", "S", "BS"),
    inferred_pooled=("KB", "KS", "KBS"),
    mean=7.26,
)

#: Eq. 4.4, the coded predictive model built from the significant effects.
PREDICTIVE_MODEL_TRADITIONAL_ACCURACY: dict[str, float] = {
    "mean": 7.26,
    "K": -1.56,
    "B": -0.51,
    "S": -0.49,
    "BS": +0.99,
}

ACCURACY_DECAFF = PublishedAnalysis(
    name="accuracy, DECAFF (2^3)",
    section="§4.3.5, effects list after eq. 4.5",
    factors=("K", "B", "S"),
    effects={
        "K": -1.10,
        "B": +1.06,
        "KB": -1.23,
        "S": -1.77,
        "KS": -0.56,
        "BS": -0.81,
        "KBS": +0.73,
    },
    standard_error=0.868,
    half_widths={0.95: 2.41},
    significant=(),
    inferred_pooled=("KB", "KS", "BS", "KBS"),
    mean=4.51,
)

ACCURACY_COMBINED = PublishedAnalysis(
    name="accuracy, both controllers (2^4, C = control method)",
    section="§4.3.5, combined four-variable analysis",
    factors=("C", "K", "B", "S"),
    effects={
        "C": -2.75,
        "K": -1.60,
        "CK": +0.58,
        "B": +0.21,
        "CB": -0.48,
        "KB": -0.75,
        "CKB": -0.35,
        "S": -1.38,
        "CS": -0.40,
        "KS": +1.04,
        "CKS": +1.40,
        "BS": +1.10,
        "CBS": +0.08,
        "KBS": +0.48,
        "CKBS": +0.38,
    },
    standard_error=0.708,
    half_widths={0.95: 1.80},
    significant=("C",),
    inferred_pooled=("CKB", "CKS", "CBS", "KBS", "CKBS"),
    notes=("E(C) < 0: C high is DECAFF (4.51 - 7.26 = -2.75).",),
)

AMPLITUDE_TRADITIONAL = PublishedAnalysis(
    name="oscillation amplitude, traditional control (2^3)",
    section="§4.3.6, first effects list",
    factors=("K", "B", "S"),
    effects={
        "K": +1.52,
        "B": +5.85,
        "KB": -4.40,
        "S": +0.66,
        "KS": +0.19,
        "BS": +1.90,
        "KBS": +0.73,
    },
    standard_error=0.279,
    half_widths={0.95: 0.89},
    significant=("K", "B", "KB", "BS"),
    # No subset of these effects has an RMS of 0.279; this is the default pool.
    inferred_pooled=("KB", "KS", "BS", "KBS"),
    mean=8.34,
)

AMPLITUDE_DECAFF = PublishedAnalysis(
    name="oscillation amplitude, DECAFF (2^3)",
    section="§4.3.6, second effects list",
    factors=("K", "B", "S"),
    effects={
        "K": +0.79,
        "B": +0.33,
        "KB": -0.46,
        "S": +0.75,
        "KS": -0.71,
        "BS": +0.12,
        "KBS": -0.083,
    },
    standard_error=0.429,
    half_widths={0.95: 1.19},
    significant=(),
    inferred_pooled=("KB", "KS", "BS", "KBS"),
    mean=1.85,
)

AMPLITUDE_COMBINED = PublishedAnalysis(
    name="oscillation amplitude, both controllers (2^4, C = control method)",
    section="§4.3.6, combined four-variable analysis",
    factors=("C", "K", "B", "S"),
    effects={
        "C": -6.49,
        "K": +0.26,
        "CK": +1.01,
        "B": +3.09,
        "CB": +0.094,
        "KB": -2.43,
        "CKB": -0.32,
        "S": +0.70,
        "CS": +0.052,
        "KS": -2.76,
        "CKS": +0.89,
        "BS": -1.26,
        "CBS": +0.26,
        "KBS": +0.32,
        "CKBS": -0.41,
    },
    standard_error=0.497,
    half_widths={0.95: 1.29, 0.99: 2.00, 0.999: 3.41},
    # The list printed under the text: C, B, KB, KS at 95 % and 99 %, C alone at 99.9 %.
    significant=("C", "B", "KB", "KS"),
    significant_text=("C", "K", "S", "CKS"),
    inferred_pooled=("CKB", "CKS", "CBS", "KBS", "CKBS"),
    notes=(
        "The prose names control method, stiffness, communication rate and CKS as "
        "significant; the list printed below it (and the magnitudes) give C, B, KB, KS.",
    ),
)

ALL_ANALYSES: tuple[PublishedAnalysis, ...] = (
    ACCURACY_TRADITIONAL,
    ACCURACY_DECAFF,
    ACCURACY_COMBINED,
    AMPLITUDE_TRADITIONAL,
    AMPLITUDE_DECAFF,
    AMPLITUDE_COMBINED,
)

#: Published significance by confidence for the combined amplitude table.
AMPLITUDE_COMBINED_SIGNIFICANT: dict[float, tuple[str, ...]] = {
    0.95: ("C", "B", "KB", "KS"),
    0.99: ("C", "B", "KB", "KS"),
    0.999: ("C",),
}


@dataclass(frozen=True)
class PublishedPower:
    """Inputs and printed result of one power calculation (eq. 4.8 at α = 0.05, z = 1.96)."""

    name: str
    section: str
    delta: float
    sigma: float
    n: int
    beta: float
    power: float


POWER_ACCURACY = PublishedPower(
    name="accuracy",
    section="§4.3.5, eqs. 4.6–4.10",
    delta=7.26 - 4.51,  # 2.75 degrees
    sigma=3.724,  # pooled sample standard deviation s_p
    n=12,
    beta=0.274,
    power=0.726,
)

POWER_AMPLITUDE = PublishedPower(
    name="oscillation amplitude",
    section="§4.3.6, last paragraph",
    delta=8.34 - 1.85,  # 6.49 degrees
    sigma=3.65,
    n=12,
    beta=0.0000,  # printed "≈ 0.0000"
    power=1.000,  # printed "≈ 1.000"
)
