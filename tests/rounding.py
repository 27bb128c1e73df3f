"""The rounding floor under every energy and residual bound in the suite.

Why this floor: an exact integrator balances each of its ``n`` pieces from
float terms of size up to ``M`` (a force times a coordinate, or a stored
energy), so rounding alone leaves up to about ``n * eps * M`` in the sum, and
how much of that a run shows depends on the processor's BLAS kernels; a bound
below it tests the machine, not the integrator.

Every such assertion is ``|value| <= relative * scale + rounding_floor(n, M)``
(:func:`energy_bound`). The bound keeps its teeth: :func:`perturbed_steps`
multiplies every step matrix the exact stepper computes by ``1 + 1e-9``, and
``tests/test_energy_bounds_have_teeth.py`` shows each bound failing by orders
of magnitude under it.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator

import numpy as np

__all__ = [
    "EPS",
    "FINGER_TERM_J",
    "ULPS_PER_PIECE",
    "arm_energy_bound",
    "energy_bound",
    "joint_energy_bound",
    "perturbed_steps",
    "rounding_floor",
]

#: machine epsilon of a double (2.2e-16).
EPS = float(np.finfo(float).eps)
#: rounding units one piece's balance may lose, relative to its largest term:
#: four terms (two quadratic forms, a work product, a dissipation integral),
#: each off by up to a unit of its size (measured: 0.68 of a unit a piece on
#: the 80 N brake slip, the worst case in the suite, on this machine's kernels).
ULPS_PER_PIECE = 4.0


#: the largest term a finger world's piece balances (J): the largest force the
#: device exerts (F_max, 10 N) times the largest fingertip coordinate (180 deg
#: on the 0.08 m lever).
FINGER_TERM_J = 10.0 * 0.08 * 3.141592653589793


def rounding_floor(n_pieces: int, magnitude: float) -> float:
    """What rounding alone can leave in a balance of ``n_pieces`` pieces whose
    terms are up to ``magnitude`` (J for energies; the quantity's own unit for
    a residual): ``ULPS_PER_PIECE * n_pieces * eps * magnitude``."""
    if n_pieces < 0 or not np.isfinite(magnitude):
        raise ValueError(f"need n_pieces >= 0 and a finite magnitude, got {n_pieces}, {magnitude}")
    return ULPS_PER_PIECE * max(n_pieces, 1) * EPS * abs(magnitude)


def energy_bound(relative: float, scale: float, n_pieces: int, magnitude: float) -> float:
    """The bound an energy (or residual) may reach: ``relative * scale`` (the
    claim, e.g. 1e-12 of the work exchanged) plus the rounding floor of
    ``n_pieces`` pieces with terms up to ``magnitude``."""
    return relative * abs(scale) + rounding_floor(n_pieces, magnitude)


@contextlib.contextmanager
def perturbed_steps(relative: float = 1e-9) -> Iterator[None]:
    """Within the block, every step matrix the exact stepper computes
    (``simulation.linear.discretise``: the state transition ``Phi`` and the
    input matrix ``Gamma``) is scaled by ``1 + relative``: a wrong integrator
    whose error is far below any figure a run reports, to show that an energy
    bound still catches it. Build the system inside the block (modes cache
    their matrices)."""
    linear = sys.modules.get("simulation.linear")
    if linear is None:
        import simulation.linear as linear
    exact = linear.discretise

    def wrong(a, b, h_s):
        phi, gamma = exact(a, b, h_s)
        return phi * (1.0 + relative), gamma * (1.0 + relative)

    linear.discretise = wrong
    try:
        yield
    finally:
        linear.discretise = exact


def joint_energy_bound(joint, relative: float) -> float:
    """:func:`energy_bound` for an exact mechanism (a ``BilateralJoint`` or a
    ``ThreePrismatic``): ``relative`` of its work exchanged, plus the floor
    of its pieces at the largest term it balanced (``balance_magnitude_j``)."""
    return energy_bound(relative, joint.work_exchanged, joint.n_pieces, joint.balance_magnitude_j)


def arm_energy_bound(arm, relative: float, scale: float) -> float:
    """:func:`energy_bound` for the RRR arm (``RRRArmDynamics``, DOP853): its
    work integrals are summed over every right-hand side evaluation, each a
    piece, with terms up to the largest of its energies and works."""
    magnitude = max(
        abs(arm.arm_energy()), abs(arm._e0), abs(arm.work_hand), abs(arm.work_motor), arm.dissipated
    )
    return energy_bound(relative, scale, arm.n_rhs, magnitude)
