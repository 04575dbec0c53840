"""The build's own mesh I/O: binary STL written and re-read with numpy, welded as a slicer does,
and a core-spec 3MF -- each checked against an independent reader (trimesh for the STL, the 3MF
Consortium's lib3mf in strict mode and trimesh for the 3MF)."""

from __future__ import annotations

import io
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from moldgen.files import checks
from moldgen.files import export
from moldgen.files import stl
from moldgen.files import threemf
from moldgen.errors import GeometryError
from moldgen.geometry import kernel as K
from mould_helpers import template_spec


def _parts():
    """Float32 arrays of real parts (moulds, assistor, fins) and simple solids, by name."""
    from moldgen.geometry import assistor, fins, moulds
    from moldgen.geometry.layout import layout_from_spec

    grip, swim = template_spec("gripper"), template_spec("swimmer")
    solids = {
        "top_mould": moulds.top_mould(grip, layout_from_spec(grip)).solid,
        "bottom_mould": moulds.bottom_mould(swim).solid,
        "assistor": assistor.assistor(grip),
        "fins": fins.fin(swim),
        "sphere": K.Manifold.sphere(20.0, 96).translate((50.0, 60.0, 20.0)),
        "torus": (K.cylinder(10, 0, 5, 0.05, "t", "o") - K.cylinder(5, -1, 6, 0.05, "t", "i")),
    }
    return {name: K.float32_arrays(s) for name, s in solids.items()}


PARTS = _parts()
#: genus of the parts that have holes: the top mould's pin bore through its wall, the swimmer
#: fins' two keying holes; every other part of a build is checked at genus 0
GENUS = {"torus": 1, "top_mould": 1, "fins": 2}


def _trimesh_read(data: bytes) -> trimesh.Trimesh:
    return trimesh.load(io.BytesIO(data), file_type="stl", process=True, force="mesh")


@pytest.mark.parametrize("name", list(PARTS))
def test_numpy_stl_round_trip_agrees_with_trimesh(name):
    """Our reader + weld and trimesh's reader (process=True) see the same mesh in the bytes."""
    v32, f = PARTS[name]
    data = export.stl_bytes(v32, f)
    assert len(data) == 84 + 50 * len(f)
    v, ff = stl.read_welded(data)
    tm = _trimesh_read(data)
    assert len(ff) == len(tm.faces) == len(f)
    assert len(v) == len(tm.vertices) == len(v32)  # manifold's vertices are distinct in float32
    er = checks.edge_report(ff)
    assert (er["boundary_edges"] == 0 and er["nonmanifold_edges"] == 0) == tm.is_watertight
    assert (er["misoriented_edges"] == 0) == tm.is_winding_consistent
    assert checks.signed_volume(v, ff) == pytest.approx(tm.volume, rel=1e-9)
    assert checks.body_count(ff) == tm.body_count
    assert 2 - 2 * checks.genus(v, ff) == tm.euler_number
    st = checks.check_stl_roundtrip(data, name, expected_genus=GENUS.get(name, 0))
    assert st.triangles == len(tm.faces)
    assert st.volume_mm3 == pytest.approx(tm.volume, rel=1e-9)
    assert np.allclose(st.bbox_mm, tm.bounds, rtol=0, atol=0)
    # the welded vertices are the file's float32 values, exactly
    assert np.array_equal(np.sort(v.view([("x", "<f4"), ("y", "<f4"), ("z", "<f4")]), axis=0),
                          np.sort(tm.vertices.astype(np.float32)
                                  .view([("x", "<f4"), ("y", "<f4"), ("z", "<f4")]), axis=0))


def test_round_trip_accepts_bytes_file_and_path(tmp_path):
    v32, f = PARTS["assistor"]
    data = export.stl_bytes(v32, f)
    path = tmp_path / "a.stl"
    path.write_bytes(data)
    stats = [checks.check_stl_roundtrip(src, "assistor")
             for src in (data, bytearray(data), io.BytesIO(data), str(path), path)]
    assert all(s == stats[0] for s in stats)
    assert stats[0].triangles == len(f) and stats[0].bodies == 1 and stats[0].genus == 0


def test_round_trip_rejects_incomplete_bytes():
    v32, f = PARTS["assistor"]
    data = export.stl_bytes(v32, f)
    for bad, words in ((data[:-1], "truncated"), (data + b"\0", "1 bytes too long"),
                       (data[:50], "shorter than the 84-byte header")):
        with pytest.raises(GeometryError, match=words) as err:
            checks.check_stl_roundtrip(bad, "assistor")
        assert err.value.part == "assistor" and "after STL re-read" in err.value.check


