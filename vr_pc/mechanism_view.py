"""Render one frame of the mechanism view to a PNG: ``python -m vr_pc.mechanism_view``.

A mechanism (prismatic, revolute, 3p or rrr) in its default scene (a rigid
wall and a box), at a pose given at the edge in mm (positions) or degrees
(angles), with DECAFF-B's bounding cube or sphere (or none), drawn headless
(EGL, no X server) or on ``$DISPLAY``, saved to ``--screenshot``. What the
frame shows is :mod:`vr_pc.mechanism_scene`; the chains and default scenes
are :mod:`vr_pc.mechanism_pose`.

Rules of this module: the command line and the glue. pyglet is imported only
when a frame is drawn (by :mod:`vr_pc.view`).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import textwrap
from collections.abc import Sequence

from shared import app
from shared.ranges import OneLineParser, Range

from . import mechanism_pose as mp
from . import mechanism_scene as ms

__all__ = ["build_parser", "frame_for", "main", "render_png"]

#: ``--zone-size``: the cube's half-side (dx = dy = dz) or the sphere's radius.
ZONE_SIZE_RANGE = Range(0, 500, "mm")
#: ``--codes``: one byte per joint.
CODE_RANGE = Range(0, 255, whole=True)
PROG = "python -m vr_pc.mechanism_view"


def frame_for(
    mechanism: str,
    pose: Sequence[float] | None = None,
    zone: str = "cube",
    zone_size_m: float = 0.01,
    codes: Sequence[int | None] = (),
) -> ms.MechanismFrame:
    """The frame of ``mechanism`` in its default scene at ``pose`` (SI; None: the default
    pose), with the ``zone`` (``cube``: half-sides ``zone_size_m`` on every axis;
    ``sphere``: radius ``zone_size_m``; ``none``) and the ``codes`` sent per joint."""
    spec = mp.default_spec(mechanism)
    q = tuple(spec.default_pose if pose is None else pose)
    chain = mp.chain_m(mechanism, q)
    if zone == "cube":
        z: ms.Zone | None = ms.CubeZone((zone_size_m,) * 3)
    elif zone == "sphere":
        z = ms.SphereZone(zone_size_m)
    elif zone == "none":
        z = None
    else:
        raise ValueError(f"zone must be cube, sphere or none, got {zone!r}")
    return ms.MechanismFrame(
        mechanism, spec.surfaces, chain, mp.readings(mechanism, q),
        mp.precontact_m(spec.surfaces, chain[-1]), spec.view_lo_m, spec.view_hi_m,
        zone=z, codes=tuple(codes),
    )  # fmt: skip


def render_png(frame: ms.MechanismFrame, path: str, *, headless: bool = True) -> str:
    """Draw ``frame`` once and save it to ``path`` (PNG); returns the path written.
    Raises :class:`vr_pc.view.DisplayUnavailable` without a GL display."""
    from .view import Window

    layout = ms.ViewLayout()
    win = Window(layout.width, layout.height, headless=headless, caption="DECAFF mechanism")
    try:
        win.draw(ms.build_mechanism_frame(frame, layout))
        written = win.save_png(path)
        win.flip()
    finally:
        win.close()
    return written


def _split(text: str) -> list[str]:
    return [part.strip() for part in text.split(",")]


def build_parser() -> argparse.ArgumentParser:
    per_mechanism = []
    for name in mp.MECHANISMS:
        spec = mp.default_spec(name)
        ranges = zip(spec.joint_names, spec.edge_ranges, strict=True)
        per_mechanism.append(f"{name}: " + ", ".join(f"{j} {r.describe()}" for j, r in ranges))
    joints = textwrap.fill("joints per mechanism: " + "; ".join(per_mechanism) + ".", 79)
    codes = textwrap.fill(
        "exit codes: 0 the PNG was written; 2 a bad flag or value (a pose out of its range, "
        "nan, inf, the wrong count; a --screenshot that cannot be written); 5 no GL display "
        "(--gl display without $DISPLAY, or no EGL); 1 an internal error.",
        79,
    )
    p = OneLineParser(
        prog=PROG,
        description=textwrap.fill(
            "Render one frame of the mechanism view (top x-y and side x-z "
            "projections, the surfaces, the pre-contact vector, DECAFF-B's zone and the HUD) "
            "of a mechanism in its default scene (a rigid wall and a box) to a PNG.",
            79,
        ),
        epilog=f"{joints}\n\n{codes}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--mechanism", choices=mp.MECHANISMS, default="rrr", help="which mechanism (default rrr)"
    )
    p.add_argument(
        "--pose", metavar="V[,V...]",
        help="the joint values, comma separated, one per joint: mm for positions, deg for "
        "angles (default: the mechanism's default pose, a little before the wall)",
    )  # fmt: skip
    p.add_argument(
        "--zone", choices=("cube", "sphere", "none"), default="cube",
        help="DECAFF-B's zone about the tip: the bounding cube (2dx, 2dy, 2dz), the bounding "
        "sphere, or none (default cube)",
    )  # fmt: skip
    p.add_argument(
        "--zone-size", type=ZONE_SIZE_RANGE.arg_type(), default=10.0, metavar="MM",
        help=f"the cube's half-side dx = dy = dz, or the sphere's radius (default 10; "
        f"{ZONE_SIZE_RANGE.describe()})",
    )  # fmt: skip
    p.add_argument(
        "--codes", metavar="N[,N...]",
        help="the code sent per joint, shown in the HUD: one per joint, each "
        f"{CODE_RANGE.describe()} or - for none (default: none sent)",
    )  # fmt: skip
    p.add_argument("--screenshot", metavar="PNG", required=True, help="where to save the frame")
    p.add_argument(
        "--gl", choices=("headless", "display"), default="headless",
        help="headless: EGL without an X server (default); display: the X server in $DISPLAY "
        "(a desktop or xvfb-run)",
    )  # fmt: skip
    g = p.add_argument_group("program")
    g.add_argument("--version", action="version", version=f"{PROG} {app.package_version()}")
    level = g.add_mutually_exclusive_group()
    level.add_argument("-v", "--verbose", action="store_true", help="debug messages too")
    level.add_argument("-q", "--quiet", action="store_true", help="warnings and errors only")
    return p


def _codes(text: str | None, n: int) -> tuple[int | None, ...]:
    if text is None:
        return ()
    parts = _split(text)
    if len(parts) != n:
        raise ValueError(f"--codes: one per joint ({n}), got {len(parts)}")
    return tuple(None if c == "-" else int(CODE_RANGE.check("--codes", c)) for c in parts)


def _display_problem(gl: str, exc: BaseException) -> str:
    why = exc.__cause__ or exc
    if gl == "headless":
        return (
            f"cannot open a headless EGL display ({why}): install libegl1 and libgl1, or "
            "use --gl display under xvfb-run -a"
        )
    return (
        f"cannot open the display {os.environ.get('DISPLAY', '')!r} ({why}): use --gl "
        "headless (EGL, no X server) or run under xvfb-run -a"
    )


def _body(args: argparse.Namespace, log: logging.Logger, _signals: app.StopSignals) -> int:
    from .view import DisplayUnavailable

    spec = mp.default_spec(args.mechanism)
    try:
        pose = (
            None if args.pose is None else mp.joints_from_display(args.mechanism, _split(args.pose))
        )
        codes = _codes(args.codes, len(spec.joint_names))
        frame = frame_for(args.mechanism, pose, args.zone, args.zone_size * 1e-3, codes)
    except ValueError as exc:
        log.error("%s", exc)
        return app.ExitCode.CONFIG
    try:
        written = render_png(frame, args.screenshot, headless=args.gl == "headless")
    except DisplayUnavailable as exc:
        log.error("%s", _display_problem(args.gl, exc))
        return app.ExitCode.DEVICE
    except OSError as exc:
        log.error("--screenshot %s: cannot be written: %s", args.screenshot, exc.strerror or exc)
        return app.ExitCode.CONFIG
    tip = ", ".join(f"{c * 1e3:.1f}" for c in frame.tip_m)
    log.info(
        "%s at tip (%s) mm, zone %s: hit=%s", args.mechanism, tip, args.zone, ms.zone_hit(frame)
    )
    print(written, flush=True)
    return app.ExitCode.OK


def main(argv: Sequence[str] | None = None) -> int:
    return app.run_program(build_parser(), argv, "vr_pc", _body)


if __name__ == "__main__":
    sys.exit(main())
