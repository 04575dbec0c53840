"""Section FE (moldgen simulate): the speed targets of issue 17, the answers against a base
commit, felupe side by side, and the mesh ladder.

    python benchmarks/simulate.py [--quick] [--base COMMIT] [--no-felupe]

1. Targets on the default mesh (swimmer, default construction = paper sheet): the 4 mL point
   <= 0.7 s of solve time (``Simulation.elapsed_s``, best of 3 in one process) and <= 1.5 s
   per process (``moldgen simulate --template swimmer --volume 4 --json``, best of 3 fresh
   processes), a ``--pressure 0:30:5`` sweep to its stop <= 4 s; met or by how much missed.
2. Answers: the same runs with ``--strain-limiter none`` (a section the base commit can solve:
   before the sheet entered the FE) by the code of ``--base`` (default e567b89, unpacked with
   git archive into a temporary directory), every requested step's phi, pressure, input and
   channel volume compared (relative); the base's times beside ours.
   The kernels of one Newton iteration (the material's stress/tangent, the factorisation),
   each against the code it replaced, interleaved in one process. The same runs on the default
   construction and material by ``--base-default`` (1e78b42: before the closed-form
   axisymmetric material path and the LDL^T): every reported step (the stop included)
   compared, and its times beside ours.
3. felupe (GPL-3.0: installed here only, with ``pip install --target`` into a temporary
   directory, never a dependency): first its setup on the plane-strain thick tube against the
   finite-strain closed form, then the swimmer section (--strain-limiter none: felupe has no
   embedded membrane) on the same node grid as 9-node quads (its mean-dilatation
   nearly-incompressible solid, Q2 with constant pressure per cell) with the same Yeoh
   constants and bulk modulus, follower pressure on the channel walls at the pressure of our
   4 mL point, 8 load increments; time, phi and dome height against ours. felupe's
   axisymmetric fields take x_1 as the AXIAL and x_2 as the RADIAL coordinate: the points go
   in as (z, r). (Until this was fixed they went in as (r, z) -- the section revolved about
   its bottom face -- and felupe's phi was -46 % off ours; that run is shown as "former".)
4. Mesh ladder: h = 1.5, 1.0, 0.75, 0.5, 0.375 mm (--quick: without 0.375, errors against
   0.5): time of the 4 mL point and of the sweep, and the error of phi and the channel volume
   at 4 mL and of the stop pressure against the finest mesh.

Timings on a shared 2-core machine are noisy: compare ratios within one run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import REPO, machine, run, table  # noqa: E402

SWEEP = [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0]
TARGET_SOLVE_S, TARGET_PROCESS_S, TARGET_SWEEP_S = 0.7, 1.5, 4.0

_PROBE = r"""
import json, sys, dataclasses, time
from moldgen.spec.designspec import load_template
from moldgen.simulate.run import simulate
spec = dataclasses.replace(load_template("swimmer"), strain_limiter=sys.argv[1])
h = float(sys.argv[2])
mat = {"material": sys.argv[3]} if len(sys.argv) > 3 else {}
out = {}
for key, kw in (("v4", dict(volumes=[4.0])), ("sweep", dict(pressures=%r))):
    s = simulate(spec, h=h, **kw, **mat)
    out[key] = {"t": s.elapsed_s, "stopped": s.stopped,
                "steps": [[st.pressure_kpa, st.input_volume_ml, st.phi_deg,
                           st.channel_volume_ml] for st in s.steps]}
