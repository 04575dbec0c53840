"""build_design: files, report, up-to-date, only what is asked, nothing left on failure."""

import hashlib
import json
import subprocess
import sys
import zipfile

import pytest

import moldgen
from moldgen import build as B
from moldgen import constants as C
from moldgen.build import VOLUME_RTOL
from moldgen.errors import GeometryError, SpecError
from moldgen.spec.designspec import DesignSpec
from mould_helpers import template_spec

GRIPPER = dict(theta=-1.5, rin=0.5)


def sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def gripper_build(tmp_path_factory):
    out = tmp_path_factory.mktemp("gripper") / "design"
    spec = DesignSpec(**GRIPPER)
    return spec, out, B.build_design(spec, out)


def test_files_and_report(gripper_build):
    spec, out, res = gripper_build
    rep = res.to_dict()
    on_disk = json.loads((out / "report.json").read_text())
    assert on_disk["spec_digest"] == rep["spec_digest"] == spec.digest(moldgen.__version__)
    # pin: the top's insert; the coupon only with the plate (or --parts coupon)
    assert set(rep["parts"]) == {"top_mould", "bottom_mould", "assistor", "port_pin"}
    assert rep["parts_requested"] == ["top", "bottom", "assistor", "pin"]
    for key, part in rep["parts"].items():
        f = out / part["file"]
        assert f.is_file() and part["file"] == f.name  # relative to the report
        assert part["sha256"] == sha(f)
        assert part["triangles"] > 0 and part["volume_mm3"] > 0
        lo, hi = part["bbox_mm"]
        assert all(h - l <= b for l, h, b in zip(lo, hi, C.ULTIMAKER2P_BUILD_MM))
    for key in ("top_mould", "bottom_mould"):
        cav = rep["parts"][key]["cavity"]
        assert set(cav) >= {"center_xy_mm", "floor_z_mm", "brim_z_mm", "radius_mm",
                            "core_radius_mm"}
        assert abs(rep["parts"][key]["cast_volume_rel_err"]) < VOLUME_RTOL
    assert rep["parts"]["assistor"]["count"] == 3
    pred = rep["prediction"]
    for key in ("phi_deg", "dome_height_mm", "cavity_volume_ml"):   # the moulds as built
        assert isinstance(pred[key], float)
    assert pred["phi_deg"] == {p["label"]: p for p in rep["as_built"]["points"]}["4 mL"]["phi_deg"]
    for key in ("phi_deg", "phi_deg_thin", "phi_deg_composite", "dome_height_mm",
                "cavity_volume_ml"):                                   # the plate block
        assert isinstance(pred["plate"][key], float)
    # every STL's header and the 3MF's metadata carry the as-built headline
    import re
    import zipfile

    for part in rep["parts"].values():
        head = (out / part["file"]).read_bytes()[:80].decode("ascii")
        phi, cav = re.search(r"phi (-?[0-9.]+) deg, cavity (-?[0-9.]+) mL", head).groups()
        assert float(phi) == pytest.approx(pred["phi_deg"], abs=0.005)
        assert float(cav) == pytest.approx(pred["cavity_volume_ml"], abs=0.005)
    with zipfile.ZipFile(out / rep["3mf"]["file"]) as z:
        xml = z.read("3D/3dmodel.model").decode()
    meta = dict(re.findall(r'<metadata name="moldgen:([a-z_]+)">([^<]*)</metadata>', xml))
    assert float(meta["phi_deg"]) == pytest.approx(pred["phi_deg"], abs=1e-4)
    assert float(meta["cavity_volume_ml"]) == pytest.approx(pred["cavity_volume_ml"], abs=1e-4)
    assert meta["condition"] == "4 mL"
    for key in ("r_start_mm", "r_end_mm", "pitch_mm", "width_mm", "height_start_mm",
                "height_end_mm", "volume_ml", "turns"):
        assert key in rep["channel"]
    sil = rep["silicone"]
    assert sil["top"]["mass_g"] == pytest.approx(sil["top"]["volume_ml"] *
                                                 C.ECOFLEX_0050_DENSITY_G_CM3)
    assert sil["top"]["volume_ml"] == pytest.approx(rep["parts"]["top_mould"]["cast_volume_ml"],
                                                    rel=VOLUME_RTOL)
    assert rep["tool_version"] == moldgen.__version__
    assert rep["tolerance_mm"] == spec.tolerance
    assert rep["spec"] == spec.to_dict()
    assert rep["up_to_date"] is False
    # exactly the listed files (no temporaries) are in the directory
    assert sorted(p.name for p in out.iterdir()) == sorted([*rep["files"], "report.json"])
    assert all(rep["files"][n] == sha(out / n) for n in rep["files"])


def test_3mf_named_objects_in_mm(gripper_build):
    spec, out, res = gripper_build
    rep = res.to_dict()
    with zipfile.ZipFile(out / rep["3mf"]["file"]) as z:
        model = z.read("3D/3dmodel.model").decode()
    assert 'unit="millimeter"' in model
    for name in ("top_mould", "bottom_mould", "assistor_1", "assistor_2", "assistor_3"):
        assert f'name="{name}"' in model


