"""The demo's checks of what it is given: the programs' own ranges, before anything starts.

Rules of this module: no I/O, no process, no folder. ``./run demo`` passes its
flags on to haptic-pc, vr-pc and the board emulator; a value one of them would
refuse must be refused here first, in one line with exit 2, before a run
folder exists or a process starts (otherwise it ends as "vr-pc did not start",
exit 1, and leaves an empty run folder). So the ranges are the programs' own
(:data:`haptic_pc.cli.FLAG_RANGES`, :data:`vr_pc.cli.FLAG_RANGES`, the
operator scripts' :func:`simulation.operator.check_params`, vr-pc's
:func:`vr_pc.grasp.parse_object`), never a copy.
"""

from __future__ import annotations

import argparse

from haptic_pc.cli import FLAG_RANGES as HAPTIC_RANGES
from haptic_pc.simulated import OPERATOR_ALIASES
from shared.app import SECONDS_RANGE
from shared.ranges import Range
from simulation.operator import SCRIPTS, check_params
from vr_pc.cli import FLAG_RANGES as VR_RANGES
from vr_pc.grasp import parse_object

__all__ = ["DEMO_RANGES", "check_demo_args", "range_type"]

#: Each numeric demo flag -> the range of the program flag it becomes.
DEMO_RANGES: dict[str, Range] = {
    "--seconds": SECONDS_RANGE,
    "--surface": VR_RANGES["--surface"],
    "--stiffness": VR_RANGES["--stiffness"],
    "--damping": VR_RANGES["--damping"],
    "--exchange-hz": HAPTIC_RANGES["--exchange-hz"],
    "--fingers": HAPTIC_RANGES["--fingers"],
    "--finger-stagger": HAPTIC_RANGES["--finger-stagger"],
    "--board-baud": HAPTIC_RANGES["--board-baud"],
}


def range_type(flag: str):
    """The argparse ``type=`` of a numeric demo flag (one line naming the flag)."""
    return DEMO_RANGES[flag].arg_type()


def _key_value(text: str) -> tuple[str, str]:
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise ValueError(f"--operator-param {text!r}: expected KEY=VALUE")
    return key.strip(), value.strip()


def check_demo_args(args: argparse.Namespace) -> str:
    """The one line saying what is wrong with the demo's other values ("" when nothing):
    the operator and its parameters, the grasped object."""
    full = OPERATOR_ALIASES.get(args.operator, args.operator)
    if full not in SCRIPTS:
        known = sorted(set(OPERATOR_ALIASES) | set(SCRIPTS))
        return f"--operator {args.operator!r}: unknown; known: {', '.join(known)}"
    try:
        params = dict(_key_value(t) for t in args.operator_param)
        check_params(full, params, where="--operator-param ")
        if args.object is not None:
            parse_object(args.object)
    except ValueError as exc:
        return str(exc)
    return ""