print(json.dumps(out))
""" % (SWEEP,)


def _probe(pythonpath: str, strain_limiter: str, h: float, *material: str) -> dict:
    env = dict(os.environ, PYTHONPATH=pythonpath, MOLDGEN_CACHE_DIR="off")
    res = subprocess.run([sys.executable, "-c", _PROBE, strain_limiter, str(h), *material],
                         env=env,
                         capture_output=True, text=True, cwd=tempfile.gettempdir())
    if res.returncode:
        raise RuntimeError(res.stderr.strip().splitlines()[-1])
    return json.loads(res.stdout.strip().splitlines()[-1])


def _verdict(value: float, target: float) -> str:
    return "met" if value <= target else f"missed by {value - target:.2f} s ({value / target:.2f}x)"


def targets(spec) -> list[list[str]]:
    from moldgen.simulate.run import simulate

    simulate(spec, volumes=[4.0])                                  # warm-up
    solve = min(simulate(spec, volumes=[4.0]).elapsed_s for _ in range(3))
    cmd = [sys.executable, "-m", "moldgen.cli", "simulate", "--template", "swimmer",
           "--volume", "4", "--json"]
    proc = min(run(cmd, cwd=tempfile.gettempdir())[0] for _ in range(3))
    sweeps = [simulate(spec, pressures=SWEEP) for _ in range(2)]
    sweep = min(s.elapsed_s for s in sweeps)
    return [["4 mL point, solve (in process)", f"{solve:.2f} s", f"<= {TARGET_SOLVE_S} s",
             _verdict(solve, TARGET_SOLVE_S)],
            ["4 mL point, whole process (CLI)", f"{proc:.2f} s", f"<= {TARGET_PROCESS_S} s",
             _verdict(proc, TARGET_PROCESS_S)],
            [f"0:30:5 kPa sweep to its stop ({sweeps[0].steps[-1].pressure_kpa:.3g} kPa)",
             f"{sweep:.2f} s", f"<= {TARGET_SWEEP_S} s", _verdict(sweep, TARGET_SWEEP_S)]]


def kernels(spec, rounds: int = 7) -> list[list[str]]:
    """The two kernels of a Newton iteration on the default mesh, at the swimmer's 4 mL state,
    each against what it replaced (interleaved, best of ``rounds``): the material's stress and
    tangent (the closed-form axisymmetric path against the general 3x3 one, np.linalg.eigh
    for Ogden, with the five components taken out) and the factorisation of the tangent
    (qdldl's numeric LDL^T refactorisation against SuperLU's LU with the reused ordering)."""
    import numpy as np

    from moldgen.simulate import forms
    from moldgen.simulate.newton import newton
    from moldgen.simulate.run import build_model, simulate
    from moldgen.simulate.section import mesh_section, section_from_spec

    sec = section_from_spec(spec)
    msh = mesh_section(sec, 1.0)
    model = build_model(sec, msh, simulate(spec, volumes=[4.0]).material)
    x = np.zeros(model.nu + model.np_)
    x, P, _ = newton(model, x, 2.0, rtol=1e-8, max_iter=25)
    u = x[: model.nu]
    pq = np.einsum("ieq,ie->eq", model._N, x[model.nu:][model._ep])
    F5, F = model._F5(u), model._F(u)
    mat = model.material
    idx = tuple(np.array(v) for v in zip(*forms._COMP))

    def general():
        Pg, Ag, _, _ = mat.stress_tangent(F, model.c, pq)
        return Pg[idx], Ag[idx[0][:, None], idx[1][:, None], idx[0], idx[1]]

    import qdldl
    from scipy.sparse.linalg import splu

    K = model.tangent(model.residual_and_state(x, P)[2])
    U = model._upper(K)
    ldl = qdldl.Solver(U, upper=True)                  # the ordering / symbolic analysis
    opts = dict(SymmetricMode=True)
    pc = splu(K, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=opts).perm_c
    q = np.empty_like(pc)
    q[pc] = np.arange(len(pc))                          # as Model.factor reuses it

    cases = {"material: general 3x3 path": general,
             "material: axisymmetric path": lambda: mat.stress_tangent_axi(F5, model.c, pq),
             "factor: SuperLU LU, reused ordering": lambda: splu(
                 K[q][:, q], permc_spec="NATURAL", diag_pivot_thresh=0.0, options=opts),
             "factor: qdldl LDL^T refactorisation": lambda: ldl.update(U, upper=True)}
    best = {k: math.inf for k in cases}
    for _ in range(rounds):
        for k, f in cases.items():
            t0 = time.perf_counter()
            f()
            best[k] = min(best[k], time.perf_counter() - t0)
    keys = list(cases)
    return [[keys[0], f"{1e3 * best[keys[0]]:.1f} ms", ""],
            [keys[1], f"{1e3 * best[keys[1]]:.1f} ms", f"{best[keys[0]] / best[keys[1]]:.1f}x"],
            [keys[2], f"{1e3 * best[keys[2]]:.1f} ms", ""],
            [keys[3], f"{1e3 * best[keys[3]]:.1f} ms", f"{best[keys[2]] / best[keys[3]]:.1f}x"]]


def answers(base: str, h: float, limiter: str = "none",
            material: tuple = ("marechal-yeoh",),
            with_stop: bool = False) -> tuple[list[list[str]], dict]:
    """The v4 and sweep runs by ``base``'s code and ours, on the swimmer with ``limiter``;
    ours with ``material`` (default: the base e567b89's law, the 0-100 % Yeoh, today's
    named marechal-yeoh; () for the default material on both sides). ``with_stop``: the
    state where a run stopped is compared too (else apart: the base may bracket it otherwise)."""
    tmp = tempfile.mkdtemp(prefix="moldgen-base-")
    arch = subprocess.run(["git", "-C", str(REPO), "archive", base], capture_output=True)
    if arch.returncode:
        raise RuntimeError(arch.stderr.decode().strip())
    subprocess.run(["tar", "-x", "-C", tmp], input=arch.stdout, check=True)
    old = _probe(tmp, limiter, h)
    new = _probe(str(REPO), limiter, h, *material)
    rows = []
    for key in ("v4", "sweep"):
        a, b = old[key]["steps"], new[key]["steps"]
        # the requested steps (the last of a stopped run is where it stopped: compared apart)
        na = len(a) - (1 if old[key]["stopped"] and not with_stop else 0)
        nb = len(b) - (1 if new[key]["stopped"] and not with_stop else 0)
        n = min(na, nb)
        worst = max((abs(y / x - 1.0) for ra, rb in zip(a[:n], b[:n]) for x, y in zip(ra, rb)
                     if abs(x) > 1e-12), default=0.0)
        rows.append([key, f"{n} steps", f"{worst:.1e}", f"{old[key]['t']:.2f} s",
                     f"{new[key]['t']:.2f} s", f"{old[key]['t'] / new[key]['t']:.1f}x",
                     f"{a[-1][0]:.4g} / {b[-1][0]:.4g} kPa"])
    return rows, new


def _quad_grid(sec, h):
    """The section's node grid as quads (the triangle mesh is these quads split in two)."""
    import numpy as np

    from moldgen.simulate.section import _levels, _radial_nodes, _rows

    r, in_channel = _radial_nodes(sec, h)
    levels, chan_seg = _levels(sec, r)
    Z, row_seg = _rows(levels, h)
    nz, nr = Z.shape
    p = np.vstack([np.broadcast_to(r, (nz, nr)).ravel(), Z.ravel()])
    idx = np.arange(nz * nr).reshape(nz, nr)
    hole = in_channel[None, :] & (row_seg == chan_seg)[:, None]
    keep = ~hole
    q = np.stack([idx[:-1, :-1][keep], idx[:-1, 1:][keep], idx[1:, 1:][keep],
                  idx[1:, :-1][keep]], axis=1)
    holeq = np.stack([idx[:-1, :-1][hole], idx[:-1, 1:][hole], idx[1:, 1:][hole],
                      idx[1:, :-1][hole]], axis=1)
    used = np.unique(q)
    remap = -np.ones(p.shape[1], dtype=int)
    remap[used] = np.arange(len(used))
    wall = np.zeros(len(used), bool)
    wall[remap[np.unique(holeq)]] = True
    return p[:, used].T.copy(), remap[q], wall, remap[idx[0, 0]], remap[idx[:, -1]]