def test_stls_rechecked_from_disk(gripper_build):
    from moldgen.files import checks

    _, out, res = gripper_build
    rep = res.to_dict()
    for key, part in rep["parts"].items():
        # genus: the top mould has the pin's bore through its wall
        genus = {"top_mould": 1}.get(key, 0)
        st = checks.check_stl_roundtrip(out / part["file"], key, expected_genus=genus)
        assert st.triangles == part["triangles"] and st.genus == genus and st.bodies == 1


def test_up_to_date_does_no_csg(gripper_build, monkeypatch):
    spec, out, res = gripper_build
    rep = res.to_dict()
    from moldgen.geometry import moulds

    def boom(*a, **k):
        raise AssertionError("CSG ran for an up-to-date build")

    monkeypatch.setattr(moulds, "top_mould", boom)
    monkeypatch.setattr(B, "_prediction", boom)
    monkeypatch.setattr("moldgen.simulate.verdict.as_built", boom)  # nor the section FE
    again = B.build_design(spec, out).to_dict()
    assert again["up_to_date"] is True
    assert again["files"] == rep["files"] and again["as_built"] == rep["as_built"]
    # a spec passed as a dict (what catalogue workers send) is the same design
    assert B.build_design(spec.to_dict(), out).up_to_date is True


def test_rebuilds_when_needed(tmp_path):
    spec = DesignSpec(R=20.0, theta=1.0)
    out = tmp_path / "d"
    first = B.build_design(spec, out, parts=["top", "bottom"], verify=False).to_dict()
    # a tampered file is rebuilt
    f = out / first["parts"]["bottom_mould"]["file"]
    f.write_bytes(b"garbage")
    second = B.build_design(spec, out, parts=["top", "bottom"], verify=False).to_dict()
    assert second["up_to_date"] is False and sha(f) == first["parts"]["bottom_mould"]["sha256"]
    # other parts: a rebuild, and the files of parts no longer built are removed
    third = B.build_design(spec, out, parts=["top"], formats=["stl"], verify=False).to_dict()
    assert third["up_to_date"] is False
    assert not f.exists()
    assert sorted(p.name for p in out.iterdir()) == sorted([*third["files"], "report.json"])
    # a changed spec is rebuilt; force rebuilds an unchanged one
    assert B.build_design(DesignSpec(R=20.0, theta=1.5), out, parts=["top"],
                          formats=["stl"], verify=False).up_to_date is False
    assert B.build_design(DesignSpec(R=20.0, theta=1.5), out, parts=["top"], formats=["stl"],
                          force=True, verify=False).up_to_date is False


def test_only_3mf(tmp_path):
    rep = B.build_design(DesignSpec(R=20.0), tmp_path / "x", parts="top", formats="3mf", verify=False).to_dict()
    assert [p.name for p in (tmp_path / "x").iterdir() if p.suffix == ".stl"] == []
    assert rep["parts"]["top_mould"]["file"].endswith(".3mf")


def test_swimmer_fins(tmp_path):
    rep = B.build_design(template_spec("swimmer"), tmp_path / "s", verify=False).to_dict()
    assert set(rep["parts"]) == {"top_mould", "bottom_mould", "fins", "port_pin"}
    fins = rep["parts"]["fins"]
    assert fins["count"] == 8 and (tmp_path / "s" / fins["svg"]).is_file()


@pytest.mark.parametrize("kw, parts, param", [
    (dict(), ["lid"], "--parts"),
    (dict(), ["assistor"], "--assistors"),  # a disk has no assistors unless asked
    (dict(), ["fins"], "--fins"),
])
def test_bad_parts(tmp_path, kw, parts, param):
    with pytest.raises(SpecError) as err:
        B.build_design(DesignSpec(**kw), tmp_path / "o", parts=parts, verify=False)
    assert err.value.param == param
    assert not (tmp_path / "o").exists()


def test_bad_format(tmp_path):
    with pytest.raises(SpecError, match="--format"):
        B.build_design(DesignSpec(), tmp_path / "o", formats=["obj"], verify=False)


def test_too_big_for_the_printer(tmp_path):
    with pytest.raises(SpecError) as err:
        B.build_design(DesignSpec(R=120.0), tmp_path / "o", verify=False)
    assert err.value.param == "--R" and "Ultimaker" in str(err.value)
    assert not (tmp_path / "o").exists()


def test_failed_part_leaves_nothing(tmp_path, monkeypatch):
    from moldgen.geometry import assistor

    def broken(spec):
        raise GeometryError("assistor", "kernel status after profile extrusion", "boom")

    monkeypatch.setattr(assistor, "assistor", broken)
    out = tmp_path / "new" / "dir"
    with pytest.raises(GeometryError, match="assistor"):
        B.build_design(DesignSpec(**GRIPPER), out, verify=False)
    assert not (tmp_path / "new").exists()


