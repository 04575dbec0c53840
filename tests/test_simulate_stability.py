"""The harmonic (Fourier) tangent of moldgen.simulate.stability against independent
computations: the axisymmetric tangent (n = 0), the rigid modes of n = 1, and the second
variation of a 3-D energy evaluated at the quadrature points (Ogden energy, membrane energy of
the principal stretches, enclosed volume by the cross product of the deformed tangents)
around the circumference."""

from __future__ import annotations

import numpy as np
import pytest

from moldgen.simulate.newton import newton
from moldgen.simulate.material import load_material
from moldgen.simulate.run import build_model
from moldgen.simulate.section import mesh_section, section_from_spec
from moldgen.simulate.stability import Harmonic, inertia
from moldgen.spec.designspec import load_template


@pytest.fixture(scope="module")
def state():
    """The swimmer (a whole paper sheet) at 3 kPa on a coarse mesh: (model, mesh, x, P)."""
    spec = load_template("swimmer", sheet_petals=0)
    sec = section_from_spec(spec)
    msh = mesh_section(sec, 2.0)
    m = build_model(sec, msh, load_material("marechal-ogden2"))
    x = np.zeros(m.nu + m.np_)
    for P in (1.0, 2.0, 3.0):
        x, _, _ = newton(m, x, P, rtol=1e-10, max_iter=25)
    return m, msh, x, 3.0


def test_n0_reproduces_the_axisymmetric_tangent(state):
    m, _, x, P = state
    m.mip_start()
    _, _, cache = m.residual_and_state(x, P)
    K_axi = m.tangent(cache)
    H = Harmonic(m)
    K0 = H.matrix(x, P, 0, free=False)
    idx = np.concatenate([np.arange(m.nu), H.nu3 + np.arange(m.np_)])
    K = K0[idx][:, idx][m.free][:, m.free]
    assert abs(K - K_axi).max() <= 1e-12 * abs(K_axi).max()
    th = np.arange(m.nu, H.nu3)          # u_theta decoupled at n = 0
    assert abs(K0[th][:, idx]).max() == 0.0


def test_n1_rigid_modes_are_zero_modes(state):
    """Translation and tilt of the pressurised, prestressed body (with the sheet and the
    follower pressure): K_1 v = 0 to the equilibrium's tolerance, while a non-rigid field of
    the same size is not."""
    m, _, x, P = state
    H = Harmonic(m)
    K1 = H.matrix(x, P, 1, free=False)
    xd = m.mesh.p + m.nodal_displacement(x[: m.nu])
    nd, fd = m.ub.nodal_dofs, m.ub.facet_dofs
    # current positions at every P2 node (vertices, then edge midpoints)
    mid = 0.5 * (xd[:, m.mesh.facets[0]] + xd[:, m.mesh.facets[1]])
    u = x[: m.nu]
    mid = mid + u[fd] - 0.5 * (u[nd[:, m.mesh.facets[0]]] + u[nd[:, m.mesh.facets[1]]])
    def field(fr, fz):
        v = np.zeros(H.n_dofs)
        for dofs, pts in ((nd, xd), (fd, mid)):
            a, c = fr(pts), fz(pts)
            v[dofs[0]] = a
            v[H.theta_of[dofs[0]]] = -a
            v[dofs[1]] = c
        return v
    trans = field(lambda p: np.ones(p.shape[1]), lambda p: np.zeros(p.shape[1]))
    tilt = field(lambda p: p[1], lambda p: -p[0])
    other = field(lambda p: p[0] * p[1] / 40.0, lambda p: p[0] ** 2 / 40.0)
    ref = np.linalg.norm(K1 @ other) / np.linalg.norm(other)
    for v in (trans, tilt):
        print(np.linalg.norm(K1 @ v) / np.linalg.norm(v) / ref)
        assert np.linalg.norm(K1 @ v) / np.linalg.norm(v) <= 1e-6 * ref


# --- the 3-D energy at the quadrature points ---------------------------------------------------
def _cart(rz_t, Theta):
    """(r, z, t) cylindrical components at angle Theta -> Cartesian."""
    r, z, t = rz_t
    c, s = np.cos(Theta), np.sin(Theta)
    return np.stack([r * c - t * s, r * s + t * c, z])


