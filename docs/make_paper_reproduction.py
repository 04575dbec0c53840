#!/usr/bin/env python
"""Generate docs/paper-reproduction.md: the paper's stated model values beside moldgen's.

    python docs/make_paper_reproduction.py            # writes docs/paper-reproduction.md

Everything in the document is computed here from moldgen.model (closed form) plus, clearly
labelled, two re-implementations of the paper's *printed* annulus formulas for comparison.
Nothing is fitted or tuned to the paper's numbers.
"""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from moldgen import __version__  # noqa: E402
from moldgen.spec import profiles as P  # noqa: E402
from moldgen.model import bvp, predict, predict_profile  # noqa: E402
from moldgen.model import closed_form as cf  # noqa: E402
from moldgen.spec.designspec import DesignSpec as _DesignSpec  # noqa: E402

#: The paper's model is the paper's construction (no sheet in the strain-limiting layer): the
#: plate-model sections reproduce it as written; the default construction (a paper sheet) is
#: in its own section and in the section FE's tables.
DesignSpec = functools.partial(_DesignSpec, strain_limiter="none")

OUT = ROOT / "docs" / "paper-reproduction.md"
NU = 0.49
PAPER_S1 = {-1.5: 5.02, 0.0: 4.46, 1.5: 3.90}


def f(x: float, nd: int = 2) -> str:
    return f"{x:.{nd}f}"


def dimless(prof: P.Profile, x0: float, nu: float = NU) -> list[float]:
    h, e0, e1 = prof.segments(x0)
    return [float(v) for v in cf.functionals(x0, h, e0, e1, nu)]


# --- candidate slips for the Fig S1 numbers ----------------------------------------------------
def eq2_deg(theta: float, *, hs: float = 9.0, hf: float = 1.0, R: float = 38.0,
            scale_eps: float = 1.0, first_term_only: bool = False, nu: float = NU) -> float:
    """The paper's Eq. 2 (disk, E_f = E_s, nu_f = nu_s) evaluated exactly with the S1 fit."""
    prof = P.paper_fit("paper-s1", theta)
    h, e0, e1 = prof.segments(0.0)
    S = h * ((np.concatenate(([0.0], np.cumsum(h)[:-1]))) * (e0 + e1) / 2 + h * (e0 + 2 * e1) / 6)
    Jx = float(np.sum(S)) * scale_eps          # int_0^1 x eps dx
    J = Jx * R * R                              # int_0^R r eps dr, mm^2
    pref = 6 * hf / hs ** 2
    terms = (1 + nu) + (0.0 if first_term_only else (1 + nu) * (1 - nu) / (1 + nu))
    return math.degrees(pref * terms * J / R)


def candidates() -> list[tuple[str, list[float]]]:
    th = (-1.5, 0.0, 1.5)
    rows = [
        ("Eq. 2 as printed (= moldgen thin)", [eq2_deg(t) for t in th]),
        ("h_s -> h_s + h_f = 10 mm", [eq2_deg(t, hs=10.0) for t in th]),
        ("h_s -> 2 h_s = 18 mm", [eq2_deg(t, hs=18.0) for t in th]),
        ("only the first bracket term of Eq. 2", [eq2_deg(t, first_term_only=True) for t in th]),
        ("strain read as percent (/100)", [eq2_deg(t, scale_eps=0.01) for t in th]),
        ("r of the fits read in cm (slopes /10)", [eq2_deg(t, scale_eps=0.1) for t in th]),
        ("composite model (moldgen default)",
         [predict(DesignSpec(theta=t, profile="paper-s1")).phi_deg_composite for t in th]),
    ]
    return rows


# --- the paper's printed annulus forms (for Fig 6a), clearly not moldgen's model --------------
def phi_printed_Ar_plus_B(x0: float, nu: float, c: float, R: float, eps: float) -> float:
    """psi = P + A r + B (Eq. 4/S1 as printed) with the free-edge conditions M_r = 0 at R_in and
    R of the same eigen-moment plate. Uniform eps. Degrees."""
    if x0 == 0.0:
        B = 0.0
        J = 0.5
        A = (1 - nu) / (1 + nu) * J
    else:
        J = 0.5 * (1 - x0 * x0)
        # M_r/D = -(1-nu) P/x + (1+nu) A + nu B/x  (dimensionless, m = eps = 1)
        B = (1 - nu) * J * x0 / (nu * (x0 - 1))
        A = -nu * B / ((1 + nu) * x0)
    return math.degrees(c * R * eps * (J + A + B))


