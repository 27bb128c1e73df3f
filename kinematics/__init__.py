"""Multi-DOF kinematics for DECAFF beyond one finger joint: the RRR
(Phantom-like) arm and the pre-contact solve three ways (see docs/multidof.md)."""

from .precontact import (
    DampedLeastSquaresSolver,
    ExactSolver,
    PrecontactSolution,
    PrecontactSolver,
    SmallAngleSolver,
    Status,
    displacement_from,
)
from .rrr import RRRArm, beta2_from_measured, forward, geometric_ik, jacobian, wrap_rad

__all__ = [
    "DampedLeastSquaresSolver",
    "ExactSolver",
    "PrecontactSolution",
    "PrecontactSolver",
    "RRRArm",
    "SmallAngleSolver",
    "Status",
    "beta2_from_measured",
    "displacement_from",
    "forward",
    "geometric_ik",
    "jacobian",
    "wrap_rad",
]
