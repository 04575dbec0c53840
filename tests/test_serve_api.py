"""``moldgen serve``'s JSON API through Starlette's test client, against the CLI.

The references are independent of the server's code path: ``moldgen predict --json`` and
``moldgen build`` run as commands (a subprocess, or click's runner), the schema against the
click options the CLI builds from the same metadata, a sweep against ``simulate()`` called
directly, and the verdict against the library's.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

pytest.importorskip("starlette", reason="the test extra has it: pip install -e '.[test]'")
pytest.importorskip("httpx", reason="the test extra has it: pip install -e '.[test]'")

import warnings

from click.testing import CliRunner

with warnings.catch_warnings():  # Starlette 1.x asks for httpx's successor; httpx still works
    warnings.simplefilter("ignore")
    from starlette.testclient import TestClient

from moldgen.cli import main
from moldgen.serve import create_app
from moldgen.serve import jobs as jobs_mod
from moldgen.serve.inputs import SERVED_PROFILES
from moldgen.spec.designspec import FIELD_NAMES, PROFILE_NAMES, DesignSpec, load_template

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def tmp_builds(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("serve-builds")


@pytest.fixture(scope="module")
def client(tmp_builds):
    app = create_app(allowed_hosts=("testserver",), tmp_dir=str(tmp_builds))
    with TestClient(app) as c:
        c.app_jobs = app.jobs
        yield c


def _cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "moldgen.cli", *args], capture_output=True,
                          text=True, timeout=120, cwd=ROOT)


def _cli_error(*args) -> str:
    """The one line ``moldgen`` prints for bad input, without click's 'Error: '."""
    res = CliRunner().invoke(main, list(args))
    assert res.exit_code != 0
    lines = [ln for ln in res.output.splitlines() if ln.startswith("Error: ")]
    assert len(lines) == 1, res.output
    return lines[0][len("Error: "):]


def _without_timings(obj):
    if isinstance(obj, dict):
        return {k: _without_timings(v) for k, v in obj.items()
                if k not in ("build_s", "elapsed_s")}
    if isinstance(obj, list):
        return [_without_timings(v) for v in obj]
    return obj


# --- schema ----------------------------------------------------------------------------------
def test_schema_lists_every_spec_field_as_the_cli_does(client):
    from moldgen.cli.build import build as build_cmd

    data = client.get("/api/schema").json()
    assert [f["name"] for f in data["fields"]] == list(FIELD_NAMES)
    options = {p.name: p for p in build_cmd.params}
    for f, fld in zip(data["fields"], dataclasses.fields(DesignSpec)):
        md = fld.metadata
        assert f["cli"] == md["cli"] and f["group"] == md["group"] and f["doc"] == md["doc"]
        assert f["default"] == fld.default
        assert f["help"] == options[fld.name].help  # the CLI option's help, word for word
        rng = md.get("range")
        if rng is None:
            assert f["range"] is None
        else:
            assert (f["range"]["lo"], f["range"]["hi"], f["range"]["lo_open"],
                    f["range"]["hi_open"]) == (rng.lo, rng.hi, rng.lo_open, rng.hi_open)
            assert f["unit"] == rng.unit
        if fld.name == "profile":
            assert f["choices"] == list(SERVED_PROFILES)
            assert set(SERVED_PROFILES) <= set(PROFILE_NAMES)   # FILE.csv is not served
        else:
            assert f["choices"] == (list(md["choices"]) if md.get("choices") else None)
    assert set(data["templates"]) == {"swimmer", "adhesion", "gripper"}
    assert data["templates"]["gripper"]["rin"] == 0.5


# --- predict -----------------------------------------------------------------------------------
@pytest.mark.parametrize("args,body", [
    (["--theta", "-1.5", "--rin", "0.5"], {"theta": -1.5, "rin": 0.5}),
    (["--template", "adhesion", "--theta", "3"], {"template": "adhesion", "theta": 3}),
])
def test_predict_is_the_cli_json_object(client, args, body):
    res = _cli("predict", "--json", *args)
    assert res.returncode == 0, res.stderr
    r = client.post("/api/predict", json=body)
    assert r.status_code == 200

    def untimed(d):
        if isinstance(d, dict):
            return {k: untimed(v) for k, v in d.items() if k != "elapsed_s"}
        return [untimed(v) for v in d] if isinstance(d, list) else d

    assert untimed(r.json()) == untimed(json.loads(res.stdout))
    assert r.json()["phi_deg"] == r.json()["as_built"]["points"][0]["phi_deg"]


