"""The actuator as built: its layer stack, from the bottom face up, and the reinforcing sheet.

PneuNet practice ("expansion occurs in the most compliant region"): the strain-limiting layer
carries an inextensible sheet, so that the channel's floor cannot stretch and the roof does
(Soft Robotics Toolkit, PneuNet actuator guides: paper or fabric laid on the cured layer and
bonded with the next pour). moldgen lays the sheet on the cured strain-limiting layer and wets it
with the bond film that bonds the channelled layer (the casting sheet says how); the stack is

    strain-limiting layer  [0, h_f - film]                 E_f
    sheet                  [h_f - film, h_f - film + t]    the sheet (a membrane, E*t)
    bond film              [h_f - film + t, h_f]           E_s (a fresh batch of the silicone)
    channelled layer       [h_f, h_f + h_s]                E_s, holding the channel

and every model takes it: the plate tiers as a laminate with the sheet as one more (membrane)
ply, the section FE as an embedded membrane, the doming-direction rule through the floor's
in-plane stiffness. ``strain_limiter = "none"`` is the paper as written (no sheet): the film
above the layer is then silicone all through.

The sheet's in-plane stiffness E*t is per unit width, N/mm. The table's values are estimates
from each material's modulus and areal weight (their ``source`` says how); they are three orders
of magnitude above the silicone skins' (Ecoflex 00-50, 83 kPa x 1-4 mm = 0.08-0.33 N/mm), which
is what makes them inextensible here: the predictions change little across the table (see
docs/simulate-validation.md). A user with a measured sheet passes ``--sheet-stiffness``.

A thin stiff sheet bonded to soft silicone wrinkles under compression at a tiny strain (stiff
film on a compliant foundation: eps_c = (1/4) (3 E_s' / E_sheet')^(2/3); Chen & Hutchinson,
J. Appl. Mech. 71 (2004) 597, Eq. 2.6 with Huang et al. JMPS 53 (2005) 2101): the section FE
carries the sheet in tension and holds its compressive force at the wrinkling value beyond that
strain. This module imports nothing heavy.
"""

from __future__ import annotations

from dataclasses import dataclass

from moldgen import constants as C
from moldgen.errors import SpecError


@dataclass(frozen=True)
class SheetMaterial:
    """One reinforcing sheet: thickness (mm), in-plane stiffness E*t (N/mm, isotropic in the
    plane of an axisymmetric model), Poisson's ratio, and where the numbers come from."""

    key: str
    material: str
    thickness_mm: float
    stiffness_n_per_mm: float
    poisson: float
    source: str

    @property
    def modulus_kpa(self) -> float:
        """The sheet's own Young's modulus E = (E*t)/t, kPa."""
        return self.stiffness_n_per_mm / self.thickness_mm * 1e3

    def wrinkle_strain(self, E_s_kpa: float) -> float:
        """Compressive strain at which the sheet wrinkles on the silicone (positive number):
        (1/4) (3 E_s' / E')^(2/3), plane-strain moduli, silicone incompressible-ish."""
        es = E_s_kpa / (1.0 - C.ECOFLEX_0050_NU ** 2)
        ef = self.modulus_kpa / (1.0 - self.poisson ** 2)
        return 0.25 * (3.0 * es / ef) ** (2.0 / 3.0)


#: The sheets a maker has to hand. E*t estimates (per unit width; for a woven cloth the
#: in-plane average over directions of a 0/90 weave with no shear stiffness, 3/4 of one yarn
#: direction's stiffness, which is what an axisymmetric model can carry).
SHEETS: dict[str, SheetMaterial] = {
    "paper": SheetMaterial(
        "paper", "printer paper, 80 g/m2", 0.10, 400.0, 0.3,
        "tensile stiffness index of printing papers ~4-7 kN m/g machine/cross direction "
        "(Niskanen (ed.), Paper Physics, 2nd ed., 2008, ch. 5), geometric mean ~5 kN m/g "
        "x 80 g/m2 = 400 N/mm; thickness 0.1 mm (80 g/m2 office paper)"),
    "fibreglass": SheetMaterial(
        "fibreglass", "E-glass plain-weave cloth, 48 g/m2 (1.4 oz/yd2)", 0.06, 350.0, 0.2,
        "48 g/m2 of E-glass (2.58 g/cm3, E = 72 GPa: ASM Handbook vol. 21, Composites) is "
        "18.6 um of glass, half per yarn direction: 670 N/mm per direction, x 0.7 for crimp, "
        "x 3/4 averaged over in-plane directions = 350 N/mm; cloth thickness ~0.06 mm"),
    "silk": SheetMaterial(
        "silk", "habotai silk, 8 momme (35 g/m2)", 0.05, 70.0, 0.3,
        "8 momme = 34.7 g/m2 of silk fibroin (1.34 g/cm3, E ~ 10 GPa: Altman et al., "
        "Biomaterials 24 (2003) 401, Table 1) is 26 um, half per direction: 130 N/mm, x 0.7 "
        "for crimp, x 3/4 over directions = 70 N/mm; the Soft Robotics Toolkit uses silk in "
        "a 0.75 mm silicone layer"),
}
STRAIN_LIMITERS = (*SHEETS, "none")
DEFAULT_STRAIN_LIMITER = "paper"
#: Silicone the bond film must keep above the sheet to bond the channelled layer, mm.
MIN_FILM_OVER_SHEET_MM = 0.1


