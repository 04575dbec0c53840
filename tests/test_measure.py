"""moldgen measure (issue 26): synthetic photos from tests/measure_render.py -- a renderer with
its own scene, projection, distortion and silhouette, independent of moldgen.measure -- through
the faults the issue names; the bad inputs; the CSV that calibrate actuator reads; the
comparison with the design's FE; two views; the photo kit."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

sys.path.insert(0, str(Path(__file__).parent))
import measure_render as mr  # noqa: E402
from click.testing import CliRunner  # noqa: E402

from moldgen.cli import main  # noqa: E402
from moldgen.measure.api import COVERAGE_K, measure_photo  # noqa: E402

MARKER = 30.0


def _render_cases(seed: int, n: int, folder: Path) -> list[tuple[Path, dict]]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        c = mr.random_case(rng)
        p = folder / f"r{seed}_{i}.jpg"
        mr.render(c["scene"], c["camera"], blur=c["blur"], noise=c["noise"],
                  quality=c["quality"], seed=1000 * seed + i, path=p)
        out.append((p, c))
    return out


def _check_cases(cases) -> dict:
    """phi error, coverage of the stated 95 % interval, dome height error."""
    errs, covered, dome, faces = [], [], [], []
    for p, c in cases:
        m = measure_photo(p, MARKER)
        t = c["truth"]
        e = m.phi_deg - t["phi_deg"]
        errs.append(e)
        covered.append(abs(e) <= COVERAGE_K * m.phi_u_deg)
        dome.append(m.dome_height_mm - t["dome_height_mm"])
        faces.append(m.convex_face == t["convex_face"])
    return {"err": np.array(errs), "covered": np.array(covered), "dome": np.array(dome),
            "faces": np.array(faces)}


def test_random_renders_phi_dome_and_coverage(tmp_path):
    """6 random renders (phi 5-72 deg either way, 2000-4000 px, yaw and pitch up to 8 deg,
    k1 down to -0.04, blur 0.8-2 px, noise 2-6, JPEG 75-95): phi within 1.5 deg, the dome
    height within 0.5 mm, the convex face right, and the stated 95 % interval holds the truth
    in at least 5 of them (the 100-render version is slow)."""
    r = _check_cases(_render_cases(26, 6, tmp_path))
    assert np.all(np.abs(r["err"]) <= 1.5), r["err"]
    assert np.all(np.abs(r["dome"]) <= 0.5), r["dome"]
    assert r["faces"].all()
    assert r["covered"].sum() >= 5, (r["err"], r["covered"])


@pytest.mark.slow
def test_hundred_renders_coverage(tmp_path):
    r = _check_cases(_render_cases(2026, 100, tmp_path))
    print(f"phi error: max {np.abs(r['err']).max():.3f} deg, rms "
          f"{np.sqrt(np.mean(r['err'] ** 2)):.3f}; coverage {r['covered'].mean():.2%}; dome "
          f"max {np.abs(r['dome']).max():.3f} mm")
    assert np.all(np.abs(r["err"]) <= 1.5)
    assert np.all(np.abs(r["dome"]) <= 0.5)
    assert r["faces"].all()
    assert r["covered"].mean() >= 0.95


def test_measurement_matches_the_renderers_geometry_without_faults(tmp_path):
    """A near-orthographic, clean render: phi to 0.25 deg (the corners come from short line
    stretches beside them: ~0.1 deg each), the dome to 0.05 mm, the rim thickness (the
    corner-to-corner length, the plate's t for a cap) to 0.15 mm, the profile against the
    renderer's own cap to 0.08 mm."""
    phi, R0, t = 35.0, 30.0, 8.0
    cam, mx = mr.framed_camera(R0, t, D=5000.0)
    sec = mr.cap_section(phi, R0, t)
    sc = mr.Scene(body=mr.axisymmetric(sec), rings=mr.rings_of(sec), marker_at=(mx, 0.0),
                  )
    p = tmp_path / "clean.jpg"
    mr.render(sc, cam, blur=1.0, noise=2.0, quality=95, path=p)
    m = measure_photo(p, MARKER)
    truth = mr.cap_truth(phi, R0, t)
    assert m.phi_deg == pytest.approx(phi, abs=0.25)
    assert abs(m.phi_deg - phi) <= COVERAGE_K * m.phi_u_deg
    assert m.dome_height_mm == pytest.approx(truth["dome_height_mm"], abs=0.05)
    # the face corner is where the rim line meets a line through the face's first mm beyond
    # it: on a face of radius ~50 mm that line's extrapolation sits ~0.05 mm off
    assert m.rim_thickness_mm == pytest.approx(t, abs=0.15)
    # the cap's top face: radius rho + t/2 about (0, -rho), rise above its rim corner
    rho = R0 / math.radians(phi)
    Rt = rho + t / 2
    r = np.asarray(m.profile_r_mm)
    z_true = np.sqrt(Rt ** 2 - r ** 2) - Rt * math.cos(math.radians(phi))
    assert np.max(np.abs(np.asarray(m.profile_z_mm) - z_true)) < 0.08


# --- two views -------------------------------------------------------------------------------
def test_two_views_taco_and_dome(tmp_path):
    """A disk bent into a cylinder (slope 30 deg at the rim along x, straight along y) seen a
    quarter turn apart is non-axisymmetric; two quarter-turn views of one cap are not."""
    R, t = 30.0, 8.0
    cam, mx = mr.framed_camera(R, t, width=2000, yaw=3.0, pitch=-2.0)
    kappa = math.radians(30.0) / R
    paths = []
    for view in (0.0, 90.0):
        sc = mr.Scene(body=mr.cylindrical(kappa, R, t), marker_at=(mx, 0.0), view_deg=view,
                      n_theta=180)
        p = tmp_path / f"taco{view:.0f}.jpg"
        mr.render(sc, cam, blur=1.2, noise=3.0, quality=90, seed=int(view), path=p)
        paths.append(p)
    sec = mr.cap_section(30.0, R, t)
    for view in (0.0, 90.0):
        sc = mr.Scene(body=mr.axisymmetric(sec), rings=mr.rings_of(sec), marker_at=(mx, 0.0),
                      view_deg=view)
        p = tmp_path / f"dome{view:.0f}.jpg"
        mr.render(sc, cam, blur=1.2, noise=3.0, quality=90, seed=7 + int(view), path=p)
        paths.append(p)
    res = CliRunner().invoke(main, ["measure", *map(str, paths), "--marker-mm", "30",
                                    "--views", "2", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    taco, dome = d["views"]
    assert taco["axisymmetric"] is False and "non-axisymmetric" in taco["verdict"]
    assert dome["axisymmetric"] is True
    assert abs(dome["phi_difference_deg"]) <= 2 * dome["phi_difference_u_deg"]
    assert dome["profile_difference_u"] <= 2.0 < taco["profile_difference_u"]


# --- bad input -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def photos(tmp_path_factory):
    """Three good photos (phi 20, 35, 50 deg) and the bad ones."""
    d = tmp_path_factory.mktemp("photos")
    R0, t = 28.0, 7.0
    cam, mx = mr.framed_camera(R0, t, width=2000, yaw=2.0, pitch=1.0, k1=-0.02)
    truths = {}
    for i, phi in enumerate((20.0, 35.0, 50.0)):
        sec = mr.cap_section(phi, R0, t)
        sc = mr.Scene(body=mr.axisymmetric(sec), rings=mr.rings_of(sec), marker_at=(mx, 0.0),
                      )
        mr.render(sc, cam, blur=1.5, noise=4.0, quality=85, seed=i, path=d / f"p{i}.jpg")
        truths[f"p{i}.jpg"] = phi
    sec = mr.cap_section(30.0, R0, t)
    base = dict(body=mr.axisymmetric(sec), rings=mr.rings_of(sec), marker_at=(mx, 0.0),
                )
    mr.render(mr.Scene(**base), cam, draw_marker=False, path=d / "no_marker.jpg")
    small = dict(base, marker_mm=8.0, marker_at=(R0 + t + 10.0, 0.0))
    mr.render(mr.Scene(**small), cam, path=d / "small_marker.jpg")
    mr.render(mr.Scene(**dict(base, actuator_grey=200.0)), cam, path=d / "no_outline.jpg")
    mr.render(mr.Scene(**dict(base, actuator_grey=225.0, card_grey=60.0)), cam, seed=5,
              path=d / "light_on_dark.jpg")
    (d / "not_an_image.jpg").write_text("this is not a JPEG\n")
    (d / "photos.csv").write_text("photo,pressure_kpa\np0.jpg,4\np1.jpg,8\np2.jpg,12\n")
    (d / "bad.csv").write_text("photo,pressure_kpa\nno_marker.jpg,1\nsmall_marker.jpg,2\n"
                               "no_outline.jpg,3\nnot_an_image.jpg,4\n")
    (d / "volumes.csv").write_text("photo,input_volume_ml\np0.jpg,2\np1.jpg,5\np2.jpg,9\n")
    return d, truths, cam


def _one_line_error(args, out: Path, conditions: Path | None = None):
    cond = [] if conditions is None else ["--conditions", str(conditions)]
    res = CliRunner().invoke(main, ["measure", *args, *cond, "--out", str(out / "m.csv")])
    assert res.exit_code != 0
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error: "), res.output
    assert "Traceback" not in res.output
    assert not out.exists()
    return lines[0]


def test_bad_inputs_one_line_nothing_written(photos, tmp_path):
    d, _, _ = photos
    bad = d / "bad.csv"
    line = _one_line_error([str(d / "no_marker.jpg"), "--marker-mm", "30"], tmp_path / "a", bad)
    assert "no ArUco 4x4_50 marker" in line
    line = _one_line_error([str(d / "small_marker.jpg"), "--marker-mm", "8"], tmp_path / "b",
                           bad)
    side = float(re.search(r"is (\d+) px on a side", line).group(1))
    # the renderer's own scale: 8 mm at the camera's magnification in the axis plane
    cam = photos[2]
    expected = 8.0 * cam.f_px / (cam.centre[1] * -1.0)
    assert side == pytest.approx(expected, rel=0.05) and side < 100 and "below 100 px" in line
    line = _one_line_error([str(d / "no_outline.jpg"), "--marker-mm", "30"], tmp_path / "c",
                           bad)
    assert "no actuator outline" in line
    line = _one_line_error([str(d / "not_an_image.jpg"), "--marker-mm", "30"], tmp_path / "d",
                           bad)
    assert "not a readable image" in line
    line = _one_line_error([str(d / "p0.jpg"), str(d / "no_marker.jpg"), "--marker-mm", "30"],
                           tmp_path / "e", d / "photos.csv")
    assert "no condition for it" in line and "no_marker.jpg" in line
    # and --out without conditions, before any photo is read
    line = _one_line_error([str(d / "p0.jpg"), "--marker-mm", "30"], tmp_path / "f")
    assert "--out needs the photos' conditions" in line


def test_csv_is_what_calibrate_actuator_reads(photos, tmp_path):
    from moldgen.calibrate.actuator_data import read_csv

    d, truths, _ = photos
    out = tmp_path / "o" / "measured.csv"
    args = ["measure", *(str(d / n) for n in truths), "--marker-mm", "30", "--conditions",
            str(d / "photos.csv"), "--out", str(out), "--json"]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 0, res.output
    j = json.loads(res.stdout)
    data = read_csv(out)
    assert data.control == "pressure" and data.pressure_kpa == (4.0, 8.0, 12.0)
    assert data.dome_height_mm is None          # the top face is convex: not the FE's dome
    for phi_csv, (name, truth) in zip(data.phi_deg, truths.items()):
        row = next(p for p in j["photos"] if p["photo"].endswith(name))
        assert phi_csv == pytest.approx(row["phi_deg"], abs=1e-9)
        assert phi_csv == pytest.approx(truth, abs=1.5)


def test_volume_conditions_and_a_light_actuator_on_a_dark_card(photos, tmp_path):
    """photo,input_volume_ml conditions give a volume-controlled CSV; a light actuator on a
    dark card is measured as a dark one on a light card (phi 30 deg within 1.5)."""
    from moldgen.calibrate.actuator_data import read_csv

    d, truths, _ = photos
    out = tmp_path / "v" / "measured.csv"
    res = CliRunner().invoke(main, ["measure", *(str(d / n) for n in truths), "--marker-mm",
                                    "30", "--conditions", str(d / "volumes.csv"), "--out",
                                    str(out)])
    assert res.exit_code == 0, res.output
    data = read_csv(out)
    assert data.control == "volume" and data.input_volume_ml == (2.0, 5.0, 9.0)
    assert data.observed == ("phi_deg",)
    m = measure_photo(d / "light_on_dark.jpg", MARKER)
    assert m.phi_deg == pytest.approx(30.0, abs=1.5) and m.convex_face == "top"


# --- the design's prediction ------------------------------------------------------------------
def test_design_profile_rms_and_overlay(tmp_path, monkeypatch):
    """A photo of the FE's own deformed section (default design, 14 kPa): measured phi within
    1.5 deg of the FE's, the profile RMS against the same FE below 0.3 mm, an overlay PNG."""
    monkeypatch.setenv("MOLDGEN_CACHE_DIR", str(tmp_path / "cache"))
    from moldgen.simulate.cache import simulate
    from moldgen.spec.designspec import DesignSpec

    spec = DesignSpec()
    sim = simulate(spec, pressures=[14.0], h=1.5)
    st = sim.steps[-1]
    sec = mr.fe_section(st.outline[0])
    cam, mx = mr.framed_camera(spec.R, 10.0, width=2400, yaw=2.0)
    sc = mr.Scene(body=mr.axisymmetric(sec), rings=mr.rings_of(sec), marker_at=(mx, 0.0),
                  )
    photo = tmp_path / "fe.jpg"
    mr.render(sc, cam, blur=1.2, noise=3.0, quality=90, path=photo)
    (tmp_path / "report.json").write_text(json.dumps({"spec": spec.to_dict()}))
    (tmp_path / "c.csv").write_text("photo,pressure_kpa\nfe.jpg,14\n")
    out = tmp_path / "o" / "m.csv"
    res = CliRunner().invoke(main, ["measure", str(photo), "--marker-mm", "30", "--conditions",
                                    str(tmp_path / "c.csv"), "--design",
                                    str(tmp_path / "report.json"), "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    j = json.loads(res.stdout)
    m, p = j["photos"][0], j["predictions"][0]
    assert p["phi_deg"] == pytest.approx(st.phi_deg, abs=1e-9)
    assert m["phi_deg"] == pytest.approx(st.phi_deg, abs=1.5)
    assert m["convex_face"] == "top" and p["profile_rms_mm"] < 0.3
    png = out.parent / "fe.overlay.png"
    img = cv2.imread(str(png))
    assert img is not None and img.shape[:2] == cv2.imread(str(photo)).shape[:2]


# --- start-up imports -------------------------------------------------------------------------
def test_help_predict_build_do_not_import_cv2(tmp_path):
    code = ("import sys; from click.testing import CliRunner; from moldgen.cli import main\n"
            "for args in (['--help'], ['predict', '--theta', '-1.5', '--json'],\n"
            f"             ['build', '--template', 'adhesion', '--parts', 'top', '--format', 'stl', '--out', {str(tmp_path / 'b')!r}]):\n"
            "    r = CliRunner().invoke(main, args); assert r.exit_code == 0, (args, r.output)\n"
            "bad = [m for m in sys.modules if m.split('.')[0] in ('cv2', 'skimage')"
            " or m.startswith('moldgen.measure')]\n"
            "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300)


# --- round trip -------------------------------------------------------------------------------
@pytest.mark.slow
def test_round_trip_photos_to_material(tmp_path, monkeypatch):
    """Photos of the FE's deformed sections for a known material (the default x 1.3) ->
    measure -> CSV -> calibrate actuator (from the default material) -> material.toml: mu0
    within 10 % of the truth (the sheet's stiffness is not fitted: three angles carry one
    constant)."""
    import dataclasses

    monkeypatch.setenv("MOLDGEN_CACHE_DIR", str(tmp_path / "cache"))
    from moldgen.simulate import run
    from moldgen.simulate.material import DEFAULT_MATERIAL, load_material, material
    from moldgen.spec.designspec import DesignSpec

    spec = DesignSpec()
    truth = material(DEFAULT_MATERIAL).scaled(1.3)
    loads = [5.0, 10.0, 15.0]
    sim = run.simulate(spec, pressures=loads, material=truth, h=1.5)
    assert sim.stopped is None
    rows = ["photo,pressure_kpa"]
    photos = []
    for i, st in enumerate(sim.steps):
        sec = mr.fe_section(st.outline[0])
        cam, mx = mr.framed_camera(spec.R, spec.h_s + spec.h_f, width=3000, yaw=2.0 - i,
                                   pitch=1.0, k1=-0.02)
        sc = mr.Scene(body=mr.axisymmetric(sec), rings=mr.rings_of(sec), marker_at=(mx, 0.0))
        p = tmp_path / f"p{i}.jpg"
        mr.render(sc, cam, blur=1.2, noise=3.0, quality=90, seed=i, path=p)
        photos.append(str(p))
        rows.append(f"p{i}.jpg,{st.pressure_kpa:g}")
    (tmp_path / "photos.csv").write_text("\n".join(rows) + "\n")
    (tmp_path / "report.json").write_text(json.dumps({"spec": spec.to_dict()}))
    csv_path = tmp_path / "m" / "measured.csv"
    r = CliRunner().invoke(main, ["measure", *photos, "--marker-mm", "30", "--conditions",
                                  str(tmp_path / "photos.csv"), "--out", str(csv_path), "--json"])
    assert r.exit_code == 0, r.output
    measured = json.loads(r.stdout)["photos"]
    for m, st in zip(measured, sim.steps):
        print(f"P {st.pressure_kpa:g} kPa: FE phi {st.phi_deg:.2f}, measured {m['phi_deg']:.2f} "
              f"+- {2 * m['phi_u_deg']:.2f}")
    r = CliRunner().invoke(main, ["calibrate", "actuator", str(csv_path), "--design",
                                  str(tmp_path / "report.json"), "--mesh-size", "1.5",
                                  "--no-fit-sheet", "--out",
                                  str(tmp_path / "cal")])
    assert r.exit_code == 0, r.output
    fitted = load_material(str(tmp_path / "cal" / "material.toml"))
    print(f"mu0: truth {truth.mu0:.4g} kPa, fitted {fitted.mu0:.4g} kPa "
          f"({100 * (fitted.mu0 / truth.mu0 - 1):+.1f} %)")
    assert fitted.mu0 == pytest.approx(truth.mu0, rel=0.10)
    assert dataclasses.is_dataclass(fitted)


# --- the photo kit ----------------------------------------------------------------------------
def _raster(rects, px_per_mm: float, size_mm) -> np.ndarray:
    """White page with black rectangles (x, y, w, h in mm, y down) drawn at px_per_mm."""
    from PIL import Image, ImageDraw

    W, H = (int(round(v * px_per_mm)) for v in size_mm)
    img = Image.new("L", (W, H), 255)
    d = ImageDraw.Draw(img)
    for x, y, w, h in rects:
        d.rectangle([x * px_per_mm, y * px_per_mm, (x + w) * px_per_mm - 1,
                     (y + h) * px_per_mm - 1], fill=0)
    return np.asarray(img)


def _detect(img):
    det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50),
                                  cv2.aruco.DetectorParameters())
    corners, ids, _ = det.detectMarkers(img)
    assert ids is not None and len(ids) == 1
    c = corners[0].reshape(4, 2)
    return int(np.ravel(ids)[0]), float(np.mean(np.linalg.norm(c - np.roll(c, -1, 0), axis=1)))


def test_photo_kit(tmp_path):
    """The sheet's marker (SVG and PDF, read back by their own rectangles) is ArUco 4x4_50 id 0
    at the stated side, 1:1, with a 50 mm bar; the stand is a closed solid whose card slot's
    front wall is the plane y = 0 (the axis plane facing the camera)."""
    import trimesh

    from moldgen.measure.kit import stand_geometry

    res = CliRunner().invoke(main, ["measure", "--kit", str(tmp_path / "kit"), "--marker-mm",
                                    "40"])
    assert res.exit_code == 0, res.output
    kit = tmp_path / "kit"
    svg = (kit / "photo-sheet.svg").read_text()
    assert "side 40 mm" in svg
    rects = [tuple(float(v) for v in m.groups()) for m in re.finditer(
        r'<rect x="([\d.]+)" y="([\d.]+)" width="([\d.]+)" height="([\d.]+)" fill="black"', svg)]
    bar = [r for r in rects if r[2] == 50.0]
    assert len(bar) == 1 and bar[0][3] == 3.0
    cells = [r for r in rects if r not in bar]
    assert all(abs(w - 40 / 6) < 1e-3 and abs(h - 40 / 6) < 1e-3 for _, _, w, h in cells)
    mid, side = _detect(_raster(cells, 10.0, (210, 297)))
    assert mid == 0 and side == pytest.approx(400.0, abs=3.0)
    # the PDF: the same cells in points (72 per inch), y up from the page's bottom
    pdf = (kit / "photo-sheet.pdf").read_bytes()
    assert pdf.startswith(b"%PDF-1.4") and pdf.rstrip().endswith(b"%%EOF")
    k = 72 / 25.4
    pr = [tuple(float(v) for v in m.groups()) for m in re.finditer(
        rb"([\d.]+) ([\d.]+) ([\d.]+) ([\d.]+) re f", pdf)]
    pcells = [(x / k, 297 - (y + h) / k, w / k, h / k) for x, y, w, h in pr
              if abs(w / k - 40 / 6) < 1e-3]
    assert len(pcells) == len(cells)
    assert any(abs(w / k - 50) < 1e-3 and abs(h / k - 3) < 1e-3 for _, _, w, h in pr)
    assert _detect(_raster(pcells, 10.0, (210, 297)))[0] == 0
    # the stand
    mesh = trimesh.load(kit / "photo-stand.stl")
    assert mesh.is_watertight and mesh.volume > 0
    g = stand_geometry(None, 40.0)
    x = g["card_x0"] + 0.5 * g["card_w"]
    import manifold3d as m3d

    solid = m3d.Manifold(m3d.Mesh(vert_properties=np.asarray(mesh.vertices, np.float32),
                                  tri_verts=np.asarray(mesh.faces, np.uint32)))

    def filled(p):      # a 0.2 mm cube at p: how much of it is stand
        cube = m3d.Manifold.cube((0.2, 0.2, 0.2), True).translate(tuple(p))
        return (solid ^ cube).volume() / 0.008
    probe = [(x, -0.15, 8.0), (x, 0.15, 8.0), (x, 0.15, 2.0)]
    fills = [filled(p) for p in probe]
    assert fills == pytest.approx([1.0, 0.0, 1.0], abs=1e-6)   # wall in front, slot, floor
    md = (kit / "photo-kit.md").read_text()
    assert "## Measure (moldgen measure)" in md and "edge-on" in md
