"""The tiers computed only on request: ``large`` (this package) and ``fe`` (moldgen.model.fe).

Both import scipy (fe also scikit-fem), so this module is imported lazily by
:func:`moldgen.model.api.predict_profile` only when a request names them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from moldgen.errors import MoldgenError


class TierUnavailable(MoldgenError):
    """A requested model tier cannot run here (names the tier and what is missing)."""


def extra_tiers(spec, profile, tiers, r_mm: np.ndarray) -> tuple[dict[str, Any], list[str], Any]:
    """Fields of :class:`~moldgen.model.api.Prediction` for the requested extra tiers, their
    warnings, and the large tier's :class:`~moldgen.model.large.LargeResult` (or None)."""
    out: dict[str, Any] = {}
    warnings: list[str] = []
    large = None
    if "large" in tiers:
        from moldgen.model.large import LargeModelError, solve_large

        try:
            large = solve_large(spec, profile)
        except LargeModelError as exc:  # name the option that asked for it (issue 27: a
            raise LargeModelError(       # 5e-324 cut-out ratio made the Jacobian singular)
                f"--model large: {str(exc).rstrip('.')}; --model composite (the linear plate) still answers "
                "for this design") from None
        out["phi_deg_large"] = large.phi_deg
        out["dome_height_mm_large"] = large.dome_height_mm
        out["cavity_volume_ml_large"] = large.cavity_volume_ml
        u = np.interp(r_mm / spec.R, large.x, large.z_mm)
        u.setflags(write=False)
        out["u_z_mm_large"] = u
    if "fe" in tiers:
        try:
            from moldgen.model.fe import solve_fe
        except ImportError as exc:
            raise TierUnavailable(
                f"--model fe: the FE tier is not available in this installation ({exc}); use "
                "--model composite or --model large") from None
        res = solve_fe(spec, profile, mesh_size=None)
        out["phi_deg_fe"] = float(res.phi_deg)
        out["dome_height_mm_fe"] = float(res.dome_height_mm)
        out["cavity_volume_ml_fe"] = float(res.cavity_volume_ml)
        out["fe"] = res.to_dict()
    return out, warnings, large