def phi_printed_S1_S6(x0: float, nu: float, R: float, hs: float, hf: float, eps: float) -> float:
    """Eq. S1-S6 taken literally: psi = 6 K I(r) + A r + B, u_s = K I(r) + C r + D,
    u_f = u_s - (h_s/2) psi, the film carries the misfit, N_s + N_f = 0 and
    M_r - (h_s/2) N_f = 0 at both edges. K = h_f/h_s^2 (E_f = E_s), uniform eps. |phi|, deg."""
    Ri = x0 * R
    K = hf / hs ** 2

    def I(r):
        return (1 + nu) * eps * (r * r - Ri * Ri) / (2 * r)

    def Ip(r):
        return (1 + nu) * eps * (0.5 + Ri * Ri / (2 * r * r))

    rows, rhs = [], []
    ks, kf = hs / (1 - nu ** 2), hf / (1 - nu ** 2)
    Ds = hs ** 3 / (12 * (1 - nu ** 2))
    for r in (Ri, R):
        psi, psi0 = np.array([r, 1, 0, 0.0]), 6 * K * I(r)
        dpsi, dpsi0 = np.array([1, 0, 0, 0.0]), 6 * K * Ip(r)
        us, us0 = np.array([0, 0, r, 1.0]), K * I(r)
        dus, dus0 = np.array([0, 0, 1, 0.0]), K * Ip(r)
        uf, uf0 = us - hs / 2 * psi, us0 - hs / 2 * psi0
        duf, duf0 = dus - hs / 2 * dpsi, dus0 - hs / 2 * dpsi0
        Ns, Ns0 = ks * (dus + nu * us / r), ks * (dus0 + nu * us0 / r)
        Nf, Nf0 = kf * (duf + nu * uf / r), kf * (duf0 + nu * uf0 / r - (1 + nu) * eps)
        M, M0 = Ds * (dpsi + nu * psi / r), Ds * (dpsi0 + nu * psi0 / r)
        rows += [Ns + Nf, M - hs / 2 * Nf]
        rhs += [-(Ns0 + Nf0), -(M0 - hs / 2 * Nf0)]
    A, B, _, _ = np.linalg.solve(np.array(rows), np.array(rhs))
    return abs(math.degrees(6 * K * I(R) + A * R + B))


def verification() -> tuple[float, int]:
    """Max relative difference closed form vs BVP (tol 1e-10) over the test cases."""
    worst, n = 0.0, 0
    profs = lambda x0: [P.uniform(0.2, x0), P.paper_fit("paper-s1", -1.5),  # noqa: E731
                        P.paper_fit("paper-s1", 0.0), P.paper_fit("paper-s1", 1.5),
                        P.paper_fit("paper-s3", 3.0), P.calibrated(-1.5, 0.2, x0),
                        P.calibrated(0.7, 0.2, x0), P.calibrated(5.0, 0.2, x0),
                        P.from_csv(str(ROOT / "tests" / "data" / "profile_table.csv"), x0)]
    for x0 in (0.0, 0.05, 0.5, 0.9):
        for prof in profs(x0):
            h, e0, e1 = prof.segments(x0)
            ref = bvp.solve(x0, h, e0, e1, NU, tol=1e-10)
            got = dimless(prof, x0)
            for g, r in zip(got, (ref.phi_hat, ref.height_hat, ref.vol_hat)):
                worst = max(worst, abs(g / r - 1))
            n += 1
    return worst, n


