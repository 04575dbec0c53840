"""Which way the moulded section domes, judged from the spec alone (numpy-free, no FE).

The moulds open the channel on the bonded face: under the channel lies the strain-limiting layer
(poured ``h_f - BOND_FILM_MM``, modulus E_f) plus the bond film (Ecoflex, E_s), over it the roof
``h_s - h_c`` (E_s). Pressure stretches both skins; the more compliant one stretches more and
ends up on the convex side. The plate models assume the top (roof) side stretches, so when the
floor is the more compliant skin the section FE (``moldgen simulate``) domes the other way and
balloons through the floor. :func:`skin_ratio` is the in-plane stiffness ratio floor/roof and
:func:`doming_warning` the prediction warning; the thresholds and the FE runs that set them are
DOMING_SKIN_RATIO_* below.
"""

from __future__ import annotations

from moldgen import constants as C
from moldgen.geometry.volumes import bottom_pour_mm

#: Doming-direction rule (moldgen.model.direction) on rho = in-plane stiffness of the channel's
#: floor over its roof, E_f (h_f - BOND_FILM_MM) + E_s BOND_FILM_MM over E_s (h_s - h_c) (the
#: moulds as built: the channel opens on the bonded face, the bottom layer poured to h_f less the
#: film). The section FE with that floor (1.5 mm mesh, 1 kPa, swimmer section, bisection on one
#: parameter at a time) changes the sign of phi at rho = 0.957-0.966 on raising h_f, 0.97-1.02 on
#: raising E_f with h_c = 7 mm, 1.55-1.57 on raising E_f (R = 38 mm) and 1.73-1.76 (R = 20 mm):
#: below 0.9 (under the smallest crossing, with a margin) the FE domes the section opposite to the
#: plate models; from there up to 2.0 (above the largest crossing) rho alone does not settle it.
DOMING_SKIN_RATIO_OPPOSITE = 0.9
DOMING_SKIN_RATIO_MARGINAL = 2.0


def skin_ratio(spec) -> float:
    """E x thickness of the channel floor over that of its roof (moulds as built: the
    strain-limiting layer, its sheet and the bond film; moldgen.spec.construction)."""
    from moldgen.spec.construction import floor_stiffness_kpa_mm

    return floor_stiffness_kpa_mm(spec) / (spec.E_s * (spec.h_s - spec.h_c))


def doming_warning(spec) -> str | None:
    """The warning for a section whose floor is the more compliant skin, else None."""
    rho = skin_ratio(spec)
    if rho >= DOMING_SKIN_RATIO_MARGINAL:
        return None
    skins = (f"the channel's floor ({bottom_pour_mm(spec):g} mm strain-limiting layer + "
             f"{C.BOND_FILM_MM:g} mm bond film) is {rho:.2g} x as stiff in-plane as its roof "
             f"(h_s - h_c = {spec.h_s - spec.h_c:g} mm)")
    fix = ("make the floor the stiffer skin: a fabric- or paper-reinforced (or stiffer) "
           "strain-limiting layer, a thicker h_f, or the channel under a thin top roof")
    if rho < DOMING_SKIN_RATIO_OPPOSITE:
        return (f"{skins}: the section FE predicts these moulds as built dome OPPOSITE to the "
                f"plate models (top face concave) and balloon through the floor (run `moldgen "
                f"simulate` for the pressure at which this design does); {fix}")
    return (f"{skins}, close to where the section FE reverses the doming direction "
            f"({DOMING_SKIN_RATIO_OPPOSITE:g}-{DOMING_SKIN_RATIO_MARGINAL:g}): run "
            f"`moldgen simulate` to see which way it domes; to be sure, {fix}")
