"""Whole-process wall time of the moldgen commands against a bare manifold3d + trimesh script.

    python benchmarks/cli.py [--rounds N] [--quick]
    python benchmarks/cli.py --ratio [--rounds N]    # only the start-up ratio, N alternations

Measures, in one run and interleaved round by round (so drifting load on a shared machine hits
every command alike):

* ``moldgen --help``, ``moldgen predict --theta -1.5``, ``moldgen build --template T --force
  --no-verify`` for the three templates (each into a fresh temporary directory), the gripper
  build with its as-built verdict (the section FE) and its up-to-date rebuild, the
  bare script ``benchmarks/bare_top_mould.py`` (the reference top mould only, one STL, no checks),
  ``python -c "import numpy, manifold3d"`` (the imports no build can avoid) and ``python -c pass``
  (the interpreter's own start-up): median, min and max of N fresh processes, and the ratios to
  the bare script and to the bare imports;
* what each command imports (``PYTHONPROFILEIMPORTTIME=1``, i.e. ``python -X importtime``): the
  self time per top-level package, and whether manifold3d / trimesh are imported at all;
* where the time of one gripper build goes, in a fresh process: imports first (the module list
  the real command imports, in its order), then the build with its phases timed exclusively
  (layout, model, CSG per part, mesh extraction, in-memory checks, STL bytes, STL re-read and
  checks, 3MF write, 3MF re-read, file writes), beside the bare script's own phases.

Targets: ``predict`` and ``--help`` import neither manifold3d nor trimesh; a full gripper build
without the verdict (``--no-verify``: both moulds, three assistors, STL, 3MF, casting sheet,
JSON) within 3x the wall time of ``python -c "import numpy, manifold3d"`` and within 1.3x the
bare one-part script; with the verdict within 3 s wall on 2 cores. The script prints figures and PASS/MISS lines; it never fails on a
time, only (exit code 1) when --help or predict imports manifold3d or trimesh.

Every process runs with its bytecode cached (``PYTHONDONTWRITEBYTECODE`` dropped,
``PYTHONPYCACHEPREFIX`` in a temporary directory, filled by one unmeasured warm-up run), as in
an installed package -- otherwise moldgen's own modules would be compiled in every run while
numpy's come precompiled from site-packages.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


# --- phase worker (runs in its own fresh process; stdlib only until it imports the build) -----
def phase_worker(template: str, out_dir: str, modules_file: str) -> None:
    t_start = time.perf_counter()
    import importlib

    mods = json.loads(Path(modules_file).read_text())
    for m in mods:
        try:
            importlib.import_module(m)
        except Exception:  # a module imported conditionally; the build will import what it needs
            pass
    t_imports = time.perf_counter()

    from collections import defaultdict

    acc: dict[str, float] = defaultdict(float)
    stack: list[float] = []

    def wrap(owner, name: str, cat: str) -> None:
        f = getattr(owner, name)

        def w(*a, **k):
            t0 = time.perf_counter()
            stack.append(0.0)
            try:
                return f(*a, **k)
            finally:
                dt = time.perf_counter() - t0
                inner = stack.pop()
                acc[cat] += dt - inner
                if stack:
                    stack[-1] += dt
        setattr(owner, name, w)

    import moldgen.model
    from moldgen import build as B
    from moldgen.files import checks
    from moldgen.files import export
    from moldgen.geometry import assistor, fins, kernel, layout, moulds, nest
    from moldgen.spec.designspec import load_template

    wrap(layout, "layout_from_spec", "spec + channel layout (numpy)")
    wrap(moldgen.model, "predict", "model (closed form)")
    wrap(moulds, "top_mould", "CSG: top mould")
    wrap(nest, "bottom_mould", "CSG: bottom mould")
    wrap(assistor, "assistor", "CSG: assistor")
    wrap(fins, "fin", "CSG: fins")
    wrap(kernel, "float32_arrays", "mesh extraction (to_mesh64, float32)")
    wrap(checks, "check_mesh", "checks: in-memory mesh checks")
    wrap(checks, "check_stl_roundtrip", "checks: STL re-read + weld + checks (numpy)")
    wrap(export, "stl_bytes", "export: STL bytes")
    wrap(export, "threemf_bytes", "export: 3MF write (zipfile)")
    wrap(export, "read_3mf_names", "checks: 3MF re-read (expat)")
    wrap(export.Staging, "add", "export: files (stage + fsync + rename)")
    wrap(export.Staging, "commit", "export: files (stage + fsync + rename)")
    wrap(export, "json_bytes", "export: JSON report")

    t0 = time.perf_counter()
    spec = load_template(template)
    rep = B.build_design(spec, out_dir, force=True, verify=False).to_dict()
    t1 = time.perf_counter()
    acc["other (report, sha256, plate layout, glue)"] = (t1 - t0) - sum(acc.values())
    print(json.dumps({"worker_start_to_imports_s": t_imports - t_start, "build_s": t1 - t0,
                      "phases": dict(acc), "parts": list(rep["parts"]),
                      "triangles": {k: v["triangles"] for k, v in rep["parts"].items()}}))


# --- helpers ------------------------------------------------------------------------------------
def moldgen_cmd() -> list[str]:
    """The installed console script next to this interpreter (not a pyenv/shell shim)."""
    script = Path(sys.executable).parent / "moldgen"
    if script.is_file():
        return [str(script)]
    return [sys.executable, "-c", "import sys; from moldgen.cli import main; sys.exit(main())"]


def parse_importtime(stderr: str) -> list[tuple[str, int, int, int]]:
    """[(module, self_us, cumulative_us, depth)] in import order."""
    out = []
    for line in stderr.splitlines():
        if not line.startswith("import time:") or "self [us]" in line:
            continue
        try:
            _, rest = line.split(":", 1)
            s, c, name = rest.split("|", 2)
            depth = (len(name) - len(name.lstrip(" "))) // 2
            out.append((name.strip(), int(s), int(c), depth))
        except ValueError:
            continue
    return out


GROUPS = ("numpy", "scipy", "manifold3d", "trimesh", "networkx", "lxml", "click", "moldgen")
BARE_IMPORTS = "python -c 'import numpy, manifold3d'"
GRIPPER = "moldgen build --template gripper --force --no-verify"
RATIO_TARGET = 3.0  # gripper build (without the verdict) / bare imports
VERIFIED = "moldgen build --template gripper --force (with the as-built verdict)"
VERIFIED_TARGET_S = 3.0  # wall time of the gripper build with its verdict, 2 cores (issue 17)


def bench_env(tmp: Path) -> dict[str, str]:
    """The environment of every measured process: bytecode cached in ``tmp`` (see the module
    docstring)."""
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env["PYTHONPYCACHEPREFIX"] = str(tmp / "pycache")
    # the verdict's section FE is computed every time (a cache hit would time a file read)
    env["MOLDGEN_CACHE_DIR"] = "off"
    return env


def ratio_only(rounds: int) -> int:
    """The start-up ratio alone: gripper build and bare imports alternated ``rounds`` times."""
    import shutil
    import tempfile

    sys.path.insert(0, str(HERE))
    from _common import fmt_time, interleaved, machine, median

    tmp = Path(tempfile.mkdtemp(prefix="moldgen-bench-ratio-"))
    env = bench_env(tmp)
    cmds = {BARE_IMPORTS: [sys.executable, "-c", "import numpy, manifold3d"],
            GRIPPER: moldgen_cmd() + ["build", "--template", "gripper", "--force", "--no-verify",
                                      "--out", str(tmp / "gripper")],
            "python -c pass": [sys.executable, "-c", "pass"]}
    try:
        times = interleaved(cmds, rounds, env=env)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"machine: {machine()}")
    for k, ts in times.items():
        print(f"{k:45s} median {fmt_time(median(ts)):>8s}  min {fmt_time(min(ts)):>8s}  "
              f"max {fmt_time(max(ts)):>8s}")
    print(ratio_line(times))
    return 0


def ratio_line(times: dict[str, list[float]]) -> str:
    from _common import fmt_time, median

    g, b = median(times[GRIPPER]), median(times[BARE_IMPORTS])
    n = len(times[GRIPPER])
    return (f"target: gripper build ({GRIPPER}) <= "
            f"{RATIO_TARGET:g} x python -c 'import numpy, manifold3d': "
            f"{'PASS' if g / b <= RATIO_TARGET else 'MISS'} ({g / b:.2f} x; medians of {n} "
            f"interleaved runs, {fmt_time(g)} vs {fmt_time(b)})")


def import_groups(rows) -> dict[str, float]:
    """Self time (s) per top-level package; the rest (stdlib etc.) under 'other'."""
    g = {k: 0.0 for k in (*GROUPS, "other")}
    for name, s, _, _ in rows:
        root = name.split(".")[0]
        g[root if root in g else "other"] += s / 1e6
    g["total"] = sum(v for k, v in g.items())
    return g


def main(argv=None) -> int:
    import argparse
    import shutil
    import tempfile

    sys.path.insert(0, str(HERE))
    from _common import fmt_time, interleaved, machine, median, run, table, versions

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=None, help="fresh processes per command [9]")
    ap.add_argument("--quick", action="store_true", help="3 rounds")
    ap.add_argument("--ratio", action="store_true",
                    help="only the gripper build against the bare imports [15 rounds]")
    args = ap.parse_args(argv)
    if args.ratio:
        return ratio_only(args.rounds or 15)
    rounds = args.rounds or (3 if args.quick else 9)

    mg = moldgen_cmd()
    bare = [sys.executable, str(HERE / "bare_top_mould.py")]
    tmp = Path(tempfile.mkdtemp(prefix="moldgen-bench-cli-"))
    env = bench_env(tmp)
    t_bench = time.perf_counter()
    try:
        cmds: dict[str, list[str]] = {
            "python -c pass": [sys.executable, "-c", "pass"],
            BARE_IMPORTS: [sys.executable, "-c", "import numpy, manifold3d"],
            "moldgen --help": mg + ["--help"],
            "moldgen predict --theta -1.5": mg + ["predict", "--theta", "-1.5"],
            "moldgen predict --theta -1.5 --json": mg + ["predict", "--theta", "-1.5", "--json"],
        }
        for t in ("swimmer", "adhesion", "gripper"):
            cmds[f"moldgen build --template {t} --force --no-verify"] = (
                mg + ["build", "--template", t, "--out", str(tmp / t), "--force", "--no-verify"])
        cmds[VERIFIED] = mg + ["build", "--template", "gripper", "--out", str(tmp / "verified"),
                               "--force"]
        cmds["moldgen build --template gripper (up to date)"] = (
            mg + ["build", "--template", "gripper", "--out", str(tmp / "verified")])
        cmds["bare_top_mould.py (top mould, 1 STL)"] = bare + [str(tmp / "bare.stl")]

        times = interleaved(cmds, rounds, env=env)

        # imports of every command (one more fresh process each)
        imp_env = dict(env, PYTHONPROFILEIMPORTTIME="1")
        imports: dict[str, list] = {}
        for k, c in cmds.items():
            if k == "python -c pass":
                continue
            _, res = run(c, env=imp_env)
            imports[k] = parse_importtime(res.stderr)

        bare_key = "bare_top_mould.py (top mould, 1 STL)"
        t_bare = median(times[bare_key])
        t_imp = median(times[BARE_IMPORTS])
        rows = []
        for k, ts in times.items():
            imp = imports.get(k)
            names = {n for n, *_ in imp} if imp is not None else set()
            yes = lambda m: ("yes" if m in names else "no") if imp is not None else "-"  # noqa
            rows.append([k, fmt_time(median(ts)), fmt_time(min(ts)), fmt_time(max(ts)),
                         f"{median(ts) / t_bare:.2f}", f"{median(ts) / t_imp:.2f}",
                         yes("manifold3d"), yes("trimesh"),
                         str(len(names)) if imp is not None else "-"])
        print("## Start-up and whole-process wall time (benchmarks/cli.py)")
        print()
        print(f"machine: {machine()}")
        print(f"versions: {versions(['manifold3d', 'trimesh', 'numpy', 'scipy', 'click'])}")
        print(f"moldgen command: {' '.join(mg)}")
        print()
        print(f"Median / min / max of {rounds} fresh processes per command, interleaved round by "
              "round (bytecode cached); ratios of medians to the bare script and to the bare "
              "imports; imports from PYTHONPROFILEIMPORTTIME.")
        print()
        print(table(["command", "median", "min", "max", "x bare", "x imports", "manifold3d",
                     "trimesh", "modules"], rows, "lrrrrrrrr"))
        print()

        # --- targets ---
        ok_light = all(imports[k] is not None and not ({"manifold3d", "trimesh"}
                                                       & {n for n, *_ in imports[k]})
                       for k in ("moldgen --help", "moldgen predict --theta -1.5",
                                 "moldgen predict --theta -1.5 --json"))
        g_key = GRIPPER
        ratio = median(times[g_key]) / t_bare
        print(f"target: --help and predict import neither manifold3d nor trimesh: "
              f"{'PASS' if ok_light else 'FAIL'}")
        print(ratio_line(times))
        tv = median(times[VERIFIED])
        print(f"target: {VERIFIED} <= {VERIFIED_TARGET_S:g} s wall: "
              f"{'PASS' if tv <= VERIFIED_TARGET_S else 'MISS'} ({fmt_time(tv)}; the verdict "
              f"costs {fmt_time(tv - median(times[g_key]))} over the build without it)")
        print(f"target: gripper build (top + bottom + 3 assistors, 3MF, JSON) <= 1.3 x bare "
              f"script: {'PASS' if ratio <= 1.3 else 'MISS'} ({ratio:.2f} x; "
              f"{fmt_time(median(times[g_key]))} vs {fmt_time(t_bare)})")
        print()

        # --- imports per package ---
        irows = []
        for k, imp in imports.items():
            g = import_groups(imp)
            irows.append([k] + [f"{g[n] * 1e3:.0f}" for n in (*GROUPS, "other", "total")])
        print("Import time by top-level package, ms (self time of every module of the package, "
              "one process each; importtime's own overhead inflates these a little):")
        print()
        print(table(["command", *GROUPS, "other", "total"], irows, "l" + "r" * (len(GROUPS) + 2)))
        print()

        # --- phases of one gripper build vs the bare script ---
        mods_file = tmp / "gripper-modules.json"
        mods = [n for n, *_ in imports[g_key]]
        mods_file.write_text(json.dumps(mods))
        ph_runs, bare_runs = [], []
        for _ in range(max(3, rounds // 2)):
            _, res = run([sys.executable, str(Path(__file__).resolve()), "--phase-worker",
                          "gripper", str(tmp / "phases"), str(mods_file)], env=env)
            if res.returncode != 0:
                raise SystemExit(f"phase worker failed:\n{res.stderr[-3000:]}")
            ph_runs.append(json.loads(res.stdout.strip().splitlines()[-1]))
            _, res = run(bare + [str(tmp / "bare2.stl"), "--timings"], env=env)
            bare_runs.append(json.loads(res.stdout.strip().splitlines()[-1]))
        t_py = median(times["python -c pass"])
        t_grip = median(times[g_key])
        cats: list[str] = []
        for r in ph_runs:
            for c in r["phases"]:
                if c not in cats:
                    cats.append(c)
        prow = [["interpreter start-up (python -c pass)", fmt_time(t_py), fmt_time(t_py)],
                ["imports (every module the command imports)",
                 fmt_time(median([r["worker_start_to_imports_s"] for r in ph_runs])),
                 fmt_time(median([b["import_s"] for b in bare_runs]))]]
        order = sorted(cats, key=lambda c: -median([r["phases"].get(c, 0.0) for r in ph_runs]))
        for c in order:
            bare_val = ""
            if c.startswith("CSG: top"):
                bare_val = fmt_time(median([b["csg_s"] for b in bare_runs]))
            elif c.startswith("export: files"):
                bare_val = fmt_time(median([b["export_s"] for b in bare_runs])) + " (trimesh STL)"
            prow.append([c, fmt_time(median([r["phases"].get(c, 0.0) for r in ph_runs])),
                         bare_val])
        prow.append(["build_design total (after imports)",
                     fmt_time(median([r["build_s"] for r in ph_runs])),
                     fmt_time(median([b["csg_s"] + b["export_s"] for b in bare_runs]))])
        prow.append(["whole process (median above)", fmt_time(t_grip), fmt_time(t_bare)])
        print(f"Where the time goes: one gripper build in a fresh process (medians of "
              f"{len(ph_runs)} runs), phases timed exclusively, beside the bare script's phases. "
              f"Triangles: {ph_runs[0]['triangles']}.")
        print()
        print(table(["phase", "gripper build", "bare script"], prow, "lrr"))
        print()
        print(f"(benchmark wall time {time.perf_counter() - t_bench:.0f} s)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    # the import target is a fact about the code, not a timing: fail the script if it breaks
    return 0 if ok_light else 1


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--phase-worker":
        phase_worker(*sys.argv[2:5])
        sys.exit(0)
    sys.exit(main())
