"""Tolerances, limits and material data in one place, each with the reason for its value.

Lengths are in mm, angles in degrees, moduli in kPa, densities in g/cm^3 unless a name says
otherwise.
"""

from __future__ import annotations

# --- Material: Ecoflex 00-50 (Smooth-On technical bulletin) -----------------------------------
#: Secant modulus at 100 % strain from the Smooth-On TDS (12 psi = 82.7 kPa). The doming angle
#: depends only on E_f/E_s, and the paper assumes E_f = E_s, so the absolute value cancels.
ECOFLEX_0050_E_KPA = 82.7
#: Nearly incompressible silicone; 0.5 itself is allowed (plate theory stays finite there).
ECOFLEX_0050_NU = 0.49
#: Specific gravity 1.07 (Smooth-On TDS), used for silicone mass per layer.
ECOFLEX_0050_DENSITY_G_CM3 = 1.07
#: Pot life at 23 C (Smooth-On TDS), minutes.
ECOFLEX_0050_POT_LIFE_MIN = 18.0
#: The paper's cure: 70 C for 2 h; bond: thin Ecoflex layer, 70 C for 1 h (Experimental Section).
PAPER_CURE_C, PAPER_CURE_H = 70.0, 2.0
PAPER_BOND_C, PAPER_BOND_H = 70.0, 1.0

# --- Printer: Ultimaker 2+ ----------------------------------------------------------------
#: Build volume (Ultimaker 2+ specification), mm.
ULTIMAKER2P_BUILD_MM = (223.0, 223.0, 205.0)
#: Standard nozzle; three lines make the thinnest wall/floor we accept.
NOZZLE_MM = 0.4
MIN_MOULD_WALL_MM = 3 * NOZZLE_MM  # 1.2 mm: three extrusion lines
#: Finest layer height the Ultimaker 2+ prints; no point in a chord tolerance far below it.
FINEST_LAYER_MM = 0.06

# --- Silicone features: thin skins leak ------------------------------------------------------
#: Minimum silicone roof over the channel, wall between turns and margin; Ecoflex skins under
#: about 1 mm tear or leak at 30-40 kPa, so 1.5 mm leaves room for FDM surface roughness.
MIN_SILICONE_ROOF_MM = 1.5
MIN_SILICONE_WALL_MM = 1.5
MIN_SILICONE_MARGIN_MM = 1.5
#: Channel narrower/lower than this does not demould cleanly from an FDM rib.
MIN_CHANNEL_MM = 1.0

# --- Tessellation ---------------------------------------------------------------------------
#: Default chord tolerance (max deviation of a facet from the true surface). Set at the knee of
#: the run-time/error curve (benchmarks/tessellation.py); 0.05 mm is below the 0.06 mm finest
#: layer and an eighth of the nozzle width.
DEFAULT_CHORD_TOL_MM = 0.05
CHORD_TOL_RANGE_MM = (0.001, 1.0)

# --- Numerics ---------------------------------------------------------------------------------
#: Relative tolerance the model is verified to against an independent BVP solution.
MODEL_VERIFY_RTOL = 1e-8
#: Cast and channel volume must match the analytic value this closely (mould issue).
VOLUME_RTOL = 2e-3
#: Triangles whose area is below this (mm^2) count as degenerate: well under any printable
#: feature (0.4 mm x 0.06 mm = 0.024 mm^2) yet above float32 round-off on a 200 mm part.
DEGENERATE_AREA_MM2 = 1e-9
#: Calibrated theta range of the paper's strain fits (Fig S1, S3), degrees.
CALIBRATED_THETA_RANGE_DEG = (-1.5, 3.0)