def test_failed_write_leaves_nothing(tmp_path, monkeypatch):
    from moldgen.files import export

    calls = []
    real_add = export.Staging.add

    def flaky(self, name, data):
        calls.append(name)
        if len(calls) == 3:
            raise OSError("disk full")
        return real_add(self, name, data)

    monkeypatch.setattr(export.Staging, "add", flaky)
    out = tmp_path / "o"
    with pytest.raises(OSError):
        B.build_design(DesignSpec(R=20.0), out, verify=False)
    assert not out.exists()
    # an existing directory with an older build keeps its files and loses no temporaries
    monkeypatch.setattr(export.Staging, "add", real_add)
    B.build_design(DesignSpec(R=20.0), out, verify=False)
    before = {p.name: sha(p) for p in out.iterdir()}
    calls.clear()
    monkeypatch.setattr(export.Staging, "add", flaky)
    with pytest.raises(OSError):
        B.build_design(DesignSpec(R=20.0, theta=2.0), out, verify=False)
    assert {p.name: sha(p) for p in out.iterdir()} == before


def test_builds_only_what_is_asked(tmp_path):
    """Building the bottom mould imports neither the assistor nor the fins builder; an
    up-to-date build imports no CAD kernel at all."""
    code = f"""
import sys
from moldgen.build import build_design
from moldgen.spec.designspec import DesignSpec
build_design(DesignSpec(rin=0.5), {str(tmp_path / 'b')!r}, parts=['bottom'], formats=['stl'], verify=False)
bad = [m for m in ('moldgen.geometry.assistor', 'moldgen.geometry.fins') if m in sys.modules]
assert not bad, bad
"""
    subprocess.run([sys.executable, "-c", code], check=True)
    code = f"""
import sys
from moldgen.build import build_design
from moldgen.spec.designspec import DesignSpec
rep = build_design(DesignSpec(rin=0.5), {str(tmp_path / 'b')!r}, parts=['bottom'], formats=['stl'], verify=False)
assert rep.up_to_date
bad = [m for m in ('manifold3d', 'trimesh', 'moldgen.geometry.moulds', 'moldgen.model')
       if m in sys.modules]
assert not bad, bad
"""
    subprocess.run([sys.executable, "-c", code], check=True)


def test_result_is_typed_and_its_dict_is_the_report(gripper_build):
    spec, out, res = gripper_build
    assert isinstance(res, B.BuildResult) and res.spec == spec and not res.up_to_date
    assert res.to_dict() == json.loads((out / "report.json").read_text())
    assert [p.name for p in res.parts] == ["top", "bottom", "assistor", "pin"]
    top = res.part("top_mould")
    assert top is res.part("top") and top.vertices.dtype.name == "float32"
    assert top.stats.triangles == len(top.faces)
    assert res.part("assistor").copies == spec.assistor_count
    # one manifest: every file made, by the sha256 of the bytes written
    assert set(res.files) == set(res.manifest) == set(res.to_dict()["files"])
    for name, data in res.files.items():
        assert hashlib.sha256(data).hexdigest() == res.manifest[name] == sha(out / name)


def test_up_to_date_helper(gripper_build):
    spec, out, res = gripper_build
    done = B.up_to_date(out, spec)
    assert done is not None and done.up_to_date and done.manifest == res.manifest
    assert B.up_to_date(out, spec, B.BuildOptions(plate=True)) is None
    assert B.up_to_date(out, spec, B.BuildOptions(parts=("top",))) is None


def test_one_layout_and_one_prediction_per_build(tmp_path, monkeypatch):
    """The plate, the pictures and the report come from the layout and the prediction the
    parts were built from: each is computed once, and nothing is written without ``out``."""
    import moldgen.model
    from moldgen.geometry import layout

    calls = {"layout": 0, "predict": 0}

    def counted(key, fn):
        def wrapper(*a, **k):
            calls[key] += 1
            return fn(*a, **k)
        return wrapper

    monkeypatch.setattr(layout, "layout_from_spec", counted("layout", layout.layout_from_spec))
    spec = DesignSpec(R=30.0, rin=0.5)
    real_predict = moldgen.model.predict_profile

    def predict(s, *a, **k):  # the plate model of the design's one prediction
        if s == spec:
            calls["predict"] += 1
        return real_predict(s, *a, **k)

    monkeypatch.setattr(moldgen.model, "predict_profile", predict)
    monkeypatch.chdir(tmp_path)
    res = B.build_design(spec, plate=True, preview=True, verify=False)
    assert calls == {"layout": 1, "predict": 1}
    assert list(tmp_path.iterdir()) == []
    names = set(res.files)
    assert {"preview_layout.svg", "preview_profile.svg"} <= names
    assert {f"{res.spec.name}-plate.3mf", f"{res.spec.name}-plate.stl"} <= names
    assert res.to_dict()["preview"] == {"layout": "preview_layout.svg",
                                        "profile": "preview_profile.svg"}


def test_module_is_the_api_function(tmp_path):
    from moldgen import build

    res = build(DesignSpec(R=20.0), out=tmp_path / "api", parts="top", formats="stl", verify=False)
    assert res.to_dict() == json.loads((tmp_path / "api" / "report.json").read_text())
    assert build(DesignSpec(R=20.0), out=tmp_path / "api", parts="top",
                 formats="stl", verify=False).up_to_date