def test_weld_merges_equal_float32_values_only():
    """-0.0 and 0.0 are one vertex; neighbouring float32 values stay two (no tolerance)."""
    x = np.float32(30.0)
    nxt = np.nextafter(x, np.float32(100.0))
    tri = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, x, 0.0]],
                    [[-0.0, 0.0, -0.0], [0.0, nxt, 0.0], [1.0, 0.0, 0.0]]], np.float32)
    v, f = stl.weld(tri)
    assert len(v) == 4
    assert f[0, 0] == f[1, 0] and f[0, 1] == f[1, 2] and f[0, 2] != f[1, 1]
    assert np.array_equal(v[f], tri + np.float32(0.0))


def test_float32_collapse_fails_like_trimesh_sees_it():
    """A sliver whose apex rounds onto its base in float32: trimesh's reading of the same bytes
    is not a clean closed mesh either, and the round trip raises."""
    vv = np.array([[0, 30, 0], [100, 30, 0], [50, 30 + 5e-7, 0], [50, 50, 50]], float)
    ff = np.array([[0, 2, 1], [0, 3, 2], [2, 3, 1], [0, 1, 3]])
    if checks.signed_volume(vv, ff) < 0:
        ff = ff[:, ::-1]
    data = export.stl_bytes(vv, ff)
    tm = _trimesh_read(data)
    v, f = stl.read_welded(data)
    areas = checks.triangle_areas(v, f)
    assert (areas < 1e-9).sum() == (tm.area_faces < 1e-9).sum() >= 1
    with pytest.raises(GeometryError, match="zero-area|watertight"):
        checks.check_stl_roundtrip(data, "sliver")


def test_body_count_against_trimesh_graph():
    """Connected components of several disjoint and touching solids (trimesh's count, from
    its own face-adjacency graph, is the independent computation)."""
    cubes = [K.Manifold.cube((2, 2, 2)).translate((3.0 * i, 0, 0)) for i in range(7)]
    v, f = K.float32_arrays(K.union(cubes, "cubes", "union"))
    tm = trimesh.Trimesh(v, f, process=False)
    assert checks.body_count(f) == len(tm.split(only_watertight=False)) == 7
    # shuffled face order and vertex numbering change nothing
    rng = np.random.default_rng(0)
    perm = rng.permutation(len(v))
    f2 = np.argsort(perm)[f][rng.permutation(len(f))]
    assert checks.body_count(f2) == 7
    assert checks.body_count(np.zeros((0, 3), int)) == 0


# --- 3MF -----------------------------------------------------------------------------------

def _objects():
    names = ["top_mould", "bottom_mould", "assistor_1", "assistor_2", "assistor & <clip>"]
    keys = ["top_mould", "bottom_mould", "assistor", "assistor", "assistor"]
    offsets = [(0.0, 0.0), (90.5, 0.0), (0.0, 90.25), (30.0, 90.25), (60.0, 1e-5)]
    return [(n, *PARTS[k], off) for n, k, off in zip(names, keys, offsets)]


def _lib3mf_strict(data: bytes):
    lib3mf = pytest.importorskip("lib3mf")
    wrapper = lib3mf.Wrapper()
    model = wrapper.CreateModel()
    reader = model.QueryReader("3mf")
    reader.SetStrictModeActive(True)
    reader.ReadFromBuffer(bytearray(data))
    warnings = [reader.GetWarning(i) for i in range(reader.GetWarningCount())]
    return lib3mf, model, warnings


def test_3mf_reads_clean_in_lib3mf_strict_mode():
    objs = _objects()
    data = export.threemf_bytes(objs, title="gripper & co")
    lib3mf, model, warnings = _lib3mf_strict(data)
    assert warnings == []
    assert model.GetUnit() == lib3mf.ModelUnit.MilliMeter
    items = model.GetBuildItems()
    seen = {}
    while items.MoveNext():
        item = items.GetCurrent()
        obj = model.GetMeshObjectByID(item.GetObjectResourceID())
        fields = item.GetObjectTransform().Fields
        vs = np.array([list(p.Coordinates) for p in obj.GetVertices()], np.float32)
        ts = np.array([list(t.Indices) for t in obj.GetTriangleIndices()])
        seen[obj.GetName()] = (vs, ts, (fields[3][0], fields[3][1], fields[3][2]))
    assert list(seen) == [o[0] for o in objs]  # one build item per object, in order, named
    for name, v, f, (dx, dy) in objs:
        vs, ts, move = seen[name]
        assert np.array_equal(vs, v) and np.array_equal(ts, f)  # float32 exactly
        assert move == pytest.approx((dx, dy, 0.0), rel=1e-7, abs=1e-12)


