"""How values and models read on the report's pages and legends: numbers with their errors, a reduced
model's name (``slice_10dp+dt_1/10`` reads "slice 10 d_p, dt = t_col/10") and its measured bias."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Any


def num(v: Any) -> float | None:
    """``v`` as a finite float, or None."""
    if isinstance(v, bool) or v is None:
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def fmt(v: Any, err: Any = None, digits: int = 3, scale: float = 1.0, unit: str = "") -> str:
    """``v ± err`` with ``digits`` significant figures (after ``scale``); ``–`` when absent."""
    x = num(v)
    if x is None:
        return "–" if v is None else str(v)
    x *= scale
    e = num(err)
    u = (unit if unit in ("°", "%") else f" {unit}") if unit else ""
    if e is None or e == 0:
        return f"{x:.{digits}g}{u}"
    e *= scale
    # as many decimals as the error's first significant figure needs (at most 6)
    dec = max(0, min(6, -int(math.floor(math.log10(abs(e)))) + 0)) if e > 0 else 0
    return f"{x:.{dec}f} ± {e:.{dec}f}{u}" if dec else f"{x:.{digits}g} ± {e:.2g}{u}"


_TOKEN_RULES: list[tuple[str, Callable[[re.Match], str]]] = [
    (r"slice_([\d.]+)dp", lambda m: f"slice {m[1]} d_p"),
    (r"dt_(\d+)/(\d+)", lambda m: f"dt = t_col/{m[2]}" if m[1] == "1" else f"dt = t_col·{m[1]}/{m[2]}"),
    (r"dt_([\d.]+)", lambda m: f"dt = t_col·{m[1]}"),
    (r"kn_x(.+)", lambda m: f"k_n ×{m[1]}"),
    (r"mesh_(\d+)", lambda m: f"mesh, {m[1]} facets"),
    (r"skin_([\d.]+)dp", lambda m: f"skin {m[1]} d_p"),
    (r"dump_([\d.]+)s", lambda m: f"dump every {m[1]} s"),
    (r"window_([\d.]+)rev", lambda m: f"{m[1]} rev"),
    (r"engine_(\w+)", lambda m: f"{m[1]} engine"),
    (r"integrator_(\w+)", lambda m: f"{m[1]} integrator"),
    (r"np_(\d+)", lambda m: f"{m[1]} ranks"),
]


def model_label(name: str | None) -> str:
    """A reduced model's name as a legend reads it; ``""`` for the scene as written.

    Examples
    --------
    >>> model_label("slice_10dp+dt_1/10")
    'slice 10 d_p, dt = t_col/10'
    >>> model_label("as written")
    ''
    """
    if not name or name == "as written":
        return ""
    parts = []
    for tok in name.split("+"):
        seed = re.search(r"_seed(\d+)$", tok)
        core = tok[: seed.start()] if seed else tok
        for pattern, fmt in _TOKEN_RULES:
            m = re.fullmatch(pattern, core)
            if m:
                parts.append(fmt(m))
                break
        else:
            parts.append(core.replace("_", " "))
        if seed:
            parts.append(f"seed {seed[1]}")
    return ", ".join(parts)


def bias_text(bias: Any) -> str:
    """A model's measured bias (dict, number or text) in one line; ``""`` when not given."""
    if bias is None or bias == {} or bias == "":
        return ""
    if isinstance(bias, dict):
        return "; ".join(
            f"{k}: {fmt(v) if num(v) is not None else bias_text(v)}" for k, v in bias.items() if bias_text(v)
        )
    if num(bias) is not None:
        return fmt(bias)
    return str(bias)


_QUANTITY_LABEL = {
    "summary.angle_of_repose_deg": "θ",
    "summary.wall.velocity_ratio": "v_wall/ωR",
    "summary.wall.slip": "slip",
    "summary.wall.spin_over_omega": "wall spin/Ω",
    "summary.fill_level": "fill",
    "tvp_rms_rel": "TVP RMS/ωR",
    "profile.wall_layer_spin_over_omega": "wall-layer spin/Ω",
    "profile.wall_layer_velocity_ratio": "wall-layer TVP/ωR",
    "profile.wall_layer_slip": "wall-layer slip",
}


def model_bias_text(model: dict) -> str:
    """A reduced model's measured bias per quantity it was judged on (``bias (bound …)``), from its evidence."""
    seen: dict[str, str] = {}
    for ev in (model.get("adequacy") or {}).values():
        q = ev.get("quantity")
        if q in seen or num(ev.get("bias")) is None:
            continue
        label = _QUANTITY_LABEL.get(q, str(q).rsplit(".", 1)[-1])
        seen[q] = f"{label} {ev['bias']:+.2g} (bound {fmt(ev.get('bound'), digits=2)})"
    return "; ".join(seen.values())