def _fields(H, v, n, phi, dphi, dofs_rz, dofs_t):
    """a, b, c and their (R, Z) gradients at points from local scalar values."""
    def sel(d):
        return np.einsum("keq,ke->eq", phi, v[d]), np.einsum("kdeq,ke->deq", dphi, v[d])
    return sel(dofs_rz[0]), sel(dofs_t), sel(dofs_rz[1])


def _positions(base, pert, eps, n, R, Theta):
    """x (Cartesian) and its derivatives d/dR, d/dZ, d/dTheta at Theta (FD in Theta)."""
    (r0, dr0), (z0, dz0) = base
    (a, da), (b, db), (c, dc) = pert

    def at(T):
        cn, sn = np.cos(n * T), np.sin(n * T)
        val = _cart((r0 + eps * a * cn, z0 + eps * c * cn, eps * b * sn), T)
        dR = _cart((dr0[0] + eps * da[0] * cn, dz0[0] + eps * dc[0] * cn, eps * db[0] * sn), T)
        dZ = _cart((dr0[1] + eps * da[1] * cn, dz0[1] + eps * dc[1] * cn, eps * db[1] * sn), T)
        return val, dR, dZ

    x, dR, dZ = at(Theta)
    # d/dTheta of r e_r + t e_theta + z e_z (e_r' = e_theta, e_theta' = -e_r)
    cn, sn = np.cos(n * Theta), np.sin(n * Theta)
    r, t = r0 + eps * a * cn, eps * b * sn
    dr, dt, dz = -n * eps * a * sn, n * eps * b * cn, -n * eps * c * sn
    dT = _cart((dr - t, dz, r + dt), Theta)
    return x, dR, dZ, dT