@pytest.mark.parametrize("body", [
    {"template": "gripper", "theta": 2.5},                   # a design no other test asks for
    {"template": "gripper", "sheet_petals": 0},              # folds before 4 mL: no headline
])
def test_headline_is_the_predictions_4ml_point_then_answered_from_it(client, body):
    """POST /api/headline: the as-built 4 mL point alone and whether it is a dome, the same as
    the whole prediction's (bitwise: moldgen.simulate.verdict.reference_dome runs the verdict's
    own first leg and its stability scan); once the prediction is held, from it."""
    from moldgen.serve.app import HEADLINE_KEYS

    h = client.post("/api/headline", json=body)
    assert h.status_code == 200
    h = h.json()
    assert "working point" in h["pending"]
    p = client.post("/api/predict", json=body).json()
    for k in HEADLINE_KEYS:
        assert h[k] == p[k], k
    assert (h["phi_deg"] is None) == (h["fold"] is not None)
    again = client.post("/api/headline", json=body).json()
    assert again == {**{k: p[k] for k in HEADLINE_KEYS}, "pending": None}


def test_headline_refuses_bad_input_as_predict_does(client):
    for body in ({"theta": 50}, {"h_c": 9}, {"bogus": 1}, {"R": 1000.0, "h_s": 100.0}):
        a, b = client.post("/api/headline", json=body), client.post("/api/predict", json=body)
        assert a.status_code == b.status_code == 422, body
        assert a.json() == b.json()


def test_the_workers_preload_imports():
    """The forkserver swallows an ImportError in its preload list: a stale name would quietly
    cost every served FE its imports again."""
    import importlib

    from moldgen.serve.jobs import PRELOAD

    for name in PRELOAD:
        importlib.import_module(name)


@pytest.mark.parametrize("cli_args,body,param", [
    (["--theta", "50"], {"theta": 50}, "--theta"),
    (["--rin", "1"], {"rin": 1}, "--rin"),
    (["--hc", "9"], {"h_c": 9}, "--hc"),
    (["--R", "0.5"], {"R": 0.5}, "--R"),
    (["--model", "bogus"], {"model": "bogus"}, "--model"),
    (["--strain-limiter", "unknown"], {"strain_limiter": "unknown"}, "--strain-limiter"),
    (["--sheet-thickness", "0.25"], {"sheet_thickness": 0.25}, "--sheet-thickness"),
])
def test_bad_spec_is_422_with_the_cli_message(client, cli_args, body, param):
    expected = _cli_error("predict", *cli_args)   # choices too: the spec checks them
    for path in ("/api/predict", "/api/build"):
        r = client.post(path, json=body)
        assert r.status_code == 422, path
        assert r.json()["error"] == expected and r.json()["param"] == param
        assert param in r.json()["error"]


def test_query_spec_errors_name_the_parameter(client):
    r = client.get("/api/mesh/top", params={"theta": "abc"})
    assert r.status_code == 422 and r.json()["param"] == "--theta"
    r = client.get("/api/picture/profile", params={"theta": "60"})
    assert r.status_code == 422 and r.json()["error"] == _cli_error("predict", "--theta", "60")


@pytest.mark.parametrize("body,param", [
    ({"profile": "/etc/passwd.csv"}, "--profile"),   # the CLI would read the file
    ({"name": "../../evil"}, "--name"),              # the build names files after it
    ({"name": "a/b"}, "--name"),
    ({"bogus": 1}, "bogus"),
    ({"theta": True}, "--theta"),
    ({"theta": "1"}, "--theta"),
    ({"template": "nope"}, "--template"),
])
def test_served_inputs_are_refused_with_422(client, body, param):
    r = client.post("/api/predict", json=body)
    assert r.status_code == 422 and r.json()["param"] == param, r.json()


def test_request_shape_limits(client):
    assert client.post("/api/predict", json=[1, 2]).status_code == 422
    assert client.post("/api/predict", content=b"{not json",
                       headers={"content-type": "application/json"}).status_code == 422
    assert client.post("/api/predict", content=b"theta=1",
                       headers={"content-type": "application/x-www-form-urlencoded"}
                       ).status_code == 415
    big = json.dumps({"name": "x" * 100_000}).encode()
    assert client.post("/api/predict", content=big,
                       headers={"content-type": "application/json"}).status_code == 413

    def chunks():  # no Content-Length: the limit is counted while reading
        for _ in range(100):
            yield b" " * 1024
    r = client.post("/api/predict", content=chunks(), headers={"content-type": "application/json"})
    assert r.status_code == 413
    assert client.get("/api/schema", headers={"host": "evil.example"}).status_code == 421