@dataclass(frozen=True)
class Layer:
    name: str
    z0_mm: float
    z1_mm: float
    material: str
    modulus_kpa: float

    def to_dict(self) -> dict:
        return {"name": self.name, "z0_mm": self.z0_mm, "z1_mm": self.z1_mm,
                "material": self.material}


@dataclass(frozen=True)
class Sheet:
    """The sheet as placed: its material (with the spec's overrides) and its mid-height; a
    petal sheet (``petals`` > 0) is cut by radial slits, each opened into a gore (a narrow V
    notch, :func:`petal_gore_mm`), from the rim in to ``petal_root_mm``: stiff radially, it
    carries no hoop force there (the gores open or close) -- the section FE's orthotropic
    membrane (moldgen.simulate.membrane.Membrane, moldgen.simulate.stability)."""

    material: SheetMaterial
    z0_mm: float        #: its lower face (on the cured strain-limiting layer)
    petals: int = 0
    petal_root_mm: float = 0.0

    @property
    def z_mm(self) -> float:
        """Mid-height, where the models put the membrane."""
        return self.z0_mm + 0.5 * self.material.thickness_mm

    @property
    def stiffness_kpa_mm(self) -> float:
        """E*t in the models' units (kPa mm = N/m)."""
        return self.material.stiffness_n_per_mm * 1e3

    def to_dict(self) -> dict:
        m = self.material
        out = {"material": m.material, "key": m.key, "thickness_mm": m.thickness_mm,
               "stiffness_n_per_mm": m.stiffness_n_per_mm, "poisson": m.poisson,
               "z_mm": self.z_mm, "source": m.source}
        if self.petals:
            out["petals"] = {"count": self.petals, "root_radius_mm": self.petal_root_mm}
        return out


@dataclass(frozen=True)
class Construction:
    """The layer stack of a design as built (bottom face up) and its sheet (None: no sheet)."""

    strain_limiter: str
    sheet: Sheet | None
    layers: tuple[Layer, ...]
    film_mm: float

    def to_dict(self) -> dict:
        return {"strain_limiter": self.strain_limiter,
                "sheet": self.sheet.to_dict() if self.sheet else None,
                "layers": [layer.to_dict() for layer in self.layers]}

    @property
    def silicone_plies(self) -> tuple[tuple[float, float, float], ...]:
        """(z0, z1, E kPa) of the solid plies the plate models integrate (the sheet's own
        thickness counts as silicone: it is wetted through; its stiffness is the membrane)."""
        out = []
        for layer in self.layers:
            if layer.name == "sheet":
                out.append((layer.z0_mm, layer.z1_mm, self.layers[-1].modulus_kpa))
            else:
                out.append((layer.z0_mm, layer.z1_mm, layer.modulus_kpa))
        return tuple(out)

    @property
    def membranes(self) -> tuple[tuple[float, float], ...]:
        """(z mm, E*t kPa mm) of the membrane plies."""
        return ((self.sheet.z_mm, self.sheet.stiffness_kpa_mm),) if self.sheet else ()