def _energy3d(H, x, P, v, n, eps, parts):
    """The 3-D potential along x + eps v (harmonic n), integrated over Theta, per part."""
    m = H.model
    u = x[: m.nu]
    mat = m.material
    NT = 4 * n + 8
    Thetas = 2 * np.pi * (np.arange(NT) + 0.25) / NT
    out = 0.0
    # local scalar dofs of the 6 P2 functions per element: (r, z) and theta
    rl = np.flatnonzero(H._comp == 0)
    ed = m.ub.element_dofs
    d_r, d_z = ed[rl], ed[rl + 1]
    d_t = H.theta_of[d_r]
    X = H._R
    Zq = np.asarray(m.ub.global_coordinates().view(np.ndarray))[1]
    if "solid" in parts:
        base = ((X + np.einsum("keq,ke->eq", H._phi, u[d_r]),
                 np.einsum("kdeq,ke->deq", H._dphi, u[d_r]) + np.array([1.0, 0.0])[:, None, None]),
                (Zq + np.einsum("keq,ke->eq", H._phi, u[d_z]),
                 np.einsum("kdeq,ke->deq", H._dphi, u[d_z]) + np.array([0.0, 1.0])[:, None, None]))
        pert = _fields(H, v, n, H._phi, H._dphi, (d_r, d_z), d_t)
        p0 = np.einsum("ieq,ie->eq", m._N, x[m.nu:][m._ep])
        q = np.einsum("ieq,ie->eq", m._N, v[H.nu3:][m._ep])
        for T in Thetas:
            xx, dR, dZ, dT = _positions(base, pert, eps, n, X, T)
            eR = np.array([np.cos(T), np.sin(T), 0.0])
            eT = np.array([-np.sin(T), np.cos(T), 0.0])
            eZ = np.array([0.0, 0.0, 1.0])
            F = np.einsum("ieq,j->ijeq", dR, eR) + np.einsum("ieq,j->ijeq", dT / X, eT) \
                + np.einsum("ieq,j->ijeq", dZ, eZ)
            pp = p0 + eps * q * np.cos(n * T)
            W = sum(_ogden_dev(F, mu, al) for mu, al in zip(m.c, mat.shape))
            J = np.linalg.det(np.moveaxis(F, (0, 1), (-2, -1)))
            W = W + pp * (J - 1.0) - pp * pp / (2.0 * m.K)
            out += np.sum(W * m._dxr) / NT        # _dxr = 2 pi R dx: the Theta mean times 2 pi
    if "load" in parts:
        fc = m._fac
        fa = H._fac
        Xf = fa["X"]
        ul = u[fc["dofs"]]
        uq = np.einsum("icfq,if->cfq", fc["phi"], ul)
        gq = np.einsum("icdfq,if->cdfq", fc["grad"], ul)
        base = ((Xf[0] + uq[0], gq[0] + np.array([1.0, 0.0])[:, None, None]),
                (Xf[1] + uq[1], gq[1] + np.array([0.0, 1.0])[:, None, None]))
        rlf = np.flatnonzero(fa["comp"] == 0)
        fdr, fdz = fc["dofs"][rlf], fc["dofs"][rlf + 1]
        pert = _fields(H, v, n, fa["phi"], fa["dphi"], (fdr, fdz), H.theta_of[fdr])
        N = fc["n"]
        tang = np.stack([-N[1], N[0]])                       # a unit tangent in (R, Z)
        vol = 0.0
        for T in Thetas:
            xx, dR, dZ, dT = _positions(base, pert, eps, n, Xf[0], T)
            dS = dR * tang[0] + dZ * tang[1]
            nda = np.cross(dS, dT, axis=0)                   # per dS dTheta
            vol += np.sum(fc["W"] / (2 * np.pi) * (-xx[2] * nda[2])) * 2 * np.pi / NT
        out += -P * (-vol)     # the cross product (dx/dS x dx/dTheta) points out of the channel
    if "membrane" in parts:
        mb = m.membrane
        un = u[mb.dofs].reshape(-1, 3, 2).transpose(2, 1, 0)        # (2, 3, e)
        vn = v[mb.dofs].reshape(-1, 3, 2).transpose(2, 1, 0)
        vt = v[H.theta_of[mb.dofs[:, [0, 2, 4]]]].T                  # (3, e)
        val = lambda d: np.einsum("ke,kq->eq", d, mb.N)
        der = lambda d: np.einsum("ke,kq->eq", d, mb.dN) / mb.G
        GX = mb.Gv / mb.G
        base = ((mb.Rq + val(un[0]), None), (np.einsum("ke,kq->eq", mb.Xn[1], mb.N)
                                                + val(un[1]), None))
        for T in Thetas:
            cn, sn = np.cos(n * T), np.sin(n * T)
            aS = _cart((GX[0] + der(un[0]) + eps * der(vn[0]) * cn,
                        GX[1] + der(un[1]) + eps * der(vn[1]) * cn, eps * der(vt) * sn), T)
            r, t = base[0][0] + eps * val(vn[0]) * cn, eps * val(vt) * sn
            bT = _cart((-n * eps * val(vn[0]) * sn - t, -n * eps * val(vn[1]) * sn,
                        r + n * eps * val(vt) * cn), T) / mb.Rq
            Css, Ctt, Cst = (aS * aS).sum(0), (bT * bT).sum(0), (aS * bT).sum(0)
            half = np.hypot(0.5 * (Css - Ctt), Cst)
            c1, c2 = 0.5 * (Css + Ctt) + half, 0.5 * (Css + Ctt) - half
            W = 0.0
            for c in (c1, c2):
                e = np.sqrt(c) - 1.0
                S, ec = mb.S, mb.eps_c
                W = W + np.where(e < -ec, 0.5 * S * ec * ec - S * ec * (e + ec), 0.5 * S * e * e)
            out += np.sum(mb.W * W) / NT
    return out


def _ogden_dev(F, mu, al):
    C = np.einsum("kieq,kjeq->ijeq", F, F)
    J = np.linalg.det(np.moveaxis(F, (0, 1), (-2, -1)))
    ev = np.linalg.eigvalsh(np.moveaxis(C, (0, 1), (-2, -1)))
    lb = np.sqrt(ev) * (J ** (-1.0 / 3.0))[..., None]
    return mu / al * (np.sum(lb ** al, axis=-1) - 3.0)