_FELUPE_DIR: list[str] = []
#: the comparator's version (issue 24): felupe 12.3 has no ``felupe.Hyperelastic`` and the
#: setup here stops at an AttributeError; 11.3 runs it
FELUPE_PIN = "felupe==11.3.*"


def _felupe():
    """felupe (GPL-3.0), installed for this benchmark only with ``pip install --target`` into a
    temporary directory (never a dependency, never imported by moldgen): the module, or the
    pip error line."""
    if not _FELUPE_DIR:
        tmp = tempfile.mkdtemp(prefix="felupe-")
        inst = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                               "--target", tmp, FELUPE_PIN, "tensortrax"], capture_output=True,
                              text=True)
        if inst.returncode:
            return inst.stderr.strip().splitlines()[-1]
        _FELUPE_DIR.append(tmp)
        sys.path.insert(0, tmp)
    import warnings

    warnings.filterwarnings("ignore", category=DeprecationWarning, module="felupe")
    import felupe

    return felupe


#: felupe's Newton test divides the residual norm by (1e-3 + the reaction forces); a pressure
#: load is self-equilibrated (reactions ~ 0), so its default 1.5e-8 asks an absolute residual
#: below round-off (~1e-6 on the swimmer, whose first residual is ~2e6). 1e-2: an absolute
#: residual < 1e-5, i.e. 1e-11 of the first one.
FELUPE_TOL = 1e-2