def _devices(w) -> None:
    """Large-rotation tier, adhesion holding force and gripper aperture beside the paper."""
    import dataclasses

    from moldgen import constants as C
    from moldgen.cli.options import template_path
    from moldgen.model.loads import ADHESION_TRAPPED_VOLUME_ML
    from moldgen.spec.designspec import load_toml, spec_from_mapping

    def tmpl(name: str, **kw):
        d = load_toml(str(template_path(name)))
        d.update(kw)
        return spec_from_mapping(d)

    w("## Large rotation (`--model large`) on the paper's templates")
    w("")
    w("Reissner large-rotation plate (moldgen/model/large.py; phi = rotation of the neutral "
      "plane's tangent at the rim, the protractor angle) beside the linear composite plate, "
      "calibrated profiles at strain 0.2:")
    w("")
    w("| template | composite phi (deg) | large phi (deg) | large/composite | composite V (mL) "
      "| large V (mL) |")
    w("|---|---|---|---|---|---|")
    for name in ("swimmer", "adhesion", "gripper"):
        p = predict(tmpl(name), tiers=("large",))
        w(f"| {name} | {f(p.phi_deg_composite)} | {f(p.phi_deg_large)} | "
          f"{p.phi_deg_large / p.phi_deg_composite:.3f} | {f(p.cavity_volume_ml_composite)} | "
          f"{f(p.cavity_volume_ml_large)} |")
    w("")
    w("The issue expected large <= composite for the paper's profiles. That holds for the "
      "swimmer and the gripper, **not for the adhesion actuator**: its theta = 3 profile peaks at "
      "r = 0.2 R, the eigen-membrane strain leaves the centre in radial compression, and "
      "compression times rotation amplifies the bending (for a uniform misfit the same term "
      "stiffens the plate). Under the large tier the swimmer's rim angle also *rises* with "
      "theta (composite: falls), so `design --model large` finds other theta than composite.")
    w("")
    w("## Fig 4f: adhesion holding force")
    w("")
    w(f"Model (moldgen/model/loads.py): rim sealed on a flat surface, trapped air V0 = "
      f"{ADHESION_TRAPPED_VOLUME_ML:g} mL at {C.ATMOSPHERE_KPA:g} kPa compressed/expanded "
      "isothermally, the dome's volume under misfit *and* suction (simply supported plate under "
      "the under-pressure), holding force = under-pressure x pi R^2. Adhesion template (R = 28, "
      "h_f = 3), calibrated profile at strain 0.2 (~ the paper's 4 mL input; the paper's force "
      "was measured at 40 kPa):")
    w("")
    w("| theta (deg) | free dome V, composite (mL) | under-pressure, composite (kPa) | force, "
      "composite (N) | force, large (N) | force, composite, V0 = 1 mL (N) | paper |")
    w("|---|---|---|---|---|---|---|")
    forces = {}
    for th in (0.0, 1.5, 3.0):
        s = tmpl("adhesion", theta=th)
        p = predict(s)
        pl = predict(s, tiers=("large",))
        from moldgen.model import loads
        from moldgen.model.large import laminate

        v1 = loads.adhesion_linear(s, p.cavity_volume_ml_composite, laminate(s).D, v0_ml=1.0)
        forces[th] = p.adhesion["adhesion_force_n"]
        paper = {0.0: "lowest of the three", 1.5: "", 3.0: "> 10 N, ~2x theta = 0"}[th]
        w(f"| {th:g} | {f(p.cavity_volume_ml_composite)} | {f(p.adhesion['cavity_pressure_kpa'])} "
          f"| {f(p.adhesion['adhesion_force_n'])} | {f(pl.adhesion['adhesion_force_n'])} | "
          f"{f(v1.adhesion_force_n)} | {paper} |")
    w("")
    w(f"**Does not reproduce.** The predicted force is about half the paper's > 10 N, and it "
      f"*falls* from theta = 0 to 3 deg ({forces[3.0] / forces[0.0]:.2f} x) where the paper "
      "measured roughly a doubling. In this model the suction presses the dome almost flat "
      "(the plate's volume compliance is a few mL/kPa), so the under-pressure is about "
      "V_m / C: it follows the free dome's volume, which the calibrated profile makes *smaller* "
      "at theta = 3 for h_f = 3 mm. The paper attributes its trend to the closed-dome mechanics "
      "(bistable 'pop-up' against suction) and to asymmetric collapse of the low-theta actuators "
      "(Fig 4f insets), neither of which an axisymmetric plate with a fixed misfit captures; the "
      "misfit itself under a sealed cavity (the channel pressure of 40 kPa rather than a fixed "
      "air volume) is not what the DIC fits measured. V0 barely matters (column 6). Nothing was "
      "tuned.")
    w("")
    g = predict(tmpl("gripper")).gripper
    gl = predict(tmpl("gripper"), tiers=("large",)).gripper
    w("## Gripper aperture")
    w("")
    w(f"Gripper template (R = 38, R_in/R = 0.5, finger length 40 mm), rigid PLA assistors "
      f"moving with the rim section: open aperture (tip to tip) {f(g['aperture_open_mm'])} mm; "
      f"closed at strain 0.2: {f(g['aperture_closed_mm'])} mm (composite, rim rotation "
      f"{f(g['rim_rotation_deg'])} deg, rim u_r {f(g['rim_u_r_mm'])} mm), "
      f"{f(gl['aperture_closed_mm'])} mm (large). Graspable object diameters (composite): "
      f"{f(g['graspable_min_mm'])}-{f(g['graspable_max_mm'])} mm. The paper shows grasping but "
      "prints no aperture to compare with.")
    w("")