def _part_matrix(H, x, P, n, part):
    from scipy.sparse import coo_matrix

    m = H.model
    u = x[: m.nu]
    if part == "load":
        k, rows, cols = H._facet_terms(u, P, n), H._fac["rows"], H._fac["cols"]
    elif part == "membrane":
        k, d = H._membrane_terms(u, n)
        rows, cols = np.repeat(d, 9, axis=0).ravel(), np.tile(d, (9, 1)).ravel()
    else:
        kuu, kup, kpp = H.local(x, P, n)
        ep = m._ep + H.nu3
        eu = H._edofs
        rows = np.concatenate([H._rows, np.repeat(eu, 3, axis=0).ravel(),
                               np.tile(ep, (18, 1)).ravel(), np.repeat(ep, 3, axis=0).ravel()])
        cols = np.concatenate([H._cols, np.tile(ep, (18, 1)).ravel(),
                               np.repeat(eu, 3, axis=0).ravel(), np.tile(ep, (3, 1)).ravel()])
        k = np.concatenate([kuu.ravel(), kup.ravel(), kup.ravel(), kpp.ravel()])
    return coo_matrix((np.ravel(k), (rows, cols)), shape=(H.n_dofs, H.n_dofs)).tocsr()


@pytest.mark.parametrize("n", [1, 2, 3])
@pytest.mark.parametrize("part", ["solid", "load", "membrane"])
def test_second_variation_matches_3d_energy(state, n, part):
    """v^T K_n v against the central second difference of the 3-D energy along eps v, the
    energy evaluated at each quadrature point on a ring of angles (K_n carries int cos^2 =
    int sin^2 = 2 pi, twice the true Theta integral for n >= 1)."""
    m, _, x, P = state
    H = Harmonic(m)
    rng = np.random.default_rng(n)
    v = rng.standard_normal(H.n_dofs) * 1e-3
    T = H.reduction(n)
    v = T @ (T.T @ v)                        # satisfy the axis conditions
    K = _part_matrix(H, x, P, n, part)
    quad = float(v @ (K @ v))
    # the volume is cubic in eps (the second difference is exact); the others smooth
    eps = {"solid": 1e-3, "load": 1.0, "membrane": 1e-2}[part]
    e = [_energy3d(H, x, P, v, n, s * eps, {part}) for s in (-1, 0, 1)]
    fd = 2.0 * (e[0] - 2 * e[1] + e[2]) / eps ** 2
    assert quad == pytest.approx(fd, rel={"solid": 1e-4, "load": 1e-8, "membrane": 1e-5}[part])


def test_unloaded_state_is_stable(state):
    m, _, x, _ = state
    H = Harmonic(m)
    x0 = np.zeros_like(x)
    for n in (1, 2, 3, 4):
        assert inertia(H.matrix(x0, 0.0, n))[0] == m.np_


def test_3d_volume_is_the_channel_volume(state):
    m, _, x, P = state
    H = Harmonic(m)
    v = np.zeros(H.n_dofs)
    assert _energy3d(H, x, -1.0, v, 2, 0.0, {"load"}) == pytest.approx(
        m.channel_volume(x[: m.nu]), rel=1e-10)


# --- along a run: simulate's stability and the verdict ---------------------------------------
DESIGNS = [("swimmer", {}), ("adhesion", {}), ("gripper", {}), (None, {"theta": -1.5, "rin": 0.5})]


def _spec(name, kw):
    from moldgen.spec.designspec import DesignSpec

    return load_template(name) if name else DesignSpec(**kw)


@pytest.mark.parametrize("name, kw", DESIGNS)
def test_verdict_reports_stability_and_ends_at_the_bifurcation(name, kw, monkeypatch):
    from moldgen.simulate.verdict import as_built

    monkeypatch.setenv("MOLDGEN_CACHE_DIR", "off")
    v = as_built(_spec(name, kw))
    d = v.to_dict()
    st = d["stability"]
    assert set(st["harmonics"]) == {"1", "2", "3", "4"}
    first = st["first"]
    if first is None:
        assert not d["envelope"]["limited_by"].startswith("bifurcation")
        return
    n = first["n"]
    assert d["envelope"]["limited_by"] == f"bifurcation (n = {n})"
    assert d["envelope"]["max_pressure_kpa"] == first["pressure_kpa"]
    w = v.point("working")
    assert (w.pressure_kpa, w.phi_deg) == (first["pressure_kpa"], first["phi_deg"])
    # the first along the path: no other harmonic's critical volume below it
    assert all(c is None or c["input_volume_ml"] >= first["input_volume_ml"]
               for c in st["harmonics"].values())


