"""The silicone materials of moldgen.simulate: the stored constants are the fits of the shipped
curve, the fits are stable, the stress/tangent are the derivatives of the energy, the 3-D code
reproduces the homogeneous closed forms, and material.toml round-trips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from moldgen import constants as C
from moldgen.errors import SpecError
from moldgen.simulate.fit import FAMILIES, band_errors, fit, fit_constrained
from moldgen.simulate.constitutive_axi import AXI_COMP
from moldgen.simulate.hyperelastic import Material
from moldgen.simulate.material import (DEFAULT_MATERIAL, ECOFLEX_0050_FITS, ECOFLEX_0050_NH_MU_KPA,
                                       ECOFLEX_0050_YEOH_KPA, MATERIALS, load_material, material,
                                       stress_tangent)
from moldgen.simulate.material_file import to_toml

DATA = Path(__file__).parent / "data" / "ecoflex_0050_uniaxial.csv"


def _data(max_strain=None, positive=False):
    d = np.genfromtxt(DATA, delimiter=";", skip_header=18)
    e, s = d[:, 3], d[:, 4] * 1000.0
    keep = np.ones(len(e), bool) if max_strain is None else e <= max_strain + 1e-9
    if positive:
        keep &= s > 0
    return 1.0 + e[keep], s[keep]


def test_the_shipped_curve_runs_to_failure():
    lam, s = _data()
    assert len(lam) == 721 and lam[-1] == pytest.approx(17.40909)   # 1641 % strain
    assert np.all(np.diff(lam) > 0) and np.all(np.diff(s) >= 0)   # monotone loading
    d = np.genfromtxt(DATA, delimiter=";", skip_header=18)
    # the true-stress column is the engineering one times the stretch (incompressible)
    k = d[:, 4] > 0.001
    assert np.allclose(d[k, 2], d[k, 4] * (1 + d[k, 3]), rtol=2e-3)


# --- the 0.1.x constants (0-100 % strain) ---------------------------------------------------
def test_legacy_yeoh_is_the_fit_of_the_first_100_percent():
    lam, s = _data(1.0)
    assert len(lam) == 43 and lam[-1] == pytest.approx(2.0)
    from scipy.optimize import nnls

    x = lam * lam + 2 / lam - 3
    g = 2 * (lam - lam ** -2)
    c, _ = nnls(np.column_stack([g, 2 * g * x, 3 * g * x * x]), s)   # absolute least squares
    assert tuple(c) == pytest.approx(ECOFLEX_0050_YEOH_KPA, rel=1e-3, abs=1e-9)
    m = MATERIALS["marechal-yeoh"]
    assert m.max_stretch == 2.0 and m.label == "Yeoh"
    rms = float(np.sqrt(np.mean((m.uniaxial_nominal_stress(lam) - s) ** 2)))
    assert rms < 0.05 * s.max()         # 0.69 kPa of 41 kPa


def test_legacy_neo_hookean_is_the_fit_of_the_first_100_percent():
    lam, s = _data(1.0)
    g = lam - lam ** -2
    assert float(g @ s / (g @ g)) == pytest.approx(ECOFLEX_0050_NH_MU_KPA, rel=1e-3)


def test_smooth_on_material_reproduces_the_tds_100_percent_modulus():
    assert MATERIALS["smooth-on-tds"].uniaxial_nominal_stress(2.0) == pytest.approx(
        C.ECOFLEX_0050_E_KPA, rel=1e-12)


# --- the fits over the whole curve ----------------------------------------------------------
@pytest.mark.parametrize("name", list(ECOFLEX_0050_FITS))
def test_stored_full_curve_fits_are_the_fits_of_the_data(name):
    lam, s = _data(positive=True)
    stored = MATERIALS[name]
    family = {"marechal-ogden2": "ogden2", "marechal-yeoh-full": "yeoh",
              "marechal-gent": "gent", "marechal-neohookean-full": "neo-hookean"}[name]
    f = fit(family, lam, s)
    assert f.material.model == stored.model
    assert f.material.c == pytest.approx(stored.c, rel=1e-4)
    assert f.material.shape == pytest.approx(stored.shape, rel=1e-4)
    assert stored.max_stretch == pytest.approx(lam.max())
    assert f.stable and stored.stability()["stable"]


def test_the_default_is_the_best_stable_fit_over_the_whole_curve():
    lam, s = _data(positive=True)
    fits = {fam: fit(fam, lam, s) for fam in ("neo-hookean", "yeoh", "gent", "ogden2")}
    stable = {k: f for k, f in fits.items() if f.stable}
    best = min(stable, key=lambda k: stable[k].rms_rel)
    assert best == "ogden2" and MATERIALS[DEFAULT_MATERIAL].model == "ogden"
    assert MATERIALS[DEFAULT_MATERIAL].c == pytest.approx(fits[best].material.c, rel=1e-4)
    # and it is good over every strain band of the curve (beyond the toe at < 15 %)
    for b in band_errors(MATERIALS[DEFAULT_MATERIAL], lam, s, [(0.15, 1), (1, 3), (3, 6),
                                                              (6, 10), (10, 17)]):
        assert b["rms_rel_percent"] < 5.0, b


def test_ogden3_reduces_to_ogden2_on_this_curve():
    lam, s = _data(positive=True)
    f = fit("ogden3", lam, s)
    assert len(f.material.c) == 2 and "2" in f.notes[0]


def test_unconstrained_whole_range_yeoh_is_unstable_beyond_the_data():
    """The brief's point: a free C30 comes out negative, so the energy loses convexity in I1
    (d2W/dI1^2 = 2 C20 + 6 C30 x < 0) -- the constrained fit drops C30 instead."""
    lam, s = _data(positive=True)
    x = lam * lam + 2 / lam - 3
    g = 2 * (lam - lam ** -2)
    X = np.column_stack([g, 2 * g * x, 3 * g * x * x]) / s[:, None]
    c = np.linalg.lstsq(X, np.ones_like(s), rcond=None)[0]
    assert c[2] < 0
    free = Material("free", tuple(c), "test", max_stretch=float(lam.max()))
    assert not free.stability()["stable_beyond"]
    assert "C30 at its stability bound" in fit("yeoh", lam, s).notes[0]


def test_stability_check_finds_a_known_instability():
    # Yeoh with C20 < 0: the uniaxial nominal stress 2 (1 - 0.1 x)(l - l^-2) peaks where its
    # hand-derived derivative vanishes (a root found here by brentq, independent of the check)
    from scipy.optimize import brentq

    m = Material("soft", (1.0, -0.05, 0.0), "test", max_stretch=5.0)
    st = m.stability()
    assert not st["stable"]

    def dP(l):
        x, dx = l * l + 2 / l - 3, 2 * l - 2 / l ** 2
        return 2 * (-0.1 * dx * (l - l ** -2) + (1 - 0.1 * x) * (1 + 2 / l ** 3))

    peak = brentq(dP, 1.5, 4.0)
    assert st["uniaxial"]["first_unstable_stretch"] == pytest.approx(peak, rel=0.01)
    # Gent: stable until its chains lock at I1 - 3 = Jm, never beyond
    gent = Material("g", (20.0,), "test", model="gent", shape=(50.0,), max_stretch=5.0)
    st = gent.stability(beyond=3.0)
    assert st["stable"] and not st["stable_beyond"]
    lock = st["uniaxial"]["first_unstable_stretch"]
    assert lock ** 2 + 2 / lock - 3 == pytest.approx(50.0, rel=0.02)


# --- stress and tangent ---------------------------------------------------------------------
MATS = [Material("yeoh", (10.0, 0.4, 0.1), "test"),
        Material("neo", (10.0,), "test"),
        Material("gent", (20.0,), "test", model="gent", shape=(50.0,)),
        Material("ogden2", (14.9, 1.26), "test", model="ogden", shape=(2.285, 3.469)),
        Material("ogden3", (5.0, -1.0, 0.5), "test", model="ogden", shape=(2.0, -2.0, 6.0))]


def _energy(m, F, p):
    """W of the isochoric part by the eigenvalues of Cbar (independent of the stress code)."""
    J = np.linalg.det(np.moveaxis(F, (0, 1), (-2, -1)))
    Fb = J ** (-1 / 3) * F
    ev = np.linalg.eigvalsh(np.einsum("ki...,kj...->...ij", Fb, Fb))
    x = ev.sum(-1) - 3
    if m.model == "ogden":
        W = sum(mu / a * ((ev ** (a / 2)).sum(-1) - 3) for mu, a in zip(m.c, m.shape))
    elif m.model == "yeoh":
        W = sum(c * x ** (i + 1) for i, c in enumerate(m.c))
    else:
        W = -m.c[0] * m.shape[0] / 2 * np.log(1 - x / m.shape[0])
    return W + p * (J - 1)


def _states(kind, rng, n=6):
    if kind == "random":
        return np.eye(3)[:, :, None] + 0.15 * rng.standard_normal((3, 3, n))
    if kind == "identity":
        return np.repeat(np.eye(3)[:, :, None], n, axis=2)
    if kind == "near-identity":       # all three eigenvalues within 1e-5: the coincident limit
        return np.eye(3)[:, :, None] + 1e-5 * rng.standard_normal((3, 3, n))
    F = np.zeros((3, 3, n))           # axisymmetric with two equal stretches
    F[0, 0], F[1, 1], F[2, 2] = 1.2, 1 / 1.44, 1.2
    return F


@pytest.mark.parametrize("kind", ["random", "identity", "near-identity", "two-equal"])
@pytest.mark.parametrize("m", MATS, ids=[m.name for m in MATS])
def test_stress_and_tangent_are_derivatives(m, kind):
    rng = np.random.default_rng(3)
    F = _states(kind, rng)
    p = rng.random(F.shape[-1])
    P, A, J, cof = m.stress_tangent(F, m.c, p)
    d = 1e-6 * rng.standard_normal(F.shape)
    dW = (_energy(m, F + d, p) - _energy(m, F - d, p)) / 2
    assert np.allclose(dW, np.einsum("ij...,ij...->...", P, d), rtol=1e-6, atol=1e-13)
    dP = (m.stress_tangent(F + d, m.c, p)[0] - m.stress_tangent(F - d, m.c, p)[0]) / 2
    err = np.abs(dP - np.einsum("ijkl...,kl...->ij...", A, d)).max() / np.abs(dP).max()
    assert err < 1e-7, err
    # the tangent has the major symmetry of a hyperelastic law
    assert np.allclose(A, np.einsum("ijkl...->klij...", A), atol=1e-9 * np.abs(A).max())


def _axi_states(kind, rng, n=40):
    """Axisymmetric F5 = (F_rr, F_rz, F_zr, F_zz, F_tt): random ones, the identity, near it
    (the coincident limit), and in-plane stretches equal to each other or to the hoop one."""
    if kind == "random":
        F5 = np.array([1.0, 0.0, 0.0, 1.0, 1.0])[:, None] + 0.3 * rng.standard_normal((5, n))
        F5[4] = np.abs(F5[4]) + 0.2
        F5[[0, 3]] = np.abs(F5[[0, 3]]) + 0.2     # det of the in-plane block > 0 mostly
        return F5[:, (F5[0] * F5[3] - F5[1] * F5[2]) > 0.05]
    if kind == "identity":
        return np.repeat(np.array([1.0, 0.0, 0.0, 1.0, 1.0])[:, None], n, axis=1)
    if kind == "near-identity":
        return np.array([1.0, 0.0, 0.0, 1.0, 1.0])[:, None] + 1e-5 * rng.standard_normal((5, n))
    F5 = np.zeros((5, 2))             # two equal stretches: in-plane pair, in-plane and hoop
    F5[:, 0] = (1.3, 0.0, 0.0, 1.3, 1 / 1.69)
    F5[:, 1] = (1.2, 0.0, 0.0, 1 / 1.44, 1.2)
    return F5


def _full(F5):
    F = np.zeros((3, 3) + F5.shape[1:])
    for k, (i, j) in enumerate(AXI_COMP):
        F[i, j] = F5[k]
    return F


def _comp5(P, A):
    return (np.array([P[i, j] for i, j in AXI_COMP]),
            np.array([[A[i, j, k, l] for k, l in AXI_COMP] for i, j in AXI_COMP]))


@pytest.mark.parametrize("kind", ["random", "identity", "near-identity", "two-equal"])
@pytest.mark.parametrize("m", MATS, ids=[m.name for m in MATS])
def test_axisymmetric_path_equals_the_general_one_and_its_derivatives(m, kind):
    """The closed-form axisymmetric stress/tangent (the FE's path) against the general 3x3 one
    (np.linalg.eigh for Ogden) at the same F, and against central differences of itself and
    of the energy (independent: eigenvalues of Cbar)."""
    rng = np.random.default_rng(11)
    F5 = _axi_states(kind, rng)
    n = F5.shape[1]
    p = rng.standard_normal(n)
    P5, A5, J5, cof5 = m.stress_tangent_axi(F5, m.c, p)
    P, A, J, cof = m.stress_tangent(_full(F5), m.c, p)
    Pg, Ag = _comp5(P, A)
    # away from coincident eigenvalues both paths are exact: rounding only; at or near them
    # both take the coincident limit of the divided difference (its O(gap) error, ~1e-8)
    tol = 1e-12 if kind in ("random", "identity") else 1e-7
    assert np.abs(P5 - Pg).max() <= 1e-12 * np.abs(Pg).max()
    assert np.abs(A5 - Ag).max() <= tol * np.abs(Ag).max()
    assert np.abs(J5 - J).max() <= 1e-14 and np.abs(cof5 - _comp5(cof, A)[0]).max() <= 1e-14
    d = 1e-6 * rng.standard_normal(F5.shape)
    dW = (_energy(m, _full(F5 + d), p) - _energy(m, _full(F5 - d), p)) / 2
    assert np.allclose(dW, np.einsum("a...,a...->...", P5, d), rtol=1e-6, atol=1e-13)
    dP = (m.stress_tangent_axi(F5 + d, m.c, p)[0] - m.stress_tangent_axi(F5 - d, m.c, p)[0]) / 2
    err = np.abs(dP - np.einsum("ab...,b...->a...", A5, d)).max() / np.abs(dP).max()
    assert err < 1e-7, err
    assert np.abs(A5 - np.swapaxes(A5, 0, 1)).max() <= 1e-12 * np.abs(A5).max()  # major symmetry


def test_axisymmetric_path_rejects_an_inverted_element():
    """J <= 0 gives a non-finite stress (Newton rejects the state), as the general path does."""
    F5 = np.array([[1.0, 1.0], [0.0, 0.0], [0.0, 0.0], [1.0, -0.5], [1.0, 1.0]])
    for m in MATS:
        with np.errstate(all="ignore"):
            P5 = m.stress_tangent_axi(F5, m.c, 0.0)[0]
            P = m.stress_tangent(_full(F5), m.c, 0.0)[0]
        assert np.all(np.isfinite(P5[:, 0])) and not np.all(np.isfinite(P5[:, 1])), m.name
        assert not np.all(np.isfinite(P[..., 1])), m.name


@pytest.mark.parametrize("m", MATS, ids=[m.name for m in MATS])
@pytest.mark.parametrize("mode", ["uniaxial", "equibiaxial", "planar"])
def test_3d_stress_reproduces_the_homogeneous_closed_forms(m, mode):
    """Incompressible homogeneous states through the general 3-D code: the pressure p follows
    from the traction-free direction(s), and P11 must equal the closed-form nominal stress."""
    lam = np.array([1.3, 2.0, 3.5])
    l2 = {"uniaxial": lam ** -0.5, "equibiaxial": lam, "planar": np.ones_like(lam)}[mode]
    l3 = 1 / (lam * l2)
    F = np.zeros((3, 3, 3))
    F[0, 0], F[1, 1], F[2, 2] = lam, l2, l3
    Pd = m.stress_tangent(F, m.c, 0.0)[0]
    # traction-free direction 3: P33 = Pd33 + p cof33 = 0 (cof33 = J / l3 = 1 / l3)
    p = -Pd[2, 2] * l3
    P11 = Pd[0, 0] + p / lam
    assert P11 == pytest.approx(m.nominal_stress(mode, lam), rel=1e-9)


def test_legacy_function_equals_the_yeoh_material():
    rng = np.random.default_rng(5)
    F = _states("random", rng)
    c = (10.269, 0.3908, 0.0)
    a = stress_tangent(F, c, 0.3)
    b = Material("m", c, "t").stress_tangent(F, c, 0.3)
    for u, v in zip(a, b):
        assert np.array_equal(u, v)


def test_per_element_moduli_broadcast_like_scalars():
    rng = np.random.default_rng(7)
    F = np.eye(3)[:, :, None, None] + 0.1 * rng.standard_normal((3, 3, 4, 6))
    m = MATS[3]
    scale = np.array([1.0, 2.0, 0.5, 3.0])[:, None]
    P = m.stress_tangent(F, tuple(c * scale for c in m.c), 0.0)[0]
    for e in range(4):
        Pe = m.stress_tangent(F[:, :, e], tuple(c * scale[e, 0] for c in m.c), 0.0)[0]
        assert np.allclose(P[:, :, e], Pe, rtol=1e-12, atol=1e-14)


# --- names and files ------------------------------------------------------------------------
def test_unknown_material_is_a_spec_error():
    with pytest.raises(SpecError, match="--material"):
        material("ecoflex-99")


@pytest.mark.parametrize("name", list(MATERIALS))
def test_material_toml_round_trips(tmp_path, name):
    m = MATERIALS[name]
    path = tmp_path / "material.toml"
    path.write_text(to_toml(m, {"note": "x", "points": 3}))
    back = load_material(str(path))
    assert back == m


@pytest.mark.parametrize("text, what", [
    ("[material]\nmodel = 'mooney'\n[material.constants]\nC10 = 1.0\n", "model"),
    ("[material]\nmodel = 'yeoh'\n", "constants"),
    ("[material]\nmodel = 'yeoh'\nunits = 'MPa'\n[material.constants]\nC10 = 1.0\n", "units"),
    ("[material]\nmodel = 'gent'\n[material.constants]\nmu = 1.0\n", "constants"),
    ("[material]\nmodel = 'ogden'\n[material.constants]\nmu1 = 1.0\nalpha2 = 2.0\n",
     "constants"),
    ("[material]\nmodel = 'yeoh'\nmax_stretch = 0.5\n[material.constants]\nC10 = 1.0\n",
     "max_stretch"),
    ("[material]\nmodel = 'yeoh'\n[material.constants]\nC10 = 'a'\n", "C10"),
    ("[material]\nmodel = 'ogden'\n[material.constants]\nmu1 = -1.0\nalpha1 = 2.0\n", "mu0"),
    ("[material]\nmodel = 'yeoh'\ncolour = 1\n[material.constants]\nC10 = 1.0\n", "key"),
    ("model = yeoh\n", "TOML"),
    ("[design]\nR = 3\n", "[material]"),
])
def test_bad_material_file_is_one_spec_error(tmp_path, text, what):
    path = tmp_path / "m.toml"
    path.write_text(text)
    with pytest.raises(SpecError, match="--material") as exc:
        load_material(str(path))
    assert what in str(exc.value) and "\n" not in str(exc.value)


def test_every_family_is_fitted_and_recovers_its_own_law():
    """Data generated by each family's closed form are fitted back to the same constants."""
    lam = np.linspace(1.05, 6.0, 60)
    truth = {"neo-hookean": Material("t", (12.0,), "t"),
             "yeoh": Material("t", (10.0, 0.2, 0.004), "t"),
             "gent": Material("t", (25.0,), "t", model="gent", shape=(80.0,)),
             "ogden2": Material("t", (12.0, 0.5), "t", model="ogden", shape=(1.8, 5.0))}
    for fam, m in truth.items():
        f = fit(fam, lam, m.uniaxial_nominal_stress(lam))
        assert f.material.c == pytest.approx(m.c, rel=1e-5), fam
        assert f.material.shape == pytest.approx(m.shape, rel=1e-5), fam
        assert f.rms_rel < 1e-8
    assert set(truth) <= set(FAMILIES)


def test_short_data_fall_back_to_fewer_constants():
    """Neo-Hookean data to 50 % strain cannot constrain the Yeoh C20, C30 or a second Ogden
    term: the fit says so and drops them."""
    rng = np.random.default_rng(11)
    lam = np.linspace(1.02, 1.5, 25)
    s = 30.0 * (lam - lam ** -2) * (1 + 0.02 * rng.standard_normal(len(lam)))
    f = fit_constrained("yeoh", lam, s)
    assert len(f.material.c) == 1 and f.notes
    g = fit_constrained("ogden2", lam, s)
    assert len(g.material.c) == 1 and not g.unconstrained() and "1" in g.notes[-1]
    assert g.mu0_kpa == pytest.approx(30.0, rel=0.03)


# --- in the section FE ----------------------------------------------------------------------
def _yeoh_0_1(F, c, p):
    """The 0.1.x stress/tangent (moldgen/simulate/material.py at 7c441e0), verbatim."""
    a = np.moveaxis(F, (0, 1), (-2, -1))
    J = np.linalg.det(a)
    Finv = np.moveaxis(np.linalg.inv(a), (-2, -1), (0, 1))
    FiT = np.swapaxes(Finv, 0, 1)
    I1 = np.einsum("ij...,ij...->...", F, F)
    Jm23 = J ** (-2.0 / 3.0)
    x = Jm23 * I1 - 3.0
    c1, c2, c3 = c
    dW = c1 + 2.0 * c2 * x + 3.0 * c3 * x * x
    d2W = 2.0 * c2 + 6.0 * c3 * x
    G = Jm23 * (2.0 * F - (2.0 / 3.0) * I1 * FiT)
    dd = np.einsum("ik,jl->ijkl", np.eye(3), np.eye(3)).reshape((3, 3, 3, 3) + (1,) * (F.ndim - 2))
    dG = (-(2.0 / 3.0) * np.einsum("ij...,kl...->ijkl...", G, FiT)
          + Jm23 * (2.0 * dd - (4.0 / 3.0) * np.einsum("ij...,kl...->ijkl...", FiT, F)
                    + (2.0 / 3.0) * I1 * np.einsum("il...,kj...->ijkl...", FiT, FiT)))
    cof = J * FiT
    dcof = J * (np.einsum("ij...,kl...->ijkl...", FiT, FiT)
                - np.einsum("il...,kj...->ijkl...", FiT, FiT))
    P = dW * G + p * cof
    A = d2W * np.einsum("ij...,kl...->ijkl...", G, G) + dW * dG + p * dcof
    return P, A, J, cof


def _small_run(mat, volumes=(0.5, 1.0)):
    from moldgen.simulate.run import simulate
    from moldgen.spec.designspec import DesignSpec

    # the paper's construction: its 1 mm floor stretches ~10 % by 1 mL (with the sheet, ~3 %)
    return simulate(DesignSpec(R=20, strain_limiter="none"), volumes=list(volumes), h=1.5,
                    material=mat)


def test_the_0_1_default_still_reproduces(monkeypatch):
    """--material marechal-yeoh runs the 0.1.x law: the same simulation with the 0.1.x
    stress function patched in gives the same numbers (and the 0.1.x 100 % stop)."""
    new = _small_run("marechal-yeoh")
    def via_0_1(self, F5, c, p):     # the FE's axisymmetric path, through the 0.1.x code
        P, A, J, cof = _yeoh_0_1(_full(F5), c, p)
        P5, A5 = _comp5(P, A)
        return P5, A5, J, _comp5(cof, A)[0]

    monkeypatch.setattr(Material, "stress_tangent_axi", via_0_1)
    old = _small_run("marechal-yeoh")
    assert len(new.steps) == len(old.steps) == 2
    for a, b in zip(new.steps, old.steps):
        for k in ("pressure_kpa", "phi_deg", "channel_volume_ml", "max_stretch"):
            assert getattr(a, k) == pytest.approx(getattr(b, k), rel=1e-10), k
        assert a.strain_top[1] == pytest.approx(b.strain_top[1], rel=1e-9, abs=1e-12)
    assert new.material.max_stretch == 2.0
    assert new.to_dict()["material"]["fitted_range"]["max_strain_percent"] == 100.0


def test_the_run_stops_at_the_end_of_the_materials_fitted_range():
    short = Material("short", MATERIALS["marechal-ogden2"].c, "test", model="ogden",
                     shape=MATERIALS["marechal-ogden2"].shape, max_stretch=1.1)
    sim = _small_run(short, volumes=(0.5, 1.0, 1.5))
    assert sim.stopped and "ballooning" in sim.stopped and "limit 10 %" in sim.stopped
    assert max(sim.steps[-1].strain_top[1] + sim.steps[-1].strain_bottom[1]) > 0.1
    assert all(max(s.strain_top[1] + s.strain_bottom[1]) <= 0.1 for s in sim.steps[:-1])
    assert sim.to_dict()["material"]["fitted_range"]["max_stretch"] == 1.1
    # the default material's range is the whole curve: the same loads do not stop it
    full = _small_run(DEFAULT_MATERIAL, volumes=(0.5, 1.0, 1.5))
    assert full.stopped is None and full.material.max_stretch == pytest.approx(17.40909)


@pytest.mark.parametrize("m", MATS, ids=[m.name for m in MATS])
def test_an_inverted_element_is_not_a_state(m):
    """det F < 0 must not pass as a state (Ogden works on C = F^T F, which cannot see it)."""
    F = np.repeat(np.diag([1.1, 0.9, -1.0])[:, :, None], 2, axis=2)
    with np.errstate(all="ignore"):
        P = m.stress_tangent(F, m.c, 0.0)[0]
    assert not np.all(np.isfinite(P))
