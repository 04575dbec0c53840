"""The files of an actuator calibration (:mod:`.actuator`): ``material.toml`` for ``--material
FILE`` and the picture of the measured against the simulated curves."""

from __future__ import annotations

import numpy as np

from moldgen.calibrate.actuator import ActuatorFit


def material_toml(fit: ActuatorFit) -> str:
    """``material.toml`` in the format :func:`moldgen.simulate.material.load_material` reads
    (``--material FILE``), the fit in its [fit] table (not read back)."""
    from moldgen.simulate.material_file import to_toml

    sc = fit.constant("scale")
    mu = fit.constant("mu0_kpa")
    extra = {"written_by": "moldgen calibrate actuator",
             "base_material": fit.base_material.name, "scale": sc.value,
             "scale_95_low": sc.low, "scale_95_high": sc.high, "mu0_kpa": mu.value,
             "mu0_kpa_95_low": mu.low, "mu0_kpa_95_high": mu.high, "design": fit.spec.name,
             "data": fit.data.source, "points": int(fit.points), "mesh_mm": fit.mesh_mm}
    for c in fit.constants:
        if c.name == "sheet":
            extra["sheet_stiffness_n_per_mm"] = c.value
            extra["sheet_stiffness_fitted"] = "yes" if c.fitted else "no"
    return to_toml(fit.material, extra)


def svg(fit: ActuatorFit) -> str:
    """Measured (dots) against simulated (line) curves, one panel per observed column."""
    data = fit.data
    xkey = "input_volume_ml" if data.control == "volume" else "pressure_kpa"
    xlabel = "input volume, mL" if xkey == "input_volume_ml" else "pressure, kPa"
    labels = {"pressure_kpa": "pressure, kPa", "phi_deg": "rim angle phi, deg",
              "dome_height_mm": "dome height, mm"}
    panels = list(data.observed)
    W, H, M = 360, 260, 52
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W * len(panels)}" height="{H}" '
           'font-family="sans-serif" font-size="11">']
    for k, c in enumerate(panels):
        ox = k * W
        xs_m, ys_m = np.asarray(data.loads), np.asarray(getattr(data, c))
        xs_s, ys_s = np.asarray(fit.curves[xkey]), np.asarray(fit.curves[c])
        allx = np.concatenate([xs_m, xs_s, [0.0]])
        ally = np.concatenate([ys_m, ys_s, [0.0]])
        x0, x1 = _nice(allx.min(), allx.max())
        y0, y1 = _nice(ally.min(), ally.max())

        def X(v):
            return ox + M + (v - x0) / (x1 - x0) * (W - 1.5 * M)

        def Y(v):
            return H - M + (v - y0) / (y1 - y0) * -(H - 1.6 * M)
        out.append(f'<rect x="{X(x0):.1f}" y="{Y(y1):.1f}" width="{X(x1) - X(x0):.1f}" '
                   f'height="{Y(y0) - Y(y1):.1f}" fill="none" stroke="#444"/>')
        for v in np.linspace(x0, x1, 5):
            out.append(f'<line x1="{X(v):.1f}" y1="{Y(y0):.1f}" x2="{X(v):.1f}" '
                       f'y2="{Y(y0) + 4:.1f}" stroke="#444"/><text x="{X(v):.1f}" '
                       f'y="{Y(y0) + 16:.1f}" text-anchor="middle">{v:.3g}</text>')
        for v in np.linspace(y0, y1, 5):
            out.append(f'<line x1="{X(x0) - 4:.1f}" y1="{Y(v):.1f}" x2="{X(x0):.1f}" '
                       f'y2="{Y(v):.1f}" stroke="#444"/><text x="{X(x0) - 6:.1f}" '
                       f'y="{Y(v) + 4:.1f}" text-anchor="end">{v:.3g}</text>')
        out.append(f'<text x="{(X(x0) + X(x1)) / 2:.1f}" y="{H - 12}" '
                   f'text-anchor="middle">{xlabel}</text>')
        out.append(f'<text x="{X(x0):.1f}" y="{Y(y1) - 8:.1f}">{labels[c]}</text>')
        pts = " ".join(f"{X(a):.1f},{Y(b):.1f}" for a, b in zip(xs_s, ys_s))
        out.append(f'<polyline points="{pts}" fill="none" stroke="#c03" stroke-width="1.5"/>')
        for a, b in zip(xs_m, ys_m):
            out.append(f'<circle cx="{X(a):.1f}" cy="{Y(b):.1f}" r="3" fill="#036"/>')
    out.append(f'<text x="8" y="14">measured (dots) and section FE at the fitted material '
               f'(line): {fit.material.name}, mu0 = {fit.material.mu0:.4g} kPa</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _nice(lo: float, hi: float) -> tuple[float, float]:
    if hi - lo <= 0:
        hi = lo + 1.0
    pad = 0.05 * (hi - lo)
    return lo - (pad if lo < 0 else 0.0), hi + pad
