"""``moldgen check FILE``: defects named, non-zero exit; every file moldgen writes passes."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner

from moldgen.cli import main
from moldgen.errors import MoldgenError
from moldgen.files.filecheck import check_file, thickness_samples, winding_defects


def run(*args):
    return CliRunner().invoke(main, ["check", *args])


def _cube(size=(20.0, 20.0, 10.0)):
    return trimesh.creation.box(size)


def _without_top_face(m):
    keep = ~np.isclose(m.face_normals[:, 2], 1.0)
    assert (~keep).sum() == 2  # the two triangles of one face of the cube
    return trimesh.Trimesh(m.vertices, m.faces[keep], process=False)


def test_cube_with_one_face_removed_fails_naming_the_defect(tmp_path):
    path = tmp_path / "open_cube.stl"
    _without_top_face(_cube()).export(path)
    res = run(str(path))
    assert res.exit_code == 1, res.output
    assert "DEFECT: not watertight: 4 open edges" in res.output
    assert "FAIL: 1 defect" in res.output
    assert "Traceback" not in res.output


def test_good_cube_passes(tmp_path):
    path = tmp_path / "cube.stl"
    _cube().export(path)
    res = run(str(path))
    assert res.exit_code == 0, res.output
    assert "OK: watertight" in res.output


def test_flipped_triangle_and_inside_out(tmp_path):
    m = _cube()
    faces = m.faces.copy()
    faces[0] = faces[0][::-1]
    flipped = trimesh.Trimesh(m.vertices, faces, process=False)
    assert any("inconsistent winding" in d for d in winding_defects(flipped))
    inv = _cube()
    inv.invert()
    assert any("inside out" in d for d in winding_defects(inv))
    p1, p2 = tmp_path / "flipped.stl", tmp_path / "inverted.stl"
    flipped.export(p1)
    inv.export(p2)
    res = run(str(p1), str(p2))
    assert res.exit_code == 1
    assert "inconsistent winding" in res.output and "inside out" in res.output


def test_degenerate_triangles(tmp_path):
    m = _cube()
    v = np.vstack([m.vertices, [[0.0, 0.0, 20.0], [1.0, 0.0, 20.0], [2.0, 0.0, 20.0]]])
    f = np.vstack([m.faces, [[8, 9, 10]]])  # a zero-area (collinear) triangle, loose
    path = tmp_path / "degenerate.stl"
    trimesh.Trimesh(v, f, process=False).export(path)
    rep = check_file(path)
    assert any("degenerate" in d for d in rep.defects), rep.defects
    res = run(str(path))
    assert res.exit_code == 1 and "degenerate" in res.output


@pytest.mark.parametrize("size, words", [((300.0, 20.0, 5.0), "77.0 mm too large"),
                                          ((10.0, 10.0, 210.0), "5.0 mm over")])
def test_larger_than_the_printer(tmp_path, size, words):
    path = tmp_path / "big.stl"
    _cube(size).export(path)
    res = run(str(path))
    assert res.exit_code == 1
    assert "does not fit the Ultimaker 2+ build volume" in res.output and words in res.output


def test_rotated_footprint_fits(tmp_path):
    # 220 x 30 fits either way on the square bed; a long diagonal part is the slicer's call
    path = tmp_path / "long.stl"
    _cube((30.0, 220.0, 5.0)).export(path)
    assert run(str(path)).exit_code == 0


def test_thin_walls_warn_but_pass(tmp_path):
    path = tmp_path / "sheet.stl"
    _cube((30.0, 30.0, 0.6)).export(path)
    res = run(str(path))
    assert res.exit_code == 0, res.output
    assert "warning: thin walls" in res.output and "1.2 mm" in res.output
    pts, t, s = thickness_samples(_cube((30.0, 30.0, 0.6)))
    assert len(t) > 100 and t.min() == pytest.approx(0.6, abs=0.05)
    # a 3 mm wall is not thin; nor are the edges of a thick box
    _, t, _ = thickness_samples(_cube((30.0, 30.0, 3.0)))
    assert len(t) == 0


def test_several_bodies_warn_but_pass(tmp_path):
    two = trimesh.util.concatenate([_cube(), _cube().apply_translation((40.0, 0.0, 0.0))])
    path = tmp_path / "two.stl"
    two.export(path)
    res = run(str(path))
    assert res.exit_code == 0, res.output
    assert "2 separate bodies" in res.output


def test_3mf_objects_are_named(tmp_path):
    scene = trimesh.Scene()
    scene.add_geometry(_cube(), node_name="good", geom_name="good")
    scene.add_geometry(_without_top_face(_cube()).apply_translation((40.0, 0, 0)),
                       node_name="leaky", geom_name="leaky")
    path = tmp_path / "pair.3mf"
    path.write_bytes(trimesh.exchange.threemf.export_3MF(scene))
    res = run(str(path))
    assert res.exit_code == 1
    assert "object 'leaky': not watertight" in res.output
    assert "object 'good'" not in res.output.split("DEFECT", 1)[1]


@pytest.mark.parametrize("name, content, words", [
    ("missing.stl", None, "does not exist"),
    ("empty.stl", b"", "empty"),
    ("garbage.3mf", b"not a zip file", "is a text file, not a 3MF"),
    ("notes.txt", b"hello", "not an STL or 3MF"),
])
def test_unreadable_files_fail_without_traceback(tmp_path, name, content, words):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(MoldgenError, match=words):
        check_file(path)
    res = run(str(path))
    assert res.exit_code != 0
    assert words in res.output and "Traceback" not in res.output


def _zip(entries):
    import io
    import zipfile

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name, data in entries.items():
            z.writestr(name, data)
    return buf.getvalue()


def _binary_stl_of_cube():
    from moldgen.files import export

    m = _cube()
    return export.stl_bytes(m.vertices, m.faces)


_MODEL = ('<model xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02" '
          'unit="millimeter"><resources>{objects}</resources><build>{items}</build></model>')
_TRIANGLE_OBJECT = ('<object id="1" type="model"><mesh><vertices><vertex x="0" y="0" z="0"/>'
                    '<vertex x="1" y="0" z="0"/><vertex x="0" y="1" z="0"/></vertices>'
                    '<triangles><triangle v1="0" v2="1" v3="2"/></triangles></mesh></object>')


# Bytes that are not a mesh: each says in one line what is wrong with the file. Built here, so
# the words come from what the bytes are, not from a reader's exception.
BAD_BYTES = [
    ("random.stl", lambda: np.random.default_rng(1).bytes(5000), "is not an STL: not ASCII text"),
    ("random.3mf", lambda: np.random.default_rng(2).bytes(5000), "not a ZIP archive"),
    ("short.stl", lambda: b"\x01\x02\x03" * 10, "shorter than the 84-byte header"),
    ("truncated.stl", lambda: _binary_stl_of_cube()[:-7],
     "declares 12 triangles (684 bytes) but the file has 677 bytes (truncated"),
    ("header-only.stl", lambda: _binary_stl_of_cube()[:84], "has 84 bytes (truncated"),
    ("padded.stl", lambda: _binary_stl_of_cube() + b"\x00" * 10, "the file has 694 bytes"),
    ("zero.stl", lambda: b"\0" * 80 + b"\0\0\0\0", "a binary STL with no triangles"),
    ("notes.stl", lambda: "Einkaufsliste: Äpfel\n".encode("latin-1"),
     "is a text file, not an STL (an ASCII STL starts with 'solid'; this one starts with "
     "'Einkaufsliste: Äpfel')"),
    ("nofacets.stl", lambda: b"solid nothing\nendsolid nothing\n", "ASCII STL without triangles"),
    ("notes.3mf", lambda: b"hello\n", "is a text file, not a 3MF"),
    ("empty.3mf", lambda: b"", "is empty (0 bytes)"),
    ("archive.3mf", lambda: _zip({"readme.txt": "hi", "data/x.csv": "1,2"}),
     "is a ZIP archive but not a 3MF: it has no 3D model part (3D/3dmodel.model); it holds "
     "readme.txt, data/x.csv"),
    ("broken.3mf", lambda: _zip({"3D/3dmodel.model": "<model>" * 200})[:150],
     "is not a readable ZIP archive"),
    ("notxml.3mf", lambda: _zip({"3D/3dmodel.model": "vertices: 1 2 3"}),
     "is a 3MF whose model part 3D/3dmodel.model is not well-formed XML (syntax error"),
    ("nomesh.3mf", lambda: _zip({"3D/3dmodel.model": _MODEL.format(objects="", items="")}),
     "is a 3MF without triangles: its model part 3D/3dmodel.model holds no mesh"),
    ("noitems.3mf", lambda: _zip({"3D/3dmodel.model": _MODEL.format(objects=_TRIANGLE_OBJECT,
                                                                    items="")}),
     "is a 3MF that places nothing: the build of 3D/3dmodel.model has no items"),
]


@pytest.mark.parametrize("name, make, words", BAD_BYTES, ids=[b[0] for b in BAD_BYTES])
def test_bytes_that_are_not_a_mesh_say_what_is_wrong(tmp_path, name, make, words):
    path = tmp_path / name
    path.write_bytes(make())
    res = run(str(path))
    assert res.exit_code == 1, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"Error: check: {path} "), res.output
    assert words in lines[0]
    assert "Traceback" not in res.output and "Module" not in res.output


def test_no_encoding_detector_needed(tmp_path):
    """Without trimesh's optional encoding detector installed, random bytes and a Latin-1 ASCII
    STL still get their own answer (before: "ModuleNotFoundError: No module named
    'charset_normalizer'")."""
    import subprocess
    import sys

    rnd = tmp_path / "random.stl"
    rnd.write_bytes(np.random.default_rng(3).bytes(3000))
    latin = tmp_path / "wuerfel.stl"
    latin.write_bytes(trimesh.exchange.stl.export_stl_ascii(_cube())
                      .replace("solid", "solid Würfel", 1).encode("latin-1"))
    code = (
        "import sys\n"
        "class Missing:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('charset_normalizer', 'chardet'):\n"
        "            raise ModuleNotFoundError(f'No module named {name!r}')\n"
        "sys.meta_path.insert(0, Missing())\n"
        "from moldgen.cli import main\n"
        "sys.exit(main(['check', '--no-thickness', *sys.argv[1:]]))\n")
    for path, code_out, words in ((rnd, 1, "is not an STL: not ASCII text"),
                                  (latin, 0, "OK: watertight")):
        res = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True,
                             text=True)
        assert res.returncode == code_out, res.stdout + res.stderr
        assert words in res.stdout + res.stderr
        assert "ModuleNotFound" not in res.stdout + res.stderr
        assert "Traceback" not in res.stderr


def test_ascii_stl_with_an_accented_name_is_read(tmp_path):
    """A Latin-1 ASCII STL is text: it is read (never sent to an encoding detector)."""
    m = _cube()
    text = trimesh.exchange.stl.export_stl_ascii(m).replace("solid", "solid Würfel", 1)
    path = tmp_path / "wuerfel.stl"
    path.write_bytes(text.encode("latin-1"))
    rep = check_file(path, thickness=False)
    assert rep.ok and rep.objects[0].triangles == 12, rep.defects


def test_every_file_moldgen_writes_passes(tmp_path_factory):
    from template_builds import build_templates, written_files

    builds = build_templates(str(tmp_path_factory.getbasetemp() / "templates"))
    files = written_files(builds)
    # every part STL (each with its port pin and, built with the plate, its coupon mould),
    # each design's 3MF, and the one-plate 3MF and STL
    assert len(files) == 5 + 4 + 5 + 3 + 3 * 2
    res = run(*map(str, files))
    assert res.exit_code == 0, res.output
    assert res.output.count("OK: watertight") == len(files)
    assert "DEFECT" not in res.output