def sheet_material(spec) -> SheetMaterial | None:
    """The spec's sheet: the table entry with ``sheet_thickness`` / ``sheet_stiffness``
    overrides (0 = the table's value), or None for ``strain_limiter = "none"``."""
    key = spec.strain_limiter
    if key == "none":
        return None
    base = SHEETS[key]
    t = spec.sheet_thickness or base.thickness_mm
    s = spec.sheet_stiffness or base.stiffness_n_per_mm
    if t == base.thickness_mm and s == base.stiffness_n_per_mm:
        return base
    return SheetMaterial(base.key, base.material + " (custom)" if spec.sheet_stiffness
                         else base.material, t, s, base.poisson,
                         base.source + "; overridden by --sheet-thickness/--sheet-stiffness")


def construction(spec) -> Construction:
    """The stack the moulds and the casting sheet make for ``spec`` (validated: a sheet that
    does not fit its bond film with MIN_FILM_OVER_SHEET_MM to spare is a SpecError)."""
    film = min(C.BOND_FILM_MM, spec.h_f)
    pour = spec.h_f - film
    H = spec.h_f + spec.h_s
    mat = sheet_material(spec)
    silicone = "Ecoflex 00-50"
    layers = [Layer("strain-limiting layer", 0.0, pour, silicone, spec.E_f)]
    sheet = None
    z = pour
    if mat is not None:
        room = film - MIN_FILM_OVER_SHEET_MM
        if spec.h_f < mat.thickness_mm + MIN_FILM_OVER_SHEET_MM - 1e-12:
            raise SpecError("--hf", spec.h_f,
                            f">= {mat.thickness_mm + MIN_FILM_OVER_SHEET_MM:g} mm with the "
                            f"{mat.key} sheet ({mat.thickness_mm:g} mm under "
                            f"{MIN_FILM_OVER_SHEET_MM:g} mm of silicone)",
                            "raise --hf or use --strain-limiter none")
        if mat.thickness_mm > room + 1e-12:
            raise SpecError("--sheet-thickness", mat.thickness_mm,
                            f"(0, {room:g}] mm: the sheet lies in the {film:g} mm bond film "
                            f"and must leave {MIN_FILM_OVER_SHEET_MM:g} mm of silicone over it",
                            "use a thinner sheet (or --strain-limiter none)")
        sheet = Sheet(mat, pour, petals=int(spec.sheet_petals),
                      petal_root_mm=(petal_root_mm(spec) if spec.sheet_petals else 0.0))
        layers.append(Layer("sheet", pour, pour + mat.thickness_mm, mat.material,
                            mat.modulus_kpa))
        z = pour + mat.thickness_mm
    layers.append(Layer("bond film", z, spec.h_f, silicone + " (bond batch)", spec.E_s))
    layers.append(Layer("channelled layer", spec.h_f, H, silicone, spec.E_s))
    return Construction(spec.strain_limiter, sheet, tuple(layers), film)


def petal_root_mm(spec) -> float:
    """The radius the petal slits run in to: R_in + petal_root (R - R_in)."""
    r_in = spec.rin * spec.R
    return r_in + spec.petal_root * (spec.R - r_in)


def floor_stiffness_kpa_mm(spec) -> float:
    """In-plane stiffness E*t of the channel's floor as built (strain-limiting layer, sheet,
    bond film), kPa mm."""
    c = construction(spec)
    return (sum(layer.modulus_kpa * (layer.z1_mm - layer.z0_mm) for layer in c.layers[:-1]
                if layer.name != "sheet")
            + (c.sheet.stiffness_kpa_mm + spec.E_s * c.sheet.material.thickness_mm
               if c.sheet else 0.0))


def check_fits(spec) -> None:
    """Raise SpecError if the spec's sheet does not fit (used by spec validation)."""
    if spec.strain_limiter not in STRAIN_LIMITERS:
        raise SpecError("--strain-limiter", spec.strain_limiter, "one of "
                        + ", ".join(STRAIN_LIMITERS))
    construction(spec)


def describe(spec) -> str:
    """One line for summaries: 'paper sheet (0.1 mm, 400 N/mm) at z = 0.75 mm' or 'no sheet'."""
    c = construction(spec)
    if c.sheet is None:
        return "no sheet (strain-limiting layer of silicone only, the paper as written)"
    m = c.sheet.material
    cut = (f", cut into {c.sheet.petals} petals from the rim to r = "
           f"{c.sheet.petal_root_mm:.3g} mm" if c.sheet.petals else "")
    return (f"{m.key} sheet ({m.thickness_mm:g} mm, E*t = {m.stiffness_n_per_mm:g} N/mm"
            f"{cut}) laid at z = {c.sheet.z0_mm:g} mm in the bond film")