def main() -> None:
    L: list[str] = []
    w = L.append
    w("# Paper reproduction: Tang & Yin's model values beside moldgen's")
    w("")
    w(f"*Generated by `docs/make_paper_reproduction.py` (moldgen {__version__}); do not edit by "
      "hand.* All values: R = 38 mm, h_s = 9 mm, h_f = 1 mm, E_f = E_s, nu = 0.49 unless "
      "stated. `thin` is the paper's thin-film model (Eq. 1-5); `composite` the same plate "
      "with the true neutral axis and both layers' stiffness (moldgen's default).")
    w("")
    w("## Summary")
    w("")
    w("| Paper's claim | Reproduces? | Why |")
    w("|---|---|---|")
    s1 = {t: predict(DesignSpec(theta=t, profile="paper-s1")) for t in PAPER_S1}
    ratio = [PAPER_S1[t] / s1[t].phi_deg_thin for t in PAPER_S1]
    w(f"| Fig S1 fits give phi = 5.02, 4.46, 3.90 deg | **No**: Eq. 2 with the printed fits "
      f"gives {', '.join(f(s1[t].phi_deg_thin) for t in PAPER_S1)} deg | paper/ours = "
      f"{', '.join(f(r, 3) for r in ratio)}, not a constant: no single unit or thickness slip "
      "explains it (see below). The ordering (phi falls as theta rises) does reproduce. |")
    w("| Fig 4d: centre dome height rises slightly from theta = 0 to 3 deg | **Partly** | with "
      "the fits mapped by r/R (moldgen) the centre height barely changes and is not monotone; "
      "read literally in mm on the 28 mm actuator it rises monotonically, but by ~30 % |")
    w("| Fig 6a: phi rises almost linearly with R_in/R, over 60 deg at 0.5 (uniform eps = 0.2) "
      "| **No** | with correct equilibrium a uniform misfit gives a stress-free spherical cap: "
      "phi does not depend on R_in at all. The printed general solution \"A r + B\" is not an "
      "equilibrium solution. |")
    w("| Fig 3d/S1 (section FE, no DIC): top-surface strain peaks at r/R 0.85, 0.70, 0.50 for "
      "theta = -1.5, 0, 1.5 deg, peak ~0.2 at 4 mL | **No** | with the default construction "
      "(paper sheet in the strain-limiting layer) the disk domes the paper's way (phi +3.0 to "
      "+3.2 deg at 4 mL) but the top face stretches only 0.03-0.04 (raw), its peak at r/R 0.73 "
      "for all three theta; without the sheet (the paper as written) the moulds dome the "
      "opposite way (phi -9.7 to -10.3 deg) and the top face barely stretches (see *Section FE* "
      "below) |")
    w("| Fig 6b (section FE): phi ~41 / ~51 deg at 30 kPa for R_in/R = 0 / 0.5 | **No** | with "
      "the default construction and the whole-curve Ogden material the disk reaches its limit "
      "point (the roof balloons) at 20.4 kPa and the annulus at 27.9 kPa, before 30 kPa; with "
      "the Smooth-On TDS modulus both reach 30 kPa, at phi 17.1 deg (disk) and 8.4 deg "
      "(annulus): the cut-out lowers phi at equal pressure, against Fig 6b's trend |")
    w("| Fig 4f: adhesion force > 10 N at 40 kPa, roughly doubling from theta = 0 to 3 deg | "
      "**Partly** | the adhesion actuator as built with the sheet reaches its limit point near "
      "19 kPa (before 40); there, moldgen's suction balance (sealed rim, isothermal air) gives "
      "15.2, 13.7, 12.0 N for theta = 0, 1.5, 3 deg: above 10 N, but falling with theta, not "
      "doubling. Without the sheet it domes the wrong way (no suction cavity, 0 N). The "
      "plate-model estimate is in *Fig 4f* below |")
    w("")

    # --- model ------------------------------------------------------------------------------
    w("## The model (derived, not copied)")
    w("")
    w("Axisymmetric linear Kirchhoff plate, same Poisson's ratio in both layers, so with the "
      "reference plane at the neutral axis membrane and bending decouple. The misfit acts as an "
      "eigen-moment M*(r) = D m(r). With psi = du_z/dr:")
    w("")
    w("- constitutive: M_r = D [psi' + nu psi/r - m], M_theta = D [psi/r + nu psi' - m]")
    w("- equilibrium (no load, Q = 0): (r M_r)' = M_theta, i.e. **psi'' + psi'/r - psi/r^2 = "
      "m'**")
    w("- solution: psi = P(r) + A r + B/r with P(r) = (1/r) int_{R_in}^r eta m(eta) d eta")
    w("- free edges M_r(R_in) = M_r(R) = 0, J = int_{R_in}^R eta m d eta: A = (1-nu)/(1+nu) "
      "J/(R^2 - R_in^2), B = J R_in^2/(R^2 - R_in^2), and the rim slope "
      "**phi = 2 J R / ((1+nu)(R^2 - R_in^2)) = R <m>/(1+nu)**, <m> the area-mean of m over "
      "the layer.")
    w("- thin film (the paper): m = 6 (1+nu) (E_f h_f)/(E_s h_s^2) eps. For the disk this is "
      "exactly Eq. 1 (tested: `test_thin_disk_reproduces_paper_eq1`).")
    w("- composite: m = M*/D with the true neutral axis; for E_f = E_s, m = 6 (1+nu) eps h_s h_f "
      "/ (h_s+h_f)^3, so composite/thin = (h_s/(h_s+h_f))^3 = "
      f"{(9 / 10) ** 3:.3f} at h_f/h_s = 1/9 and {(9 / 12) ** 3:.3f} at 3/9.")
    w("- u_z(r) = int_r^R psi (height above the rim plane), dome height = u_z(0) (disk) or "
      "u_z(R_in) (annulus), cavity volume V = int_{R_in}^R 2 pi r u_z dr (for an annulus this "
      "excludes the hole's cylinder pi R_in^2 u_z(R_in), which `predict` reports separately as "
      "`hole_cylinder_volume_ml`). phi is reported in degrees of the rim slope: in linear theory "
      "rotation = slope.")
    w("")
    w("**The printed \"A r + B\" (Eq. 4, S1) is not an equilibrium solution.** Plug a constant "
      "slope psi = B into the operator: B'' + B'/r - B/r^2 = -B/r^2, not 0. The homogeneous "
      "solutions of psi'' + psi'/r - psi/r^2 = 0 are r and 1/r "
      "(`test_homogeneous_solutions_are_Ar_plus_B_over_r`). A uniform misfit then gives "
      "psi = m r/(1+nu), a spherical cap, for every R_in: a stress-free body, from which cutting "
      "a hole changes nothing.")
    w("")

    # --- Fig S1 -----------------------------------------------------------------------------
    w("## Fig S1 / Eq. 2: doming angle of the swimmer disks")
    w("")
    w("Fits exactly as printed (r in mm at R = 38 mm; moldgen stores them as functions of r/R by "
      "multiplying the slopes by 38 mm). Paper: phi = 5.02, 4.46, 3.90 deg.")
    w("")
    w("| theta (deg) | paper phi (deg) | thin = Eq. 2 (deg) | composite (deg) | paper / thin | "
      "calibrated triangle, thin (deg) | calibrated, composite (deg) |")
    w("|---|---|---|---|---|---|---|")
    for t in PAPER_S1:
        c = predict(DesignSpec(theta=t))
        w(f"| {t:g} | {PAPER_S1[t]:.2f} | {f(s1[t].phi_deg_thin)} | "
          f"{f(s1[t].phi_deg_composite)} | {PAPER_S1[t] / s1[t].phi_deg_thin:.3f} | "
          f"{f(c.phi_deg_thin)} | {f(c.phi_deg_composite)} |")
    w("")
    w("Eq. 2 evaluated independently (scipy quad over Eq. 1 as printed, in the tests) gives the "
      "same thin values to 1e-11. Candidate slips, each applied to Eq. 2 with the printed "
      "fits; each is a pure rescaling, so each leaves the same spread in paper/candidate:")
    w("")
    w("| candidate | theta = -1.5 | 0 | 1.5 | paper/candidate | spread of that ratio |")
    w("|---|---|---|---|---|---|")
    paper = np.array([PAPER_S1[t] for t in PAPER_S1])
    for name, vals in candidates():
        r = paper / np.array(vals)
        w(f"| {name} | {f(vals[0])} | {f(vals[1])} | {f(vals[2])} | "
          f"{', '.join(f(v, 3) for v in r)} | {100 * (r.max() / r.min() - 1):.1f} % |")
    w("| **paper** | 5.02 | 4.46 | 3.90 | | |")
    w("")
    w(f"Our values are {1 / max(ratio):.2f}-{1 / min(ratio):.2f} x the paper's. Any unit or "
      "thickness slip (percent, cm, h_s + h_f, 2 h_s) multiplies all three by the same factor, "
      f"but the paper/ours ratio varies by {100 * (max(ratio) / min(ratio) - 1):.1f} % between "
      "the fits, and the paper's three values are exactly equally spaced (0.56 deg steps) while "
      "Eq. 2's are not (steps "
      f"{f(s1[-1.5].phi_deg_thin - s1[0.0].phi_deg_thin)} and "
      f"{f(s1[0.0].phi_deg_thin - s1[1.5].phi_deg_thin)} deg). h_s -> 2 h_s comes within a few "
      "per cent, but nothing in the paper suggests an 18 mm layer. **We could not identify the "
      "paper's calculation; moldgen reports Eq. 2 as printed.** What does reproduce: the "
      "ordering, phi(-1.5) > phi(0) > phi(1.5).")
    w("")

    # --- Fig 4d -----------------------------------------------------------------------------
    w("## Fig 4d: dome profiles of the adhesion actuator (Fig S3 fits)")
    w("")
    w("R = 28 mm, h_s = 9 mm, h_f = 3 mm. The S3 fits are printed in mm and cross zero at "
      "r = 38 mm (the swimmer's R), not at 28 mm, so they were measured/fitted on the R = 38 "
      "scale. moldgen maps them by r/R (slopes x 38 mm, then r = (r/R) 28 mm): the profile keeps "
      "its shape, zero at centre and rim. (Taking r in mm literally on [0, 28] would cut the "
      "fits off at 28 mm with eps ~0.1-0.18 at the rim; shown in the last column for "
      "reference.)")
    w("")
    xs = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
    w("| theta (deg) | model | " + " | ".join(f"u_z(r/R={x:g}) mm" for x in xs) +
      " | V (mL) | phi (deg) | literal-mm centre height, thin (mm) |")
    w("|---|---|" + "---|" * len(xs) + "---|---|---|")
    lit_h: dict[float, float] = {}
    for t in (0.0, 1.5, 3.0):
        spec = DesignSpec(R=28, h_s=9, h_f=3, theta=t, profile="paper-s3")
        p = predict(spec, n_points=6)
        brk, inner, outer = P.PAPER_S3[t]
        xb = min(brk * 38 / 28, 1.0)
        xlit = np.array([0.0, xb, 1.0])
        e0 = np.array([inner[0], outer[0] + outer[1] * xb * 28])
        e1 = np.array([inner[0] + inner[1] * xb * 28, outer[0] + outer[1] * 28])
        lit = predict_profile(spec, P.Profile("literal-mm", xlit, e0, e1), n_points=6)
        for model in ("thin", "composite"):
            u = getattr(p, f"u_z_mm_{model}")
            extra = f"{f(lit.dome_height_mm_thin)}" if model == "thin" else ""
            w(f"| {t:g} | {model} | " + " | ".join(f(v) for v in u) +
              f" | {f(getattr(p, f'cavity_volume_ml_{model}'))} | "
              f"{f(getattr(p, f'phi_deg_{model}'))} | {extra} |")
        lit_h[t] = lit.dome_height_mm_thin
    h = {t: predict(DesignSpec(R=28, h_s=9, h_f=3, theta=t, profile="paper-s3"))
         for t in (0.0, 1.5, 3.0)}
    ch = lambda t: 100 * (t[3.0] / t[0.0] - 1)  # noqa: E731
    slopes = [h[t].phi_deg_thin for t in h]
    w("")
    w("Centre heights (thin, r/R mapping): "
      + ", ".join(f"theta = {t:g}: {f(h[t].dome_height_mm_thin, 3)} mm" for t in h)
      + f". The paper says the centre height \"increases slightly\" from 0 to 3 deg. With the "
      f"r/R mapping it changes by {ch({t: h[t].dome_height_mm_thin for t in h}):+.1f} % (0 -> 3 "
      "deg), rising to 1.5 deg and falling again: \"slightly\" reproduces, \"increases\" only "
      "up to 1.5 deg. With the fits read literally in mm on [0, 28] mm the centre height rises "
      "monotonically, " + ", ".join(f(lit_h[t], 2) for t in lit_h)
      + f" mm ({ch(lit_h):+.0f} %): the paper's direction, but not \"slightly\"; we cannot tell "
      "which reading the paper used. Note the thin rim slopes "
      f"({min(slopes):.0f}-{max(slopes):.0f} deg) are far outside small-deflection theory, and "
      "composite/thin = (9/12)^3 = 0.42 at h_f/h_s = 1/3: the thin-film assumption does not hold "
      "for this actuator.")
    w("")

    # --- Fig 6a -----------------------------------------------------------------------------
    w("## Fig 6a: doming angle vs cut-out R_in/R (uniform eps = 0.2)")
    w("")
    c_thin = float(cf.curvature_factor_thin(9, 1, 1, 1, NU))
    w("Paper: phi increases almost linearly with R_in/R and exceeds 60 deg at R_in/R = 0.5. "
      "moldgen (correct equilibrium) beside two re-implementations of the paper's *printed* "
      "annulus formulas, labelled as such:")
    w("")
    w("| R_in/R | moldgen thin (deg) | moldgen composite (deg) | printed \"A r + B\" with free "
      "edges, thin (deg) | Eq. S1-S6 literally, thin (deg) | moldgen calibrated theta=0, "
      "composite (deg) |")
    w("|---|---|---|---|---|---|")
    lit6 = {}
    for x0 in (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7):
        p = predict(DesignSpec(rin=x0, profile="uniform", strain=0.2))
        cal = predict(DesignSpec(rin=x0, theta=0.0))
        lit6[x0] = phi_printed_S1_S6(max(x0, 1e-6), NU, 38.0, 9.0, 1.0, 0.2)
        w(f"| {x0:g} | {f(p.phi_deg_thin)} | {f(p.phi_deg_composite)} | "
          f"{f(phi_printed_Ar_plus_B(x0, NU, c_thin, 38.0, 0.2))} | "
          f"{f(lit6[x0])} | {f(cal.phi_deg_composite)} |")
    w("")
    w("- moldgen: phi = m R/(1+nu) = 6 h_f eps R/h_s^2 = "
      f"{math.degrees(6 * 1 * 0.2 * 38 / 81):.2f} deg (thin) for every R_in: the uniform "
      "misfit's spherical cap (`test_uniform_phi_independent_of_rin`).")
    w("- The printed \"A r + B\" form with the plate's free-edge conditions makes phi *fall* with "
      "R_in/R; Eq. S1-S6 taken literally (one reading: film carries the misfit, u_f = u_s - "
      f"(h_s/2) psi as printed; the sign conventions are not fully specified) makes it rise, but "
      f"to {lit6[0.5]:.0f} deg at 0.5, not over 60 deg, and it does not return Eq. 2 at "
      "R_in -> 0. Neither reproduces Fig 6a, and neither is an equilibrium solution.")
    w("- In the correct model phi = R <m>/(1+nu), with <m> = 2J/(R^2 - R_in^2) the **area-mean "
      "misfit over the layer**. A cut-out raises phi only if it raises that mean, i.e. removes "
      "area that expands less than the rest. With the calibrated triangle mapped onto the "
      "annulus (last column) the mean falls slightly, so phi falls too.")
    w("- The measured trend (Fig 6b: ~41 -> ~51 deg at 30 kPa from R_in/R = 0 to 0.5) therefore "
      "needs the annulus to expand more per unit area at the same pressure (a strain profile "
      "measured on annuli would show it), or effects outside this model: the pressure load, "
      "large deflection. moldgen does not model them; its annulus predictions use the profile "
      "you give it.")
    w("")

    # --- section FE -------------------------------------------------------------------------
    fe_doc = ROOT / "docs" / "simulate-validation.md"
    w("## Section FE (`moldgen simulate`): the paper's experiments without DIC")
    w("")
    w("The channel-resolved axisymmetric finite-strain FE of the moulded cross-section "
      "(docs/simulate.md) run at the paper's loads. Tables copied from "
      "[simulate-validation.md](simulate-validation.md), generated by "
      "`python docs/make_simulate_validation.py` (it takes ~10 min, so it is not re-run here).")
    w("")
    if fe_doc.is_file():
        text = fe_doc.read_text()
        body = text.split("\n## 1.", 1)[1].split("\n## Run times", 1)[0]
        for line in ("### 1." + body).splitlines():
            w(line.replace("## ", "### ") if line.startswith("## ") else line)
    else:
        w("(docs/simulate-validation.md is missing: run docs/make_simulate_validation.py)")
    w("")
    w("Reading of the tables (every claim refers to a row above):")
    w("")
    w("- **Doming direction.** As moulded, the channel opens on the bonded face: its floor is "
      "the strain-limiting layer poured 0.7 mm plus the 0.3 mm bond film, its roof 4 mm. "
      "Without a sheet that 1 mm floor stretches far more than the roof and the disk domes "
      "*opposite* to the paper (phi -9.7 to -10.3 deg at 4 mL) at every theta and R_in. With "
      "the default construction (a paper sheet laid in the bond film, E*t = 400 N/mm) the floor "
      "cannot stretch and every variant domes the paper's way (phi +2.4 to +3.9 deg at 4 mL in "
      "the sensitivity table).")
    w("- **Pressure level.** With the sheet, 4 mL is reached near 4.1-4.4 kPa (8.75 kPa with "
      "the Smooth-On TDS modulus), and the roof's limit point (the pressure maximum as it "
      "balloons) comes at 20.4 kPa for the disk, 27.9 kPa for the annulus. The modulus source "
      "is the assumption the pressures are most sensitive to (they scale with it: Smooth-On's "
      "TDS modulus, 2.5x the Marechal fit's, reaches 30 kPa); the sheet's stiffness (40 to 4000 "
      "N/mm) moves phi at 4 mL only between 2.88 and 3.34 deg, the roof (h_c = 6 mm, a 3 mm "
      "roof) to 3.94 deg. Nothing in the sweep both reaches 30 kPa and gives the paper's ~41 deg.")
    w("- **Cut-out.** At 30 kPa (Smooth-On TDS modulus, the one variant that gets there) the "
      "R_in/R = 0.5 annulus has a smaller phi (8.4 deg) than the disk (17.1 deg), while the "
      "paper measures a larger one.")
    w("- **Strain profile.** With the sheet, the top face's raw peak strain at 4 mL is "
      "0.032-0.043 at r/R 0.73 for theta = -1.5, 0, 1.5 (pitch-averaged 0.022-0.030 at r/R 0.76, "
      "0.76, 0.65) against the paper's ~0.2 at 0.85, 0.70, 0.50: five to nine times smaller, "
      "and its position barely follows theta. theta moves phi at 4 mL by only -0.16 deg over "
      "-1.5..1.5 deg. The paper's peak shift with theta is not reproduced.")
    w("- **Plate models on the simulated misfit.** Fed with the simulated top-surface strain "
      "(the paper's method with DIC), with the sheet the plate tiers get the sign right and "
      "overestimate phi (composite 4.6-5.5, large 3.6-4.3, fe 4.0-4.7 deg against the "
      "simulation's 3.0-3.2 deg); without the sheet all three predict phi near zero while the "
      "FE domes the other way: a top-surface strain cannot see a ballooning floor.")
    w("")
    # --- large rotation, adhesion, gripper -------------------------------------------------
    _devices(w)

    # --- verification -----------------------------------------------------------------------
    worst, n = verification()
    w("## Verification")
    w("")
    w(f"- Closed form vs the equilibrium BVP solved by `scipy.integrate.solve_bvp` "
      f"(moldgen/model/bvp.py, tol 1e-10), {n} profile/R_in cases (uniform, the five printed fits, "
      f"calibrated at three theta incl. a clamped one, a CSV table; R_in/R = 0, 0.05, 0.5, 0.9): "
      f"max relative difference on phi, dome height and volume **{worst:.1e}** (required "
      "1e-8).")
    w("- Closed form vs a 40-digit mpmath evaluation of the same integrals on random profiles, "
      "R_in/R from 0 to 1 - 1e-6: < 1e-14 relative.")
    w("- Analytic limits: uniform -> spherical cap to 1e-13 (all R_in/R up to 1 - 1e-6, nu 0-0.5); "
      "annulus -> disk as R_in -> 0; composite -> thin as h_f/h_s -> 0; the piecewise-linear "
      "closed form converges as N^-2 to a smooth profile's quadrature.")
    w("")
    w("## Validity")
    w("")
    w("Linear small-deflection plate theory; strain profiles measured at the paper's 4 mL input "
      "(peak ~0.2) and scaled linearly by `--strain`. Rim slopes above ~20 deg (most of the "
      "numbers above) are outside that range; moldgen attaches a warning to such predictions.")
    w("")
    OUT.write_text("\n".join(L))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
