"""3MF writers side by side: moldgen's standard-library writer against lib3mf (the 3MF
Consortium's implementation), end to end -- import, write, read back the object names.

    python benchmarks/threemf.py [--quick]

Two workloads: the gripper design's 3MF (top and bottom mould, three assistors: what every
``moldgen build --template gripper`` writes) and two copies of a fine 80 000-triangle sphere.
For each writer: the import in a fresh process (median of interleaved runs, minus ``python -c
"import numpy"``: both take numpy arrays), then in one process the write and the read back (best
of several). lib3mf is driven through its Python binding with ctypes arrays for the geometry
(its fastest public route) and writes to a temporary file (its buffer API returns a Python list
of ints). Prints figures and
the chosen writer; never fails on a time.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _common import best_time, fmt_time, machine, median, table, versions  # noqa: E402


def workloads():
    from moldgen.geometry import assistor, moulds
    from moldgen.geometry import kernel as K
    from moldgen.geometry.layout import layout_from_spec
    from moldgen.spec.designspec import load_template

    spec = load_template("gripper")
    top = K.float32_arrays(moulds.top_mould(spec, layout_from_spec(spec)).solid)
    bottom = K.float32_arrays(moulds.bottom_mould(spec).solid)
    clip = K.float32_arrays(assistor.assistor(spec))
    grip = [("top_mould", *top, (0.0, 0.0)), ("bottom_mould", *bottom, (90.0, 0.0))]
    grip += [(f"assistor_{i + 1}", *clip, (30.0 * i, 90.0)) for i in range(3)]
    v, f = K.float32_arrays(K.Manifold.sphere(40.0, 400))
    sphere = [("sphere_1", v, f, (0.0, 0.0)), ("sphere_2", v, f, (100.0, 0.0))]
    return {"gripper (5 objects, %d triangles)" % sum(len(o[2]) for o in grip): grip,
            "2 x sphere (%d triangles)" % (2 * len(f)): sphere}


def write_lib3mf(objects, title=""):
    import ctypes

    import lib3mf
    import numpy as np

    w = lib3mf.Wrapper()
    model = w.CreateModel()
    model.SetUnit(lib3mf.ModelUnit.MilliMeter)
    for name, v, f, (dx, dy) in objects:
        obj = model.AddMeshObject()
        obj.SetName(name)
        vv = np.ascontiguousarray(v, dtype=np.float32)
        ff = np.ascontiguousarray(f, dtype=np.uint32)
        pos = (lib3mf.Position * len(vv))()
        tri = (lib3mf.Triangle * len(ff))()
        ctypes.memmove(pos, vv.ctypes.data, vv.nbytes)
        ctypes.memmove(tri, ff.ctypes.data, ff.nbytes)
        obj.SetGeometry(pos, tri)
        t = w.GetIdentityTransform()
        t.Fields[3][0], t.Fields[3][1] = dx, dy
        model.AddBuildItem(obj, t)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "out.3mf")
        model.QueryWriter("3mf").WriteToFile(path)
        return Path(path).read_bytes()


def read_lib3mf(data):
    import lib3mf

    model = lib3mf.Wrapper().CreateModel()
    model.QueryReader("3mf").ReadFromBuffer(bytearray(data))
    out, it = {}, model.GetMeshObjects()
    while it.MoveNext():
        o = it.GetCurrentMeshObject()
        out[o.GetName()] = o.GetTriangleCount()
    return out


def import_times(rounds: int) -> dict[str, float]:
    cmds = {"numpy": "import numpy", "stdlib writer": "import numpy, moldgen.files.threemf, pyexpat",
            "lib3mf": "import numpy, lib3mf; lib3mf.Wrapper()"}
    times = {k: [] for k in cmds}
    for _ in range(rounds):
        for k, c in cmds.items():
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", c], check=True, capture_output=True)
            times[k].append(time.perf_counter() - t0)
    base = median(times["numpy"])  # both writers take numpy arrays
    return {k: median(v) - base for k, v in times.items() if k != "numpy"}


def main(argv=None) -> int:
    quick = "--quick" in (argv if argv is not None else sys.argv[1:])
    from moldgen.files import threemf

    try:
        import lib3mf  # noqa: F401
        have_lib3mf = True
    except ImportError:
        have_lib3mf = False
    loads = workloads()
    imports = import_times(3 if quick else 9) if have_lib3mf else {}
    rows = []
    totals = {"stdlib writer": 0.0, "lib3mf": 0.0}
    for label, objs in loads.items():
        writers = [("stdlib writer", threemf.to_bytes, threemf.object_triangles)]
        if have_lib3mf:
            writers.append(("lib3mf", write_lib3mf, read_lib3mf))
        for wname, write, read in writers:
            data = write(objs)
            names = read(data)
            assert names == {o[0]: len(o[2]) for o in objs}, (wname, names)
            tw = best_time(lambda: write(objs), repeat=3 if quick else 5)
            tr = best_time(lambda: read(data), repeat=3 if quick else 5)
            rows.append([label, wname, fmt_time(tw), fmt_time(tr), f"{len(data) / 1e3:.0f} kB"])
            if label.startswith("gripper"):
                totals[wname] = tw + tr
    print("## 3MF writers (benchmarks/threemf.py)")
    print()
    print(f"machine: {machine()}")
    print(f"versions: {versions(['numpy', 'lib3mf'])}")
    print()
    if imports:
        print("Import in a fresh process (median minus `python -c 'import numpy'`): "
              + ", ".join(f"{k} {fmt_time(v)}" for k, v in imports.items()))
        print()
    print(table(["workload", "writer", "write", "read back names", "size"], rows, "llrrr"))
    print()
    if have_lib3mf:
        e2e = {k: imports[k] + totals[k] for k in totals}
        best = min(e2e, key=e2e.get)
        print(f"3MF writer: gripper end to end (import + write + read back) stdlib "
              f"{fmt_time(e2e['stdlib writer'])}, lib3mf {fmt_time(e2e['lib3mf'])}: "
              f"faster is {best}; moldgen uses the stdlib writer (moldgen/files/threemf.py)")
    else:
        print("3MF writer: lib3mf not installed, only the stdlib writer measured")
    return 0


if __name__ == "__main__":
    sys.exit(main())
