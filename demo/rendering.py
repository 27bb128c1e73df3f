"""What the demo's run rendered its surface as, and where a soft surface should rest.

Rules of this module: pure (the run's arguments and the programs' STATS in, a
summary's keys out). ``rendering`` names who rendered the surface (the
device's ``local`` loop, the ``display``'s force code each exchange, or the
drum's ``stop``), the requested and rendered K and B and why they differ;
for the display's law it also states the exact discrete model's verdict at
the exchange (:func:`shared.render_guard.worst_radius`), so a limit cycle is
never reported as a rest without saying so. ``rest_equilibrium_deg`` is the
series-spring rest (:func:`shared.render_guard.rest_equilibrium_deg`) of the
rendered K under the operator's press past the surface.
"""

from __future__ import annotations

import math

from shared.render_guard import RHO_MARGIN, rest_equilibrium_deg, worst_radius

__all__ = ["RENDERINGS", "operator_press_deg", "rendering_summary", "uses_local_rendering"]

#: The demo's ``--rendering`` choices.
RENDERINGS = ("local", "display")
#: The rigid threshold of the wire (vr_pc.contact_model.surface_is_rigid): K r radians(1)
#: at 99.5 % of F_max.
_RIGID_K_N_PER_M = 0.995 * 10.0 / (0.08 * math.radians(1.0))


def uses_local_rendering(rendering: str, controller: str, fingers: int, mechanism) -> bool:
    """The local rendering applies to DECAFF-A with one finger (not a hand or a mechanism)."""
    return rendering == "local" and controller == "decaff-a" and fingers == 1 and not mechanism


def operator_press_deg(operator: str, params: dict[str, float], surface_deg: float) -> float:
    """How far past the surface the operator's intent presses, deg (what the rest is for)."""
    if operator in ("hold", "press_and_hold"):
        return float(params.get("depth_deg", 10.0))
    if operator in ("tap", "tapping"):
        return float(params.get("press_deg", surface_deg + 15.0)) - surface_deg
    return math.nan


def rendering_summary(
    *,
    local: bool,
    stiffness_n_per_m: float,
    damping_n_s_per_m: float,
    exchange_hz: float,
    vr_stats: dict,
    haptic_stats: dict,
    press_deg: float,
) -> dict:
    """The summary's ``rendering`` and ``rest_equilibrium_deg`` (module docstring)."""
    k, b = float(stiffness_n_per_m), float(damping_n_s_per_m)
    if local:
        r = dict(haptic_stats.get("rendering") or vr_stats.get("rendering") or {})
        if not r:
            r = {"rendered_as": "unknown", "reason": "neither program reported a rendering"}
        vr_reason = (vr_stats.get("rendering") or {}).get("reason", "")
        if vr_reason and not r.get("reason"):  # vr-pc's guard chose what it announced
            r["reason"] = f"vr-pc: {vr_reason}"
        # what the wire carried (the announcement's grid, within 1.2 %) and what was asked
        r["announced_k_n_per_m"] = r.pop("requested_k_n_per_m", math.nan)
        r["announced_b_n_s_per_m"] = r.pop("requested_b_n_s_per_m", math.nan)
        r["requested_k_n_per_m"], r["requested_b_n_s_per_m"] = k, b
        r["by"] = "haptic-pc" if haptic_stats.get("rendering") else "vr-pc"
    else:
        period = round(1000.0 / exchange_hz) / 1000.0
        rigid = k >= _RIGID_K_N_PER_M
        rho = 0.0 if rigid else worst_radius(k, b, period)
        stable = rho < 1.0 - RHO_MARGIN
        r = {
            "rendered_as": "stop" if rigid else "display",
            "requested_k_n_per_m": k,
            "requested_b_n_s_per_m": b,
            "k_n_per_m": k,
            "b_n_s_per_m": b,
            "rho": rho,
            "reason": ""
            if stable
            else (
                f"the display's law at {1.0 / period:.4g} Hz limit-cycles on this surface "
                f"(model rho {rho:.3f}): rendered as asked, not replaced (the source's "
                "coding); ./run demo --rendering local renders it at the device's loop"
            ),
        }
    k_rendered = r.get("k_n_per_m", k)
    stop = r.get("rendered_as") == "stop"
    if not math.isfinite(press_deg):
        eq = math.nan  # an operator with no press to rest under
    else:
        eq = 0.0 if stop else rest_equilibrium_deg(k_rendered, press_deg)
    return {"rendering": r, "rest_equilibrium_deg": eq}