# --- meshes, pictures, static files -------------------------------------------------------------
@pytest.mark.parametrize("path", [
    "/api/mesh/..%2F..%2Fetc%2Fpasswd", "/api/mesh/%2e%2e%2f%2e%2e%2fetc%2fpasswd",
    "/api/mesh/..", "/api/mesh/etc", "/api/mesh/top_mould.stl", "/api/mesh/%2Fetc%2Fpasswd",
    "/api/mesh/", "/api/picture/..%2F..%2Fetc%2Fpasswd", "/api/picture/report",
    "/static/..%2F..%2Fspec.py", "/static/%2e%2e/app.py", "/static/vendor/../../app.py",
    "/api/simulate/..%2F..%2Fetc", "/api/simulate/0123",
])
def test_unknown_names_and_traversal_are_404(client, path):
    assert client.get(path).status_code == 404


def test_mesh_is_the_built_part_and_parts_follow_the_design(client):
    from moldgen import build

    spec = DesignSpec(theta=-1.5)
    ref = build(spec, formats="stl", verify=False)
    names = {p.name: p.file for p in ref.parts}
    parts = client.get("/api/parts", params={"theta": "-1.5"}).json()["parts"]
    assert [p["part"] for p in parts] == [p.name for p in ref.parts] == ["top", "bottom", "pin"]
    for part, alias in (("top", "top_mould"), ("pin", "port_pin")):
        for name in (part, alias):
            r = client.get(f"/api/mesh/{name}", params={"theta": "-1.5"})
            assert r.status_code == 200 and r.headers["content-type"] == "model/stl"
            assert r.content == ref.files[names[part]]
    assert client.get("/api/mesh/assistor", params={"theta": "-1.5"}).status_code == 404


def test_pictures_are_the_preview_files(client):
    from moldgen.fabrication.preview import preview_files

    ref = list(preview_files(load_template("gripper")).values())
    for i, name in enumerate(("layout", "profile")):
        r = client.get(f"/api/picture/{name}", params={"template": "gripper"})
        assert r.status_code == 200 and r.headers["content-type"].startswith("image/svg+xml")
        assert r.content == ref[i]


def test_page_and_vendored_three_are_served(client):
    page = client.get("/")
    assert page.status_code == 200 and 'id="phi"' in page.text
    assert "default-src 'self'" in page.headers["content-security-policy"]
    for path in ("/static/app.js", "/static/view3d.js", "/static/style.css",
                 "/static/vendor/three/three.min.js", "/static/vendor/three/LICENSE"):
        assert client.get(path).status_code == 200, path
    for path in ("/static/index.html", "/static/app.js", "/static/view3d.js"):
        assert "http://" not in client.get(path).text and "https://" not in client.get(path).text


# --- build ---------------------------------------------------------------------------------------
def _unzip(data: bytes) -> dict[str, bytes]:
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        return {i.filename: zf.read(i) for i in zf.infolist()}


def test_build_zip_is_what_moldgen_build_writes(client, tmp_path, tmp_builds):
    out = tmp_path / "cli"
    res = CliRunner().invoke(main, ["build", "--template", "gripper", "--out", str(out)])
    assert res.exit_code == 0, res.output
    r = client.post("/api/build", json={"template": "gripper"})
    assert r.status_code == 200 and r.headers["content-type"] == "application/zip"
    assert r.headers["content-disposition"] == 'attachment; filename="gripper.zip"'
    files = _unzip(r.content)
    cli_files = {p.name: p.read_bytes() for p in out.iterdir()}
    assert set(files) == {f"gripper/{n}" for n in cli_files}
    report = json.loads(cli_files["report.json"])
    assert set(report["files"]) == set(cli_files) - {"report.json"}
    for name, data in cli_files.items():
        if name == "report.json":  # the same report but for the timings it records
            assert (_without_timings(json.loads(files[f"gripper/{name}"]))
                    == _without_timings(report))
            continue
        sha = hashlib.sha256(files[f"gripper/{name}"]).hexdigest()
        assert sha == hashlib.sha256(data).hexdigest() == report["files"][name], name
    assert list(tmp_builds.iterdir()) == []  # the per-request directory is gone


def test_build_options_are_the_build_flags(client, tmp_path):
    out = tmp_path / "cli"
    res = CliRunner().invoke(main, ["build", "--theta", "1.5", "--parts", "top", "--format",
                                    "stl", "--preview", "--out", str(out)])
    assert res.exit_code == 0, res.output
    r = client.post("/api/build", json={"theta": 1.5, "parts": "top", "formats": ["stl"],
                                        "preview": True})
    files = {k.split("/", 1)[1]: v for k, v in _unzip(r.content).items()}
    assert set(files) == {p.name for p in out.iterdir()}
    for p in out.iterdir():
        if p.name != "report.json":
            assert files[p.name] == p.read_bytes(), p.name
    r = client.post("/api/build", json={"parts": "wing"})
    assert r.status_code == 422 and r.json()["error"] == _cli_error("build", "--parts", "wing",
                                                                     "--out", str(tmp_path / "x"))
    assert client.post("/api/build", json={"slice": True}).status_code == 422
    assert not (tmp_path / "x").exists()