def _felupe_solid(fem, pts, quads, wall_faces_mask, c, bulk):
    """felupe's Q2 nearly-incompressible axisymmetric solid on our (r, z) quad grid. felupe's
    axisymmetric convention is x_1 = AXIAL, x_2 = RADIAL (felupe.FieldAxisymmetric: the radius
    is mesh.points[:, 1]): the points go in as (z, r), and the quads reversed (the swap of the
    axes turns them clockwise). Returns (mesh, field, items); point i of ``pts`` is point i of
    the mesh (the midpoints follow), its displacement field[0].values[i] = (u_z, u_r)."""
    import numpy as np

    mesh = fem.mesh.convert(fem.Mesh(pts[:, ::-1].copy(), quads[:, ::-1].copy(), "quad"),
                            order=2, calc_midfaces=True)
    region = fem.RegionBiQuadraticQuad(mesh)
    assert region.dV.min() > 0.0
    field = fem.FieldContainer([fem.FieldAxisymmetric(region, dim=2)])
    umat = fem.Hyperelastic(fem.yeoh, C10=c[0], C20=c[1], C30=c[2])
    solid = fem.SolidBodyNearlyIncompressible(umat, field, bulk=bulk)
    # the pressure faces: surface faces all of whose 3 points are in the mask (corner points
    # given; an edge's midpoint is in it when both its corners are)
    mask = np.zeros(len(mesh.points), bool)
    mask[: len(pts)] = wall_faces_mask
    edges = mesh.cells[:, 4:8]
    corners = np.stack([mesh.cells[:, [0, 1]], mesh.cells[:, [1, 2]], mesh.cells[:, [2, 3]],
                        mesh.cells[:, [3, 0]]], axis=1)
    mask[edges[mask[corners].all(axis=2)]] = True
    bnd = fem.RegionBiQuadraticQuadBoundary(mesh, only_surface=True, mask=mask,
                                            ensure_3d=True)
    fb = fem.FieldContainer([fem.FieldAxisymmetric(bnd, dim=2)])
    fb.link(field)
    return mesh, field, solid, fem.SolidBodyPressure(fb), bnd


