"""Where the composite plate is good enough: the thickness ratio H/R up to which its phi, dome
height and cavity volume stay within 5 % of the FE tier (:mod:`.fe`), by the kind of design,
from the measured map of benchmarks/model_fe.py (docs/model-fe.md)."""

from __future__ import annotations

import numpy as np

#: Where the composite plate stays within 5 % of the FE tier (phi, dome height and cavity volume,
#: all three): the largest H/R = (h_s + h_f)/R of the measured map in benchmarks/model_fe.py
#: (docs/model-fe.md; grid H/R = 1/32, 1/16, 1/10, 1/8, 1/6, 1/5, 1/4, 1/3, 1/2; E_f = E_s,
#: nu = 0.49), below which every grid point is inside. "edge_free": the misfit vanishes at the
#: free edges (calibrated triangles at theta = -1.5...3, the printed fits); "edge_loaded": it
#: reaches them (uniform), where the rim-slope edge layer decays only like H/R. Measured at
#: h_f/h_s = 1/9 (swimmer, gripper layers); the worst profile of each class is used.
FE_BAND_MAX_H_OVER_R = {
    "edge_free_disk": 1 / 5,       # calibrated -1.5, 1.5, 3 and paper-s1 -1.5: limit 1/5
    "edge_free_annulus": 1 / 6,    # calibrated 0 at R_in/R = 0.5: 4.1 % at 1/6, 5.9 % at 1/5
    "edge_loaded_disk": 1 / 16,    # uniform: 3.4 % at 1/16, 5.6 % at 1/10
    "edge_loaded_annulus": 1 / 16,  # uniform at R_in/R = 0.5: the same to 0.1 %
}
#: The same at h_f/h_s >= 1/3 (the adhesion actuator's layers), where the band is wider
#: (measured: calibrated -1.5 limit 1/4, calibrated 3 limit 1/3, calibrated 0 at R_in/R = 0.5
#: limit 1/4, uniform disk limit 1/8). The uniform annulus was not mapped at 1/3: the disk's
#: value is used, as the two agreed to 0.1 % at 1/9. Films thinner than 1/9 were not mapped.
FE_BAND_MAX_H_OVER_R_THICK_FILM = {
    "edge_free_disk": 1 / 4,
    "edge_free_annulus": 1 / 4,
    "edge_loaded_disk": 1 / 8,
    "edge_loaded_annulus": 1 / 8,
}
FE_BAND_THICK_FILM_RATIO = 1 / 3
#: A profile counts as edge-loaded when its misfit at a free edge exceeds this fraction of its
#: peak: the printed fits end at |eps| < 1e-3 (< 1 % of their peak ~0.2), uniform at 100 %.
FE_BAND_EDGE_LOADED_FRACTION = 0.1


def fe_band(spec, profile=None) -> float:
    """The largest thickness ratio H/R (H = h_s + h_f) up to which the composite plate's phi,
    dome height and cavity volume were measured within 5 % of the FE tier, for ``spec``'s kind of
    design: disk or annulus, and a misfit that vanishes at the free edges (every calibrated
    triangle and printed fit) or reaches them (uniform, or a table whose edge value exceeds
    FE_BAND_EDGE_LOADED_FRACTION of its peak), at the swimmer's film ratio h_f/h_s = 1/9 or at
    >= 1/3 (wider). Source: the map of benchmarks/model_fe.py (docs/model-fe.md),
    FE_BAND_MAX_H_OVER_R*. Both tiers are linear: independent of the strain.

    Design is outside composite's 5 % band when (h_s + h_f) / R > fe_band(spec).
    """
    if profile is None:
        from moldgen.spec.profiles import profile_for_spec

        profile = profile_for_spec(spec)
    _, e0, e1 = profile.segments(spec.rin)
    peak = float(max(np.max(np.abs(e0)), np.max(np.abs(e1))))
    edge = abs(float(e1[-1]))
    if spec.is_annulus:
        edge = max(edge, abs(float(e0[0])))
    loaded = peak > 0 and edge > FE_BAND_EDGE_LOADED_FRACTION * peak
    key = ("edge_loaded" if loaded else "edge_free") + ("_annulus" if spec.is_annulus else "_disk")
    thick = spec.h_f / spec.h_s >= FE_BAND_THICK_FILM_RATIO - 1e-12
    return (FE_BAND_MAX_H_OVER_R_THICK_FILM if thick else FE_BAND_MAX_H_OVER_R)[key]