def test_strict_read_catches_a_foreign_extension_attribute():
    """The strict check can fail: an extension attribute whose extension is not declared as
    required (trimesh's writer puts the production extension's p:UUID on objects) is an
    error in strict mode."""
    import zipfile

    data = export.threemf_bytes(_objects()[:1])
    src = zipfile.ZipFile(io.BytesIO(data))
    model = src.read(threemf.MODEL_PART).decode()
    model = model.replace('xmlns="', 'xmlns:p="http://schemas.microsoft.com/3dmanufacturing/'
                          'production/2015/06" xmlns="', 1)
    model = model.replace('type="model">', 'type="model" p:UUID="not-a-uuid">', 1)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name in src.namelist():
            z.writestr(name, model if name == threemf.MODEL_PART else src.read(name))
    lib3mf = pytest.importorskip("lib3mf")
    with pytest.raises(lib3mf.ELib3MFException):
        _lib3mf_strict(buf.getvalue())


def test_3mf_read_back_by_trimesh_and_by_us():
    objs = _objects()
    data = export.threemf_bytes(objs, title="t")
    assert export.read_3mf_names(data) == {n: len(f) for n, _, f, _ in objs}
    scene = trimesh.load(io.BytesIO(data), file_type="3mf", force="scene")
    assert scene.units in ("millimeter", "millimeters", "mm")
    assert {n: len(g.faces) for n, g in scene.geometry.items()} == \
        {n: len(f) for n, _, f, _ in objs}
    for name, v, f, (dx, dy) in objs:
        transform, geom = scene.graph[name]
        assert np.allclose(transform[:3, 3], (dx, dy, 0.0), rtol=1e-12, atol=1e-12)
        assert np.array_equal(scene.geometry[geom].vertices.astype(np.float32), v)
    assert export.threemf_bytes(objs, title="t") == data  # reproducible bytes


def test_build_path_imports_no_trimesh_scipy_networkx_lxml(tmp_path):
    """A full gripper build (STL + 3MF, every check) in a fresh process loads none of them (nor
    numpy.ma, which numpy itself does not import, beyond what numpy + manifold3d import)."""
    code = (
        "import sys\n"
        "import numpy, manifold3d\n"
        "base = set(sys.modules)\n"
        "from moldgen.build import build_design\n"
        "from moldgen.spec.designspec import load_template\n"
        f"build_design(load_template('gripper'), {str(tmp_path / 'g')!r}, force=True, verify=False)\n"
        "heavy = ('trimesh', 'scipy', 'networkx', 'lxml', 'lib3mf', 'numpy.ma')\n"
        "print(sorted(m for m in set(sys.modules) - base\n"
        "             if m.split('.')[0] in heavy or m.startswith(heavy)))\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"


def test_a_mesh_the_kernel_rejects_is_a_geometry_error_naming_the_part():
    """An open surface (two triangles sharing one edge) is not a 2-manifold: manifold3d 3.5
    leaves it in ``status()``, 4.0 raises ManifoldError; either way one GeometryError naming
    the part and the step."""
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    f = np.array([[0, 1, 2], [0, 1, 3]])
    with pytest.raises(GeometryError, match=r"'pin'.*kernel status after mesh import"):
        K.from_arrays(v, f, "pin", "mesh import")


def test_3mf_prediction_metadata_reads_clean_in_lib3mf_strict_mode():
    """The design's as-built prediction as namespaced <metadata> (3MF core specification:
    names outside the well-known set are namespace-qualified): lib3mf's strict reader takes it
    without a warning and gives back each name, namespace and value."""
    from moldgen.files import threemf

    meta = {"phi_deg": "4.0622", "condition": "4 mL", "cavity_volume_ml": "1.8000"}
    data = export.threemf_bytes(_objects(), title="gripper", metadata=meta)
    lib3mf, model, warnings = _lib3mf_strict(data)
    assert warnings == []
    group = model.GetMetaDataGroup()
    got = {group.GetMetaData(i).GetName(): (group.GetMetaData(i).GetNameSpace(),
                                            group.GetMetaData(i).GetValue())
           for i in range(group.GetMetaDataCount())}
    for k, v in meta.items():
        assert got[k] == (threemf.MOLDGEN_NS, v)
    assert got["Title"] == ("", "gripper")