def felupe_tube(mat_c=(10.269, 0.3908, 0.05), nr: int = 20) -> list:
    """felupe's setup (as in felupe_side_by_side) on the plane-strain thick tube a = 5 <= r <=
    b = 10 mm (u_z = 0 everywhere) under internal follower pressure, against the
    finite-strain incompressible closed form P = int_{r_a}^{r_b} 2 W'(I1) (lam^2 - lam^-2)
    dr / r, lam^2 = r^2 / (r^2 - (r_a^2 - a^2)) (Ogden, Non-linear Elastic Deformations,
    sec. 5.3; the same solution tests/test_simulate_verify.py checks ours with), evaluated
    with scipy here. Also the benchmark's former point order (r, z), which felupe takes as
    (axial, radial)."""
    fem = _felupe()
    if isinstance(fem, str):
        return [["felupe", "not installed", fem, "", ""]]
    import numpy as np
    from scipy.integrate import quad
    from scipy.optimize import brentq

    a, b, length = 5.0, 10.0, 1.0
    c1, c2, c3 = mat_c
    bulk = 1000.0 * 2.0 * c1

    def pressure(ua):
        k = (a + ua) ** 2 - a * a

        def f(r):
            lam2 = r * r / (r * r - k)
            x = lam2 + 1.0 / lam2 - 2.0
            return 2.0 * (c1 + 2 * c2 * x + 3 * c3 * x * x) * (lam2 - 1.0 / lam2) / r
        return quad(f, a + ua, math.sqrt(b * b + k), epsabs=1e-13, epsrel=1e-12)[0]

    r = np.linspace(a, b, nr + 1)
    z = np.linspace(0.0, length, 3)
    R, Z = np.meshgrid(r, z)
    pts = np.stack([R.ravel(), Z.ravel()], axis=1)
    idx = np.arange(pts.shape[0]).reshape(Z.shape)
    quads = np.stack([idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(),
                      idx[1:, :-1].ravel()], axis=1)
    inner = np.isclose(pts[:, 0], a)
    node = int(np.flatnonzero(inner & np.isclose(pts[:, 1], 0.0))[0])
    Ps = [2.0, 4.0, 6.0, 8.0]
    rows = []
    for order in ("(z, r): felupe's (axial, radial)", "(r, z): the former benchmark"):
        if order.startswith("(z"):
            mesh, field, solid, load, _ = _felupe_solid(fem, pts, quads, inner, mat_c, bulk)
            comp = 1                                  # u_r
        else:                                         # as the benchmark was: r taken as axial
            mesh = fem.mesh.convert(fem.Mesh(pts, quads, "quad"), order=2, calc_midfaces=True)
            region = fem.RegionBiQuadraticQuad(mesh)
            field = fem.FieldContainer([fem.FieldAxisymmetric(region, dim=2)])
            solid = fem.SolidBodyNearlyIncompressible(
                fem.Hyperelastic(fem.yeoh, C10=c1, C20=c2, C30=c3), field, bulk=bulk)
            m9 = np.isclose(mesh.points[:, 0], a)
            bnd = fem.RegionBiQuadraticQuadBoundary(mesh, only_surface=True, mask=m9,
                                                    ensure_3d=True)
            fb = fem.FieldContainer([fem.FieldAxisymmetric(bnd, dim=2)])
            fb.link(field)
            load = fem.SolidBodyPressure(fb)
            comp = 0
        fix = np.ones(len(mesh.points), bool)
        bcs = {"uz": fem.Boundary(field[0], mask=fix, skip=(0, 1) if comp == 1 else (1, 0))}
        got, err = [], ""
        step = fem.Step(items=[solid, load], ramp={load: np.array(Ps)}, boundaries=bcs)
        try:
            fem.Job(steps=[step], plugins=[lambda ctx, st: got.append(
                float(field[0].values[node, comp]))]).evaluate(verbose=0, tol=FELUPE_TOL)
        except Exception as exc:               # noqa: BLE001 -- reported, not hidden
            err = type(exc).__name__
        for P, u in zip(Ps, got):
            ue = brentq(lambda v: pressure(v) - P, 1e-9, 50.0, xtol=1e-12)
            rows.append([order, f"{P:g}", f"{ue:.5f}", f"{u:.5f}", f"{u / ue - 1:+.2e}"])
        if err:
            rows.append([order, f"{Ps[len(got)]:g}", "", f"no solution ({err})", ""])
    return rows