# --- simulate --------------------------------------------------------------------------------------
def _wait(client, job_id: str, timeout: float = 120.0) -> dict:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        s = client.get(f"/api/simulate/{job_id}").json()
        if s["state"] != "running":
            return s
        time.sleep(0.1)
    raise AssertionError(f"run {job_id} still running after {timeout} s")


def test_simulate_sweep_is_the_library_run_and_streams_progress(client):
    from moldgen.simulate import output
    from moldgen.simulate.run import simulate

    body = {"R": 20.0, "kind": "pressure", "pressure": "0.5,1", "mesh_size": 2.0}
    r = client.post("/api/simulate", json=body)
    assert r.status_code == 202
    job = r.json()
    events = []
    with client.stream("GET", job["events"]) as stream:
        for line in stream.iter_lines():
            if line.startswith("data: "):
                events.append(json.loads(line[6:]))
    assert events[-1]["state"] == "done" and events[-1]["id"] == job["id"]
    progress = [e["progress"] for e in events]
    assert progress == sorted(progress) and progress[-1] == 1.0
    sim = simulate(DesignSpec(R=20.0), pressures=[0.5, 1.0], h=2.0)
    ref = {**sim.to_dict(), "warnings": output.warnings(sim)}
    got = events[-1]["result"]
    assert got.pop("elapsed_s") > 0 and ref.pop("elapsed_s") > 0
    assert got == json.loads(json.dumps(ref))
    again = client.post("/api/simulate", json=body).json()  # answered from the finished run
    assert again["id"] == job["id"] and again["state"] == "done"


def test_simulate_cancel_ends_the_worker(client):
    # a design no other test simulates (the session's cache would answer at once)
    r = client.post("/api/simulate", json={"template": "swimmer", "theta": 0.123,
                                           "kind": "as_built"})
    assert r.status_code == 202
    job_id = r.json()["id"]
    job = client.app_jobs.get(job_id)
    time.sleep(0.3)
    s = client.delete(f"/api/simulate/{job_id}").json()
    assert s["state"] == "cancelled" and s["result"] is None
    assert not job.process.is_alive()
    assert client.get(f"/api/simulate/{job_id}").json()["state"] == "cancelled"


def test_simulate_runs_are_bounded_and_inputs_checked(client):
    ids = []
    for theta in (0.5, 1.0):
        r = client.post("/api/simulate", json={"theta": theta, "kind": "as_built"})
        assert r.status_code == 202
        ids.append(r.json()["id"])
    try:
        r = client.post("/api/simulate", json={"theta": 2.0, "kind": "as_built"})
        assert r.status_code == 429 and "at most 2" in r.json()["error"]
    finally:
        for job_id in ids:
            client.delete(f"/api/simulate/{job_id}")
    assert client.post("/api/simulate", json={"kind": "x"}).status_code == 422
    r = client.post("/api/simulate", json={"kind": "pressure", "pressure": "-1"})
    assert r.status_code == 422 and r.json()["error"] == _cli_error(
        "simulate", "--pressure", "-1")
    r = client.post("/api/simulate", json={"kind": "volume", "volume": "1", "mesh_size": 0.1})
    assert r.status_code == 422 and r.json()["param"] == "--mesh-size"
    assert client.app_jobs.running() == []


def test_serve_binds_loopback_by_default(monkeypatch):
    import uvicorn

    seen = {}
    monkeypatch.setattr(uvicorn, "run", lambda app, **kw: seen.update(kw, app=app))
    res = CliRunner().invoke(main, ["serve", "--port", "8799"])
    assert res.exit_code == 0, res.output
    assert seen["host"] == "127.0.0.1" and seen["port"] == 8799
    assert seen["app"].allowed == {"127.0.0.1", "localhost", "[::1]", "::1"}
    res = CliRunner().invoke(main, ["serve", "--host", "0.0.0.0"])
    assert seen["host"] == "0.0.0.0" and seen["app"].allowed is None
    assert "warning: --host 0.0.0.0 answers other machines too" in res.output


