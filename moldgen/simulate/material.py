"""The named silicone materials (``--material NAME``): the fitted constants of Ecoflex 00-50 and
the sources they come from, the table :data:`MATERIALS` and its default, and the resolution of
``--material`` (a name or a ``material.toml`` file, :mod:`.material_file`). The record itself,
its energy families, responses and stress/tangent: :mod:`.hyperelastic`.
"""

from __future__ import annotations

from moldgen import constants as C
from moldgen.errors import SpecError
from moldgen.simulate.hyperelastic import Material
from moldgen.simulate.material_file import read_material_file

#: Yeoh (C10, C20, C30) of Ecoflex 00-50, kPa: least squares (non-negative constants) of the
#: incompressible uniaxial nominal stress on 0-100 % engineering strain of Marechal et al.'s Soft
#: Robotics Materials Database, ASTM D412 pull-to-failure (tests/data/ecoflex_0050_uniaxial.csv,
#: see tests/data/SOURCE.md; tests/test_simulate_material.py re-fits it). The unconstrained
#: three-term fit gives C30 = -0.156 kPa, which makes the energy lose convexity near I1 = 10
#: (uniaxial stretch ~3.1, reached in a ballooning channel), so the sign is constrained: the
#: optimum then has C30 = 0. RMS residual 0.69 kPa on stresses up to 41 kPa.
ECOFLEX_0050_YEOH_KPA = (10.269, 0.3908, 0.0)
ECOFLEX_0050_YEOH_SOURCE = ("Yeoh fit (0-100 % strain) to Marechal et al., Soft Robotics "
                            "Materials Database, Ecoflex 00-50 ASTM D412 uniaxial data (ODbL/DbCL)")
#: Fits over the WHOLE Marechal et al. Ecoflex 00-50 uniaxial curve (engineering strain
#: 4.5-1641 %, to failure; tests/data/ecoflex_0050_uniaxial.csv, ODbL/DbCL, see SOURCE.md):
#: name -> (family, moduli kPa, shape constants, max stretch of the fit, source). Produced by
#: moldgen.simulate.fit.fit (relative least squares, stability bounds) on every row with a
#: positive stress; tests/test_simulate_material.py refits them, docs/make_material.py
#: publishes their errors per strain band. Attribution (ODbL): "Contains information from the
#: Soft Robotics Materials Database, which is made available under the Open Database License;
#: its contents under the Database Contents License."
_MARECHAL_FULL = ("Marechal et al., Soft Robotics Materials Database, Ecoflex 00-50 ASTM D412 "
                  "uniaxial curve to failure (ODbL/DbCL)")
ECOFLEX_0050_FITS: dict = {
    "marechal-ogden2": ("ogden", (14.9044, 1.26378), (2.28453, 3.46872), 17.40909,
                        "Ogden N=2 fit (4.5-1641 % strain) to " + _MARECHAL_FULL),
    "marechal-yeoh-full": ("yeoh", (12.5917, 0.091492), (), 17.40909,
                           "Yeoh fit (4.5-1641 % strain; C30 at its stability bound 0) to "
                           + _MARECHAL_FULL),
    "marechal-gent": ("gent", (33.4815,), (375.317,), 17.40909,
                      "Gent fit (4.5-1641 % strain) to " + _MARECHAL_FULL),
    "marechal-neohookean-full": ("yeoh", (18.8508,), (), 17.40909,
                                 "neo-Hookean fit (4.5-1641 % strain) to " + _MARECHAL_FULL),
}
#: Neo-Hookean shear modulus of the same data and range, kPa (least squares).
ECOFLEX_0050_NH_MU_KPA = 22.41
ECOFLEX_0050_NH_SOURCE = "neo-Hookean fit (0-100 % strain) to the same Marechal et al. data"
#: SOROTOKI's Ecoflex 00-50 sample material (BJCaasenbrood/SorotokiCode,
#: src/fem/materials/samples/Ecoflex0050.m): Yeoh C1 = 0.0145 MPa, C2 = 0.0001 MPa, C3 = 0.
SOROTOKI_ECOFLEX_0050_YEOH_KPA = (14.5, 0.1, 0.0)
SOROTOKI_ECOFLEX_0050_SOURCE = "SOROTOKI Ecoflex0050 sample material (Yeoh C1 = 14.5 kPa)"
#: Smooth-On TDS: 100 % modulus 12 psi = 82.7 kPa as a neo-Hookean whose uniaxial nominal
#: stress at stretch 2 is 82.7 kPa: mu (2 - 1/4) = 82.7 -> mu = 47.3 kPa (about 2x the data).
SMOOTH_ON_TDS_NH_SOURCE = ("neo-Hookean matched to the Smooth-On TDS 100 % modulus (82.7 kPa "
                           "at stretch 2: mu = 47.3 kPa)")


def stress_tangent(F, c, p):
    """The Yeoh stress/tangent of ``c`` = (C10, C20, C30) (kept for callers of 0.1.x):
    equal to ``Material(..., c).stress_tangent(F, c, p)``."""
    return _YEOH_PROTO.stress_tangent(F, c, p)


_YEOH_PROTO = Material("yeoh", (1.0, 0.0, 0.0), "stress_tangent prototype")


def _named() -> dict[str, Material]:
    fitted = ECOFLEX_0050_FITS
    table = {}
    for name, (model, c, shape, max_stretch, source) in fitted.items():
        table[name] = Material(name, tuple(c), source, model=model, shape=tuple(shape),
                               max_stretch=max_stretch)
    table.update({
        # 0.1.x: fitted on 0-100 % strain (max_stretch 2, the 0.1.x stop criterion)
        "marechal-yeoh": Material("marechal-yeoh", ECOFLEX_0050_YEOH_KPA,
                                  ECOFLEX_0050_YEOH_SOURCE),
        "marechal-neohookean": Material("marechal-neohookean",
                                        (ECOFLEX_0050_NH_MU_KPA / 2, 0.0, 0.0),
                                        ECOFLEX_0050_NH_SOURCE),
        "sorotoki-yeoh": Material("sorotoki-yeoh", SOROTOKI_ECOFLEX_0050_YEOH_KPA,
                                  SOROTOKI_ECOFLEX_0050_SOURCE),
        "smooth-on-tds": Material("smooth-on-tds", (C.ECOFLEX_0050_E_KPA / (2 * 1.75), 0.0, 0.0),
                                  SMOOTH_ON_TDS_NH_SOURCE),
    })
    return table


MATERIALS: dict[str, Material] = _named()
DEFAULT_MATERIAL = C.ECOFLEX_0050_DEFAULT_FIT


def material(name: str) -> Material:
    """A named material or a material TOML file (:func:`load_material`)."""
    return load_material(name)


def load_material(name_or_path) -> Material:
    """A named material (``MATERIALS``) or a ``material.toml`` file ([material] table: model,
    units = "kPa", max_stretch, source, [material.constants]). Bad input: SpecError naming
    --material."""
    import os

    if isinstance(name_or_path, Material):
        return name_or_path
    key = str(name_or_path)
    if key in MATERIALS:
        return MATERIALS[key]
    if not (key.endswith(".toml") or os.sep in key or os.path.exists(key)):
        raise SpecError("--material", key, "one of " + ", ".join(MATERIALS)
                        + " or a material TOML file")
    return read_material_file(key)