def felupe_side_by_side(pressure: float, h: float, increments: int = 8,
                        former: bool = True) -> list:
    """felupe and ours on the swimmer section without its sheet (--strain-limiter none: felupe
    has no embedded membrane), marechal-yeoh (the same Yeoh constants and bulk modulus), at
    gauge pressure ``pressure``: the same node grid as 9-node quads, follower pressure on the
    channel walls (the faces of the removed channel quads), u_z = 0 at the inner bottom
    corner, u_r = 0 on the axis; phi from the rim face's end nodes and the dome height from
    the bottom face, as moldgen.simulate.state.measure takes them. ``former``: also the run as
    this benchmark made it before (points as (r, z), which felupe reads as (axial, radial):
    the section revolved about its bottom face's line z = 0 instead of the axis r = 0)."""
    fem = _felupe()
    if isinstance(fem, str):
        return [["felupe", "not installed", fem, "", "", ""]]
    import numpy as np

    from moldgen.simulate.material import material
    from moldgen.simulate.run import simulate
    from moldgen.simulate.section import mesh_section, section_from_spec
    from moldgen.spec.designspec import load_template

    spec = dataclasses.replace(load_template("swimmer"), strain_limiter="none")
    sec = section_from_spec(spec)
    mat = material("marechal-yeoh")
    if not np.allclose(mesh_section(sec, h).modulus, 1.0):
        return [["felupe", "skipped", "layer moduli differ (E_f != E_s)", "", "", ""]]
    ours = simulate(spec, pressures=[pressure], material="marechal-yeoh", h=h)
    pts, quads, wall, corner, rim = _quad_grid(sec, h)
    t0 = time.perf_counter()
    mesh, field, solid, load, bnd = _felupe_solid(fem, pts, quads, wall, mat.c, mat.bulk)
    # every channel ring's four walls and nothing else: as many faces as our channel-wall
    # facets, none on the section's outer boundary (r = R_in, R; z = 0, H)
    fx = (mesh.points[bnd.mesh.cells_faces])[..., ::-1]                # (face, 3, (r, z))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    outer = (np.isclose(fx, lo) | np.isclose(fx, hi)).all(axis=1).any(axis=1)
    n_faces = f"{len(fx)} wall faces ({int(outer.sum())} outer)"
    mask = np.zeros(len(mesh.points), bool)
    mask[corner] = True
    bcs = {"uz": fem.Boundary(field[0], mask=mask, skip=(0, 1))}       # component 0: u_z
    if sec.R_in == 0.0:
        bcs["axis"] = fem.Boundary(field[0], fy=0.0, skip=(1, 0))     # radius 0: u_r = 0
    ramp = pressure * np.linspace(0, 1, increments + 1)[1:]
    step = fem.Step(items=[solid, load], ramp={load: ramp}, boundaries=bcs)
    fem.Job(steps=[step]).evaluate(verbose=0, tol=FELUPE_TOL)
    dt = time.perf_counter() - t0
    x = (mesh.points + field[0].values)[: len(pts), ::-1]           # back to (r, z)
    rim_sorted = rim[np.argsort(pts[rim, 1])]
    d = x[rim_sorted[-1]] - x[rim_sorted[0]]
    phi = math.degrees(math.atan2(d[0], d[1]))
    bottom = np.flatnonzero(np.isclose(pts[:, 1], 0.0))
    bottom = bottom[np.argsort(pts[bottom, 0])]
    dome = float(x[bottom[0], 1] - x[bottom[-1], 1])
    s4 = ours.steps[-1]
    rows = []
    if former:
        phi_f, dome_f, t_f = _felupe_former(fem, pts, quads, wall, corner, rim, mat, pressure,
                                            increments, sec.R_in == 0.0)
        rows.append(["felupe, the former point order (r, z) = (axial, radial) to felupe", "",
                     f"{t_f:.2f} s", f"{phi_f:.3f} ({phi_f / s4.phi_deg - 1:+.1%})",
                     f"{dome_f:.3f} ({dome_f / s4.dome_height_mm - 1:+.1%})"])
    return rows + [["felupe 11 (Q2 9-node, mean dilatation), same grid as quads",
             f"{field[0].values.size + len(quads)} dofs, {n_faces}",
             f"{dt:.2f} s", f"{phi:.3f} ({phi / s4.phi_deg - 1:+.1%})",
             f"{dome:.3f} ({dome / s4.dome_height_mm - 1:+.1%})"],
            ["moldgen (P2/P1, this mesh)",
             f"{ours.mesh['dofs']} dofs, {len(ours_facets(sec, h))} wall facets",
             f"{ours.elapsed_s:.2f} s", f"{s4.phi_deg:.3f}", f"{s4.dome_height_mm:.3f}"]]


def _felupe_former(fem, pts, quads, wall, corner, rim, mat, pressure, increments, axis):
    """The side by side as this benchmark ran it before (points (r, z) straight into felupe,
    whose FieldAxisymmetric takes the SECOND coordinate as the radius): (phi, dome, time)."""
    import numpy as np

    t0 = time.perf_counter()
    mesh, field, solid, load, _ = _felupe_solid(fem, pts[:, ::-1], quads[:, ::-1], wall,
                                                mat.c, mat.bulk)
    mask = np.zeros(len(mesh.points), bool)
    mask[corner] = True
    bcs = {"uz": fem.Boundary(field[0], mask=mask, skip=(1, 0))}
    if axis:
        bcs["axis"] = fem.Boundary(field[0], fx=0.0, skip=(0, 1))
    ramp = pressure * np.linspace(0, 1, increments + 1)[1:]
    fem.Job(steps=[fem.Step(items=[solid, load], ramp={load: ramp}, boundaries=bcs)]).evaluate(
        verbose=0)
    dt = time.perf_counter() - t0
    x = (mesh.points + field[0].values)[: len(pts)]
    rs = rim[np.argsort(pts[rim, 1])]
    d = x[rs[-1]] - x[rs[0]]
    bottom = np.flatnonzero(np.isclose(pts[:, 1], 0.0))
    bottom = bottom[np.argsort(pts[bottom, 0])]
    return (math.degrees(math.atan2(d[0], d[1])), float(x[bottom[0], 1] - x[bottom[-1], 1]),
            dt)