def test_cli_serve_is_lazy_and_explains_a_missing_extra():
    code = ("import sys\n"
            "from moldgen.cli import main\n"
            "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
            "try:\n    main(['serve', '--help'])\nexcept SystemExit:\n    pass\n"
            "heavy = [m for m in ('starlette', 'uvicorn', 'manifold3d', 'trimesh') "
            "if m in sys.modules]\n"
            "assert not heavy, heavy\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert "serve" in res.stdout and "--port" in res.stdout
    code = ("import sys\nsys.modules['uvicorn'] = None\n"
            "import importlib.util\n_find = importlib.util.find_spec\n"
            "importlib.util.find_spec = lambda n, *a: None if n == 'uvicorn' else _find(n, *a)\n"
            "from moldgen.cli import main\nmain(['serve'])\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode != 0 and "Traceback" not in res.stderr
    assert "Error: moldgen serve needs uvicorn: pip install" in res.stderr


def test_verdict_is_the_build_reports(client):
    """The page's verdict is the library's (moldgen.simulate.verdict.as_built): the same block
    a build's report carries."""
    from moldgen.simulate.verdict import as_built

    spec = DesignSpec(R=20.0)
    got = jobs_mod.as_built(spec)
    want = as_built(spec).to_dict()
    drop = ("elapsed_s",)
    assert {k: v for k, v in got.items() if k not in drop} == {
        k: v for k, v in want.items() if k not in drop}


def test_every_static_file_ships_in_the_wheel():
    """pyproject's package-data globs for moldgen.serve match every file of its static/."""
    import fnmatch
    import tomllib

    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    globs = data["package-data"]["moldgen.serve"]
    static = ROOT / "moldgen" / "serve" / "static"
    files = [p.relative_to(static.parent).as_posix() for p in static.rglob("*") if p.is_file()]
    assert "static/vendor/three/three.min.js" in files and "static/vendor/three/LICENSE" in files

    def shipped(path: str, glob: str) -> bool:  # setuptools' globs: '*' stays in one folder
        a, b = path.split("/"), glob.split("/")
        return len(a) == len(b) and all(fnmatch.fnmatch(x, y) for x, y in zip(a, b))
    missing = [f for f in files if not any(shipped(f, g) for g in globs)]
    assert missing == []


# --- every served FE computation has a time bound ------------------------------------------------
def _request_workers() -> list:
    """Processes forked for served requests and runs: the forkserver's children."""
    import psutil

    me = psutil.Process()
    servers = [p for p in me.children() if "forkserver" in " ".join(p.cmdline())]
    return [c for s in servers for c in s.children(recursive=True)]


def test_an_extreme_design_is_answered_within_the_bound(tmp_builds):
    """R = 1000 mm: its as-built FE takes minutes (`moldgen predict --R 1000` ran > 20 s).
    Predict and the profile picture answer 422 with one line once the bound is up, the worker
    killed; a normal design still gets its as-built number well within the bound."""
    from moldgen.prediction import predict

    deadline = 4.0
    app = create_app(allowed_hosts=("testserver",), tmp_dir=str(tmp_builds),
                     fe_deadline_s=deadline)
    with TestClient(app) as c:
        for call in (lambda: c.post("/api/predict", json={"R": 1000}),
                     lambda: c.get("/api/picture/profile", params={"R": "1000"})):
            t0 = time.monotonic()
            r = call()
            took = time.monotonic() - t0
            assert r.status_code == 422, r.text
            msg = r.json()["error"]
            assert f"did not finish within {deadline:g} s" in msg and "moldgen predict" in msg
            assert "\n" not in msg
            assert deadline <= took < deadline + 3.0
            assert _request_workers() == []  # killed and joined, not left running
        t0 = time.monotonic()
        r = c.post("/api/predict", json={"theta": -1.5, "rin": 0.5})
        took = time.monotonic() - t0
        assert r.status_code == 200 and took < deadline
        expected = predict(DesignSpec(theta=-1.5, rin=0.5)).as_built.points[0].phi_deg
        assert r.json()["as_built"]["points"][0]["phi_deg"] == pytest.approx(expected, rel=1e-9)


def test_a_background_run_past_its_bound_is_stopped(monkeypatch):
    monkeypatch.setattr(jobs_mod, "SIMULATE_DEADLINE_S", 1.0)
    jobs = jobs_mod.Jobs()
    try:
        job = jobs.start("as_built", DesignSpec(R=1000.0))
        t_end = time.monotonic() + 10
        while job.state == "running" and time.monotonic() < t_end:
            time.sleep(0.1)
        assert job.state == "error" and "stopped after 1 s" in job.error
        job.process.join(timeout=5)
        assert not job.process.is_alive()
    finally:
        jobs.shutdown()