@pytest.mark.parametrize("name, kw", DESIGNS + [("swimmer", {"sheet_petals": 0}),
                                               ("gripper", {"strain_limiter": "none"})])
def test_the_4ml_point_alone_is_the_verdicts(name, kw, monkeypatch):
    """reference_point (the casting sheet's h_f step) and reference_dome (serve's headline, the
    profile picture) run the verdict's first leg alone: the same 4 mL point, bitwise, and the
    same fold before it -- also where the run bifurcates before 4 mL (the whole sheet) or
    domes the other way (no sheet)."""
    import dataclasses

    from moldgen.simulate.verdict import _point, as_built, reference_dome, reference_point

    monkeypatch.setenv("MOLDGEN_CACHE_DIR", "off")
    spec = _spec(name, {} if name else kw)
    spec = dataclasses.replace(spec, **kw) if name else spec
    v = as_built(spec)
    assert reference_point(spec) == v.reference
    step, fold = reference_dome(spec)            # with the stability scan of the leg
    assert _point("4 mL", step) == v.reference
    assert fold == (None if v.reference_is_dome else v.bifurcation)


def test_critical_pressure_brackets_an_independent_pressure_run():
    """The scan's critical point of the first harmonic (found along the verdict's volume +
    pressure run) against pressure-controlled equilibria solved from scratch at 0.9 and 1.1
    times its pressure: stable below, unstable above."""
    from moldgen.simulate.run import simulate

    spec = load_template("gripper", sheet_petals=0)   # the whole sheet: it folds at ~3 kPa
    sim = simulate(spec, volumes=[4.0], then_pressures=[30.0], h=2.0)
    first = sim.stability["first"]
    assert first is not None
    sec = section_from_spec(spec)
    msh = mesh_section(sec, 2.0)
    m = build_model(sec, msh, sim.material)
    H = Harmonic(m)
    x = np.zeros(m.nu + m.np_)
    Pc = first["pressure_kpa"]
    for frac, want in ((0.9, False), (1.1, True)):
        for P in np.linspace(0.0, frac * Pc, 6)[1:]:
            x, _, _ = newton(m, x, P, rtol=1e-9, max_iter=25)
        assert (H.unstable_modes(x, frac * Pc, first["n"]) > 0) == want, frac


@pytest.mark.parametrize("args", [["--template", "swimmer"], ["--template", "adhesion"],
                                  ["--template", "gripper"], ["--theta", "-1.5", "--rin", "0.5"]])
