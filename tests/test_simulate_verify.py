"""Verification of the section FE (moldgen.simulate) against independent solutions.

* Thick-walled tube under internal pressure, plane strain (axisymmetric section with u_z = 0):
  the small-strain Lame solution (compressible, with the FE's own bulk modulus), and the
  finite-strain incompressible closed form P = int_{r_a}^{r_b} 2 W'(I1) (lam^2 - lam^-2) dr / r,
  lam = r / sqrt(r^2 - (r_a^2 - a^2)) (Ogden, Non-linear Elastic Deformations, sec. 5.3), both
  evaluated with scipy here -- to 1 %.
* Mesh convergence: phi changes < 1 % on halving the element size (a small disk in the default
  run; the swimmer under -m slow).
* Small pressures: the response is linear (phi and volume proportional to P).
* The embedded sheet (membrane.Membrane): residual and tangent against central differences of its
  energy; a membrane-reinforced thick tube (plane strain) against the Lame solution of the two
  annuli with the membrane's jump condition; S -> 0 gives the section without a sheet.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from moldgen.simulate.fe import Model
from moldgen.simulate.newton import newton
from moldgen.simulate.material import Material
from moldgen.simulate.run import simulate
from moldgen.simulate.state import input_volume
from moldgen.spec.designspec import DesignSpec

A_IN, B_OUT, LEN = 5.0, 10.0, 1.0


def _tube(mat: Material, nr: int = 20, membrane=None):
    """The tube a <= r <= b; ``membrane = (c, S)``: a cylindrical membrane at r = c."""
    from skfem import MeshTri

    m = MeshTri.init_tensor(np.linspace(A_IN, B_OUT, nr + 1), np.linspace(0.0, LEN, 3))
    inner = m.facets_satisfying(lambda x: np.abs(x[0] - A_IN) < 1e-9)
    mem = None
    if membrane is not None:
        c, S = membrane
        nodes = np.flatnonzero(np.abs(m.p[0] - c) < 1e-9)
        # wrinkling strain 1e-3: the meridional strain is ~0 here, where eps_c = 0 would
        # switch the law's branch from one Newton iteration to the next
        mem = (nodes[np.argsort(m.p[1, nodes])], S, 1e-3)
    model = Model(m.p, m.t, mat, pressure_facets=inner, axis_fixed=False, membrane=mem)
    uz = model.ub.get_dofs().all("u^2")          # plane strain: u_z = 0
    model.D = np.unique(np.concatenate([model.D, uz]))
    model.free = np.setdiff1d(np.arange(model.nu + model.np_), model.D)
    node = int(np.argmin(np.abs(m.p[0] - A_IN) + m.p[1]))
    return model, node


def _inner_u(model, node, x):
    return float(model.nodal_displacement(x[: model.nu])[0, node])


def _closed_form_pressure(mat: Material, ua: float) -> float:
    ra = A_IN + ua
    k = ra * ra - A_IN * A_IN
    rb = math.sqrt(B_OUT ** 2 + k)
    c1, c2, c3 = mat.c

    def integrand(r):
        lam2 = r * r / (r * r - k)
        x = lam2 + 1.0 / lam2 - 2.0          # I1 - 3
        dW = c1 + 2 * c2 * x + 3 * c3 * x * x
        return 2.0 * dW * (lam2 - 1.0 / lam2) / r
    return quad(integrand, ra, rb, epsabs=1e-13, epsrel=1e-12)[0]


@pytest.mark.parametrize("mat", [Material("nh", (10.0, 0.0, 0.0), "test"),
                                 Material("yeoh", (10.269, 0.3908, 0.05), "test")],
                         ids=["neo-Hookean", "Yeoh"])
def test_tube_finite_strain_closed_form(mat):
    model, node = _tube(mat)
    x = np.zeros(model.nu + model.np_)
    checked = 0
    for P in np.arange(1.0, 11.0, 1.0):     # up to u_a / a ~ 0.5 (neo-Hookean)
        x, _, _ = newton(model, x, P, rtol=1e-10, max_iter=30)
        ua = _inner_u(model, node, x)
        # the closed form's u_a at this pressure (root of P(u_a) = P)
        ua_exact = brentq(lambda u: _closed_form_pressure(mat, u) - P, 1e-9, 50.0, xtol=1e-12)
        assert ua == pytest.approx(ua_exact, rel=0.01), P
        checked += 1
    assert checked == 10 and ua > 0.3 * A_IN * (0.5 if mat.c[1] else 1.0)


def test_tube_small_strain_lame():
    mat = Material("nh", (10.0, 0.0, 0.0), "test", bulk_ratio=20.0)   # compressible enough to matter
    model, node = _tube(mat)
    P = 1e-3
    x, _, _ = newton(model, np.zeros(model.nu + model.np_), P, rtol=1e-12, max_iter=10)
    mu, K = mat.mu0, mat.bulk
    lam_l = K - 2.0 * mu / 3.0
    Bc = P / (2 * mu * (1 / A_IN ** 2 - 1 / B_OUT ** 2))
    Ac = mu * Bc / (B_OUT ** 2 * (lam_l + mu))
    assert _inner_u(model, node, x) == pytest.approx(Ac * A_IN + Bc / A_IN, rel=0.01)


def test_follower_load_matters():
    """The same tube under a dead load (pressure on the reference area) would stay closer to
    linear; the follower result must exceed the linear extrapolation at large strain."""
    mat = Material("nh", (10.0, 0.0, 0.0), "test")
    model, node = _tube(mat)
    x = np.zeros(model.nu + model.np_)
    x, _, _ = newton(model, x, 0.01, rtol=1e-12, max_iter=10)
    lin = _inner_u(model, node, x) / 0.01
    for P in (4.0, 8.0):
        x, _, _ = newton(model, x, P, rtol=1e-10, max_iter=30)
    assert _inner_u(model, node, x) > 1.5 * lin * 8.0


SMALL = DesignSpec(R=20.0, theta=-1.5, name="small")
#: without the sheet: the solid alone (an inextensible sheet in the floor makes the response
#: geometrically nonlinear from the start -- the floor over a channel then spans it like a
#: string -- phi doubles x2.02, 2.04, 2.08 from 0.0125 kPa on)
SMALL_SOLID = DesignSpec(R=20.0, theta=-1.5, name="small", strain_limiter="none")


def test_small_pressure_linear():
    s = simulate(SMALL_SOLID, pressures=[0.05, 0.1], h=1.0)
    a, b = s.steps
    assert b.phi_deg / a.phi_deg == pytest.approx(2.0, rel=0.01)
    assert (b.channel_volume_ml - s.section.ring_volume_ml()) / (
        a.channel_volume_ml - s.section.ring_volume_ml()) == pytest.approx(2.0, rel=0.01)
    assert abs(a.phi_deg) > 1e-4


def test_channel_volume_is_the_ring_volume():
    s = simulate(SMALL, pressures=[1e-9], h=1.0)
    assert s.steps[0].channel_volume_ml == pytest.approx(s.section.ring_volume_ml(), rel=1e-9)


def test_volume_control_matches_pressure_control():
    sp = simulate(SMALL, pressures=[2.0], h=1.0)
    v = sp.steps[-1].input_volume_ml
    sv = simulate(SMALL, volumes=[v], h=1.0)
    assert sv.steps[-1].pressure_kpa == pytest.approx(2.0, rel=1e-5)
    assert sv.steps[-1].phi_deg == pytest.approx(sp.steps[-1].phi_deg, rel=1e-5)


def test_isothermal_syringe():
    # Boyle: the air of channel + syringe at atmospheric pressure compressed into the channel
    vch0, vch, P = 10.0, 12.0, 20.0
    vin = input_volume(P, vch, vch0)
    assert 101.325 * (vch0 + vin) == pytest.approx((101.325 + P) * vch, rel=1e-12)


def _phi(spec, h, P):
    return simulate(spec, pressures=[P], h=h).steps[-1].phi_deg


def test_mesh_convergence_fast():
    a, b = _phi(SMALL_SOLID, 0.75, 2.0), _phi(SMALL_SOLID, 0.375, 2.0)
    assert abs(b - a) < 0.01 * abs(b)


def test_mesh_convergence_with_sheet():
    """With the paper sheet phi converges about linearly in h (the channel corners 0.25 mm
    above the sheet): at 2 kPa 0.6262, 0.6480, 0.6535, 0.6559, 0.6576 deg at h = 1.5, 0.75,
    0.5, 0.375, 0.25 mm (measured); halving 0.75 mm changes it 1.2 %: < 2 % asserted."""
    whole = dataclasses.replace(SMALL, sheet_petals=0)
    a, b = _phi(whole, 0.75, 2.0), _phi(whole, 0.375, 2.0)
    assert 0 < b - a < 0.02 * abs(b)


def test_mesh_convergence_with_petal_sheet():
    """The default petal sheet (8 petals): at 2 kPa 0.8684 / 0.8906 deg at h = 0.75 / 0.375 mm
    (measured): halving changes it 2.5 %, from below, as the whole sheet: < 3 % asserted."""
    a, b = _phi(SMALL, 0.75, 2.0), _phi(SMALL, 0.375, 2.0)
    assert SMALL.sheet_petals == 8
    assert 0 < b - a < 0.03 * abs(b)


@pytest.mark.slow
def test_mesh_convergence_swimmer():
    spec = DesignSpec(R=38.0, theta=-1.5, n_fins=8, name="swimmer")
    a, b = _phi(spec, 0.75, 3.0), _phi(spec, 0.375, 3.0)
    assert abs(b - a) < 0.01 * abs(b)


@pytest.mark.slow
def test_tube_fine_mesh():
    mat = Material("nh", (10.0, 0.0, 0.0), "test")
    model, node = _tube(mat, nr=60)
    x = np.zeros(model.nu + model.np_)
    for P in np.arange(1.0, 13.0, 1.0):
        x, _, _ = newton(model, x, P, rtol=1e-10, max_iter=30)
    ua_exact = brentq(lambda u: _closed_form_pressure(mat, u) - 12.0, 1e-9, 50.0, xtol=1e-12)
    assert _inner_u(model, node, x) == pytest.approx(ua_exact, rel=0.005)


def test_einsum_assembly_equals_skfem_forms():
    """Model's vectorised volume terms against skfem's own form assembly of the same
    integrands, at a random (admissible) state."""
    from skfem import asm

    from moldgen.simulate import forms as fe
    from moldgen.simulate.material import material
    from moldgen.simulate.run import build_model
    from moldgen.simulate.section import mesh_section, section_from_spec

    sec = section_from_spec(SMALL_SOLID)   # continuous pressure: skfem's P1 basis
    m = build_model(sec, mesh_section(sec, 1.0), material("marechal-yeoh"))
    rng = np.random.default_rng(0)
    x = np.concatenate([0.003 * rng.standard_normal(m.nu), rng.standard_normal(m.np_)])
    F, P, A, J, cof, pq = m.state(x)
    assert J.min() > 0.5
    P5 = np.array([P[i, j] for i, j in fe._COMP])
    cof5 = np.array([cof[i, j] for i, j in fe._COMP])
    A5 = np.array([[A[i, j, k, l] for (k, l) in fe._COMP] for (i, j) in fe._COMP])
    g = J - 1 - pq / m.K
    ru, rp, Kuu, Kup, Kpp = m._volume_terms(P5, A5, cof5, g, True)
    close = lambda a, b: np.abs(a - b).max() <= 1e-10 * np.abs(b).max()  # noqa: E731
    assert close(ru, asm(fe._r_u, m.ub, P5=P5))
    assert close(rp, asm(fe._r_p, m.pb, g=g))
    assert close(Kuu.toarray(), asm(fe._k_uu, m.ub, A5=A5).toarray())
    assert close(Kup.toarray(), asm(fe._k_up, m.pb, m.ub, cof5=cof5).toarray())
    assert close(Kpp.toarray(), asm(fe._k_pp, m.pb, K=m.K).toarray())


def test_ldl_and_superlu_give_the_same_run(monkeypatch):
    """The linear solver changes rounding only: the same small run (with the sheet, volume
    control) by qdldl's LDL^T and by SuperLU's LU agrees to far below the reported accuracy."""
    qdldl = pytest.importorskip("qdldl")
    from moldgen.simulate.material import material
    from moldgen.simulate.run import build_model
    from moldgen.simulate.section import mesh_section, section_from_spec

    spec = DesignSpec(R=20.0, theta=-1.5, name="small")
    sec = section_from_spec(spec)
    model = build_model(sec, mesh_section(sec, 1.5), material("marechal-ogden2"))
    newton(model, np.zeros(model.nu + model.np_), 2.0, rtol=1e-8, max_iter=25)
    # the LDL^T held (no fall-back to SuperLU on the way)
    assert isinstance(model._ldl, qdldl.Solver) and not model._pivoting
    a = simulate(spec, volumes=[0.5, 1.0], h=1.5)
    monkeypatch.setenv("MOLDGEN_SOLVER", "superlu")
    b = simulate(spec, volumes=[0.5, 1.0], h=1.5)
    assert len(a.steps) == len(b.steps) == 2
    for x, y in zip(a.steps, b.steps):
        for k in ("pressure_kpa", "phi_deg", "channel_volume_ml", "dome_height_mm"):
            assert getattr(x, k) == pytest.approx(getattr(y, k), rel=1e-9), k


# --- the embedded sheet ----------------------------------------------------------------------
C_MEM = 7.5


def _lame_with_membrane(mat: Material, S: float, P: float, r: float) -> float:
    """u(r) of the plane-strain tube a..b under internal pressure P with a membrane of hoop
    stiffness S at r = c: u = A_i r + B_i / r in each annulus, sigma_rr = 2 (lam + mu) A -
    2 mu B / r^2; sigma_rr(a) = -P, sigma_rr(b) = 0, u continuous at c and the membrane's
    equilibrium sigma_rr(c+) - sigma_rr(c-) = N / c with N = S u(c) / c (its hoop force)."""
    mu, K = mat.mu0, mat.bulk
    lam = K - 2.0 * mu / 3.0
    a, b, c = A_IN, B_OUT, C_MEM
    M = np.array([[2 * (lam + mu), -2 * mu / a ** 2, 0, 0],
                  [0, 0, 2 * (lam + mu), -2 * mu / b ** 2],
                  [c, 1 / c, -c, -1 / c],
                  [-2 * (lam + mu) - S / c, 2 * mu / c ** 2 - S / c ** 3, 2 * (lam + mu),
                   -2 * mu / c ** 2]])
    A1, B1, A2, B2 = np.linalg.solve(M, [-P, 0.0, 0.0, 0.0])
    return A1 * r + B1 / r if r <= c else A2 * r + B2 / r


@pytest.mark.parametrize("S", [0.0, 100.0, 1000.0, 4e5])
def test_membrane_reinforced_tube_lame(S):
    """Tolerance 3e-4 on u(a) and u(c): at P = 1e-3 kPa the FE's finite-strain answer differs
    from the small-strain Lame solution by ~4e-5 (S = 0 and any S), and the split pressure
    keeps the jump of the hydrostatic stress at the membrane sharp (with a continuous pressure
    the error was 1.7e-3 at 20 elements and halved per refinement)."""
    mat = Material("nh", (10.0, 0.0, 0.0), "test", bulk_ratio=20.0)
    model, node = _tube(mat, membrane=(C_MEM, S))
    P = 1e-3
    x, _, _ = newton(model, np.zeros(model.nu + model.np_), P, rtol=1e-9, max_iter=10)
    un = model.nodal_displacement(x[: model.nu])[0]
    assert un[node] == pytest.approx(_lame_with_membrane(mat, S, P, A_IN), rel=3e-4)
    ic = int(model.membrane_nodes[0])
    uc = _lame_with_membrane(mat, S, P, C_MEM)
    assert un[ic] == pytest.approx(uc, rel=3e-4, abs=1e-6 * abs(un[node]))
    if S == 1000.0:   # the membrane matters here: u(c) > 20 % below the unreinforced tube's
        assert uc < 0.8 * _lame_with_membrane(mat, 0.0, P, C_MEM)


def test_membrane_residual_and_tangent_are_the_energy_derivatives():
    """Central differences (h = 1e-6) of the membrane energy and residual at a random state
    that stretches some edges and wrinkles others (e around +-0.05, eps_c = 0.01)."""
    from scipy.sparse import coo_matrix

    mat = Material("nh", (10.0, 0.0, 0.0), "test")
    model, _ = _tube(mat, membrane=(C_MEM, 100.0))
    mb = model.membrane
    mb.eps_c = 0.01
    rng = np.random.default_rng(1)
    u = 0.3 * rng.standard_normal(model.nu)
    _, _, es, et = mb._strains(u)
    assert (np.concatenate([es.ravel(), et.ravel()]) < -0.01).any() and (es > 0.01).any()
    full = lambda r: np.bincount(mb.dofs.ravel(), r.ravel(), model.nu)  # noqa: E731
    r, K = mb.terms(u)
    Kg = coo_matrix((K.ravel(), (mb._rows, mb._cols)), shape=(model.nu,) * 2).tocsr()
    h = 1e-6
    for _ in range(3):
        d = rng.standard_normal(model.nu)
        dE = (mb.energy(u + h * d) - mb.energy(u - h * d)) / (2 * h)
        assert full(r) @ d == pytest.approx(dE, rel=1e-6)
        dr = (full(mb.terms(u + h * d, False)[0]) - full(mb.terms(u - h * d, False)[0])) / (2 * h)
        assert np.abs(Kg @ d - dr).max() <= 1e-6 * np.abs(dr).max()
    assert np.abs(Kg - Kg.T).max() <= 1e-10 * np.abs(Kg).max()


def test_sheet_stiffness_to_zero_is_the_section_without_sheet():
    """The paper sheet with E*t -> 0 (1e-9 N/mm) against --strain-limiter none: the same
    section but for the node row at the sheet and the pressure split there, so equal within
    the mesh's discretisation error (0.5 % stated; measured 0.03 % on phi, 1e-5 on the channel
    volume)."""
    import dataclasses

    weak = dataclasses.replace(SMALL, sheet_stiffness=1e-9)
    none = dataclasses.replace(SMALL, strain_limiter="none")
    a = simulate(weak, pressures=[2.0], h=1.0).steps[-1]
    b = simulate(none, pressures=[2.0], h=1.0).steps[-1]
    assert a.phi_deg == pytest.approx(b.phi_deg, rel=5e-3)
    assert a.channel_volume_ml == pytest.approx(b.channel_volume_ml, rel=1e-3)


def test_vectorised_channel_wall_terms_equal_skfem_forms():
    """The follower-pressure load f = dV/du, its stiffness and the channel volume, evaluated
    by Model's einsum over the facet quadrature, against skfem's facet-form assembly of the
    same integrands (fe._g_ext, fe._dg_ext, fe._volume) at a random state."""
    from skfem import asm

    from moldgen.simulate import forms as fe
    from moldgen.simulate.material import material
    from moldgen.simulate.run import build_model
    from moldgen.simulate.section import mesh_section, section_from_spec

    sec = section_from_spec(SMALL)
    m = build_model(sec, mesh_section(sec, 1.0), material("marechal-yeoh"))
    u = 0.05 * np.random.default_rng(2).standard_normal(m.nu)
    uf = m.fb.interpolate(u)
    f, kf = m._facet_terms(u, 1.0, True)
    assert np.abs(f + asm(fe._g_ext, m.fb, u=uf)).max() <= 1e-12 * np.abs(f).max()
    from scipy.sparse import coo_matrix
    K = coo_matrix((kf.ravel(), (m._fac["rows"], m._fac["cols"])), shape=(m.nu,) * 2).toarray()
    ref = asm(fe._dg_ext, m.fb, u=uf).toarray()
    assert np.abs(K - ref).max() <= 1e-12 * np.abs(ref).max()
    assert m.channel_volume(u) == pytest.approx(float(asm(fe._volume, m.fb, u=uf)), rel=1e-12)


# --- past the limit point (issue 17 item 2) ---------------------------------------------------
@pytest.fixture(scope="module")
def neo_wide():
    """Marechal's neo-Hookean fit, whose channel inflation has a pressure maximum, with a
    fitted range taken to 300 % strain so that the run goes past it (``max_stretch``: the
    attribute the stop criterion reads)."""
    import dataclasses

    from moldgen.simulate.material import material

    @dataclasses.dataclass(frozen=True)
    class Wide(Material):
        max_stretch: float = 4.0

    m = material("marechal-neohookean")
    return Wide(m.name, m.c, m.source, m.bulk_ratio)


SWIMMER_SOLID = DesignSpec(R=38.0, theta=-1.5, n_fins=8, name="swimmer", strain_limiter="none")


@pytest.fixture(scope="module")
def neo_wide_volume_run(neo_wide):
    """The unreinforced swimmer injected to 90 mL with ``neo_wide`` (run once for the two tests
    below)."""
    return simulate(SWIMMER_SOLID, volumes=list(range(0, 100, 10)), material=neo_wide, h=1.5)


def test_volume_control_passes_the_pressure_maximum(neo_wide_volume_run):
    s = neo_wide_volume_run
    lp = s.limit_point
    assert lp is not None and lp["face"] == "bottom"
    P = [st.pressure_kpa for st in s.steps]
    V = [st.input_volume_ml for st in s.steps]
    k = int(np.argmax(P))
    assert 0 < k < len(P) - 1                       # a maximum inside the run, passed
    assert P[-1] < P[k] <= lp["pressure_kpa"] < 1.01 * P[k]
    assert V[k - 1] < lp["input_volume_ml"] < V[k + 1]
    assert lp["minimum"]["pressure_kpa"] == pytest.approx(min(P[k:]), rel=1e-9)
    # it ends where a face passes the end of the material's fitted range, and says so
    assert s.stopped.startswith("ballooning: the bottom face") and "fitted range" in s.stopped
    assert max(s.steps[-1].strain_bottom[1]) > 2.0


def test_pressure_control_stops_at_the_limit_point(neo_wide, neo_wide_volume_run):
    s = simulate(SWIMMER_SOLID, pressures=[0, 4, 8, 12], material=neo_wide, h=1.5)
    assert s.stopped.startswith("limit point")
    v = neo_wide_volume_run
    assert s.limit_point["pressure_kpa"] == pytest.approx(v.limit_point["pressure_kpa"],
                                                          rel=0.01)
    assert s.limit_point["face"] == "bottom"


def test_volume_control_stops_before_an_unresolved_state():
    """Past its limit point a ballooning floor thins until its elements' chords cross (or it
    meets another skin): the run stops there and says so, and the last state it reports is
    still a simple (resolved) section -- checked by a brute-force segment test."""
    from test_simulate_crossing import _brute

    spec = DesignSpec(R=20.0, theta=-1.5, name="small", strain_limiter="none")
    s = simulate(spec, volumes=list(range(0, 44, 4)), h=1.5)
    assert s.limit_point is not None
    assert s.steps[-1].input_volume_ml > s.limit_point["input_volume_ml"]
    assert s.stopped.startswith("unresolved: the deformed section's boundary crosses itself")
    assert "--mesh-size" in s.stopped
    assert _brute(s.steps[-1].outline) == 0


def test_table_says_when_the_volumes_end_before_a_maximum():
    """A volume run whose pressure still rises at its last volume has no limit point, and the
    table says so; a pressure run (which stops at a maximum itself) never prints that line."""
    from moldgen.simulate.output import table

    v = simulate(SWIMMER_SOLID, volumes=[2.0, 4.0], h=1.5)
    assert v.limit_point is None and v.steps[-1].pressure_kpa > v.steps[-2].pressure_kpa
    assert "limit point: none within the requested volumes" in table(v)
    p = simulate(SWIMMER_SOLID, pressures=[1.0, 2.0], h=1.5)
    assert "none within the requested volumes" not in table(p)


@pytest.mark.slow
def test_volume_control_finds_the_snap_through():
    """The swimmer without its sheet (the whole-curve material): past the limit point the
    rings' floors share the air unevenly until the path's input volume folds back -- the
    two-balloon instability -- which the arc-length continuation detects (issue 17 item 2)."""
    s = simulate(SWIMMER_SOLID, volumes=list(range(0, 210, 10)))
    lp = s.limit_point
    assert lp is not None and lp["face"] == "bottom"
    assert len(s.snaps) == 1
    snap = s.snaps[0]
    last = s.steps[-1]
    # the snap starts from the last state reported, past the limit point, and the path it
    # follows from there loses volume first (the fold)
    assert snap["input_volume_ml"] == pytest.approx(last.input_volume_ml, rel=1e-9)
    assert snap["from"]["pressure_kpa"] == pytest.approx(last.pressure_kpa, rel=1e-12)
    assert snap["input_volume_ml"] > lp["input_volume_ml"]
    assert snap["path_volume_min_ml"] < snap["input_volume_ml"]
    assert s.stopped.startswith("snap-through at V_in")
    P = [st.pressure_kpa for st in s.steps]
    assert max(P) <= lp["pressure_kpa"] and P[-1] < max(P)


# --- the as-built verdict: one continuation ----------------------------------------------------
def test_as_built_one_continuation_equals_the_separate_runs():
    """as_built's single run (volume control to 4 mL, then pressure control) gives the states
    of the two separate runs it replaced (simulate to 4 mL; simulate to the working
    pressure) -- the same equilibria, to the Newton tolerance (1e-6 asserted)."""
    from moldgen.simulate.verdict import as_built

    spec = DesignSpec(R=20.0, theta=-1.5, name="small")
    v = as_built(spec, working_pressure_kpa=15.0, h=1.5, stability=False)
    a = simulate(spec, volumes=[4.0], h=1.5).steps[-1]
    b = simulate(spec, pressures=[15.0], h=1.5).steps[-1]
    p4, pw = v.point("4 mL"), v.point("working")
    for got, ref in ((p4, a), (pw, b)):
        for k in ("pressure_kpa", "input_volume_ml", "phi_deg", "dome_height_mm",
                  "cavity_volume_ml"):
            assert getattr(got, k) == pytest.approx(getattr(ref, k), rel=1e-6), k
    assert pw.pressure_kpa == 15.0 and v.convex_face == "top"