def ours_facets(sec, h):
    """Our channel-wall (pressure) facets on the mesh of size h."""
    from moldgen.simulate.material import material
    from moldgen.simulate.run import build_model
    from moldgen.simulate.section import mesh_section

    return build_model(sec, mesh_section(sec, h), material("marechal-yeoh")).pressure_facets


def ladder(spec, sizes) -> list[list[str]]:
    from moldgen.simulate.run import simulate

    res = {}
    for h in sizes:
        a = simulate(spec, volumes=[4.0], h=h)
        b = simulate(spec, pressures=SWEEP, h=h)
        s4 = a.steps[-1]
        res[h] = (a.mesh["dofs"], a.elapsed_s, b.elapsed_s, s4.phi_deg, s4.channel_volume_ml,
                  b.steps[-1].pressure_kpa)
    ref = res[sizes[-1]]
    rows = []
    for h in sizes:
        d, ta, tb, phi, vch, pstop = res[h]
        rows.append([f"{h:g}", d, f"{ta:.2f}", f"{tb:.2f}", f"{phi:.4f}",
                     f"{abs(phi / ref[3] - 1):.2%}", f"{abs(vch / ref[4] - 1):.2%}",
                     f"{pstop:.4g}", f"{abs(pstop / ref[5] - 1):.2%}"])
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="ladder without 0.375 mm")
    ap.add_argument("--base", default="e567b89", help="commit whose answers to compare")
    ap.add_argument("--base-default", default="1e78b42",
                    help="commit whose answers on the default construction and material to "
                         "compare (before the axisymmetric material path and the LDL^T)")
    ap.add_argument("--no-felupe", action="store_true")
    args = ap.parse_args()
    from moldgen import constants as C
    from moldgen.spec.designspec import load_template

    spec = load_template("swimmer")
    print(machine())
    print()
    print(f"Targets (swimmer, default construction, default mesh {C.SIM_DEFAULT_H_MM} mm):")
    print()
    print(table(["case", "measured", "target", "verdict"], targets(spec)))
    print()
    print("Kernels of one Newton iteration (swimmer, default mesh, its 2 kPa state; "
          "best of 7, interleaved):")
    print()
    print(table(["kernel", "time", "speed-up"], kernels(spec)))
    print()
    print(f"Answers against {args.base} (swimmer, --strain-limiter none, same mesh):")
    print()
    rows, new = answers(args.base, C.SIM_DEFAULT_H_MM)
    print(table(["run", "compared", "max rel. diff", "base s", "now s", "speed-up",
                 "stop base / now"], rows))
    print()
    print(f"Answers against {args.base_default} (swimmer, default construction and material, "
          f"same mesh):")
    print()
    rows_d, _ = answers(args.base_default, C.SIM_DEFAULT_H_MM, spec.strain_limiter, (), True)
    print(table(["run", "compared", "max rel. diff", "base s", "now s", "speed-up",
                 "stop base / now"], rows_d))
    if not args.no_felupe:
        print()
        print("felupe's setup on the plane-strain thick tube (5-10 mm, Yeoh 10.269/0.3908/0.05 "
              "kPa, K = 1000 mu) against the finite-strain closed form:")
        print()
        print(table(["point order", "P kPa", "u_a closed form", "u_a felupe", "rel"],
                    felupe_tube()))
        print()
        print(f"felupe side by side (swimmer, --strain-limiter none, marechal-yeoh, P = "
              f"{new['v4']['steps'][-1][0]:.4g} kPa = our 4 mL point):")
        print()
        print(table(["solver", "dofs", "time", "phi deg", "dome mm"],
                    felupe_side_by_side(new["v4"]["steps"][-1][0], C.SIM_DEFAULT_H_MM)))
    sizes = [1.5, 1.0, 0.75, 0.5] if args.quick else [1.5, 1.0, 0.75, 0.5, 0.375]
    print()
    print(f"Mesh ladder (swimmer, default construction; errors against h = {sizes[-1]} mm):")
    print()
    print(table(["h mm", "dofs", "4 mL s", "sweep s", "phi 4 mL", "err phi", "err V_ch",
                 "stop kPa", "err stop"], ladder(spec, sizes)))


if __name__ == "__main__":
    main()