def test_simulate_json_reports_stability(args):
    import json

    from click.testing import CliRunner

    from moldgen.cli import main

    res = CliRunner().invoke(main, ["simulate", *args, "--volume", "1,4", "--mesh-size", "2",
                                    "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    st = d["stability"]
    assert set(st["harmonics"]) == {"1", "2", "3", "4"}
    for v in st["harmonics"].values():
        assert v is None or {"pressure_kpa", "input_volume_ml", "phi_deg"} <= set(v)
    if st["first"] is not None:   # the first along the path is within the run
        assert st["first"]["input_volume_ml"] <= d["steps"][-1]["input_volume_ml"] + 1e-9


def test_no_stability_option():
    import json

    from click.testing import CliRunner

    from moldgen.cli import main

    res = CliRunner().invoke(main, ["simulate", "--R", "20", "--theta", "-1.5", "--pressure",
                                    "2", "--mesh-size", "2", "--json", "--no-stability"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["stability"] is None


@pytest.mark.parametrize("name", ["marechal-ogden2", "marechal-yeoh", "marechal-gent"])
def test_sin_block_closed_form_equals_the_general_tangent(name):
    """Material.tangent_sin_axi against the general 3x3 path's components (random states and
    the coincident-eigenvalue ones: the unloaded state, equal hoop and in-plane stretches)."""
    from moldgen.simulate.material import MATERIALS
    from moldgen.simulate.stability import SIN_COMP, COS_COMP

    rng = np.random.default_rng(1)
    k = 40
    F5 = np.stack([1 + 0.3 * rng.standard_normal(k), 0.3 * rng.standard_normal(k),
                   0.3 * rng.standard_normal(k), 1 + 0.3 * rng.standard_normal(k),
                   1 + 0.3 * rng.standard_normal(k)])
    F5[:, :3] = np.array([1.0, 0.0, 0.0, 1.0, 1.0])[:, None]
    F5[:, 3] = [1.2, 0.0, 0.0, 0.9, 1.2]
    p = 5.0 * rng.standard_normal(k)
    mat = MATERIALS[name]
    F = np.zeros((3, 3, k))
    F[0, 0], F[0, 1], F[1, 0], F[1, 1], F[2, 2] = F5
    A = mat.stress_tangent(F, mat.c, p)[1]
    Ass = np.stack([np.stack([A[i, J, a, L] for (a, L) in SIN_COMP]) for (i, J) in SIN_COMP])
    Acs = np.stack([np.stack([A[i, J, a, L] for (a, L) in SIN_COMP]) for (i, J) in COS_COMP])
    got = mat.tangent_sin_axi(F5, mat.c, p)
    assert np.abs(got - Ass).max() <= 1e-9 * np.abs(Ass).max()
    assert np.abs(Acs).max() == 0.0          # the cos and sin groups do not couple


# --- the petal sheet -----------------------------------------------------------------------------
@pytest.mark.parametrize("N", [6, 8, 12])
@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_petal_hoop_factor_is_the_mean_free_part(N, n):
    """Against the mean square of cos(n Theta + phase) less its mean over each petal, by
    quadrature over the circumference, least over the phase (the mode picks it)."""
    from moldgen.simulate.stability import petal_hoop_factor

    th = (np.arange(N * 2000) + 0.5) * 2 * np.pi / (N * 2000)
    kept = []
    for phase in np.linspace(0.0, np.pi, 181):
        f = np.cos(n * th + phase)
        dev = f - f.reshape(N, -1).mean(axis=1).repeat(2000)
        kept.append(np.mean(dev ** 2) / 0.5)
    assert petal_hoop_factor(n, N) == pytest.approx(min(kept), rel=1e-5)
    assert petal_hoop_factor(0, N) == 0.0 and petal_hoop_factor(n, 0) == 1.0


def test_petal_sheet_in_the_section_and_its_n0_tangent():
    """The petal sheet reaches the FE (no hoop force beyond the root, the whole sheet's inside)
    and K_0 still reproduces the axisymmetric tangent."""
    spec = load_template("swimmer", sheet_petals=8, petal_root=0.3)
    sec = section_from_spec(spec)
    assert sec.sheet_petals == 8 and sec.sheet_petal_radius == pytest.approx(0.3 * 38.0)
    msh = mesh_section(sec, 2.0)
    m = build_model(sec, msh, load_material("marechal-ogden2"))
    mb = m.membrane
    e = np.full_like(mb.Rq, -1e-2)
    _, n_t, k_t = mb.law_t(e)
    out = mb.Rq > sec.sheet_petal_radius
    assert out.any() and (~out).any()
    assert np.all(n_t[out] == 0) and np.all(k_t[out] == 0) and np.all(n_t[~out] < 0)
    x = np.zeros(m.nu + m.np_)
    for P in (1.0, 2.0):
        x, _, _ = newton(m, x, P, rtol=1e-10, max_iter=25)
    m.mip_start()
    _, _, cache = m.residual_and_state(x, 2.0)
    K_axi = m.tangent(cache)
    H = Harmonic(m)
    K0 = H.matrix(x, 2.0, 0, free=False)
    idx = np.concatenate([np.arange(m.nu), H.nu3 + np.arange(m.np_)])
    K = K0[idx][:, idx][m.free][:, m.free]
    assert abs(K - K_axi).max() <= 1e-12 * abs(K_axi).max()
    assert "cut into 8 petals" in __import__("moldgen.spec.construction").spec.construction.describe(spec)


def test_lowest_eigenvalue_is_reproducible(state):
    """The same state gives the same lowest eigenvalue to the last bit: ARPACK starts from a
    fixed vector (its default start is random, and a design's report.json differed in the 11th
    digit from one build to the next)."""
    m, _, x, P = state
    h = Harmonic(m)
    assert h.lowest(x, P, 2) == h.lowest(x, P, 2)
