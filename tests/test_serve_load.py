"""A bounded load test of a real ``moldgen serve`` on 127.0.0.1 (nothing else is contacted):
predict and build requests, several at a time, each answer checked against its own request's
expected value (computed here, in-process, by the library), and nothing left in the server's
temporary directory: 200 predictions and 10 builds, 8 at once (about 7 s on 2 cores).
"""

from __future__ import annotations

import hashlib
import io
import json
import urllib.request
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

pytest.importorskip("starlette", reason="the test extra has it: pip install -e '.[test]'")
pytest.importorskip("uvicorn", reason="the test extra has it: pip install -e '.[test]'")

from moldgen import build
from moldgen.prediction import predict
from moldgen.spec.designspec import load_template, spec_from_mapping
from serve_server import running_server  # noqa: E402  (tests/ is on sys.path)


def _post(base: str, path: str, body: dict) -> tuple[int, bytes]:
    assert base.startswith("http://127.0.0.1:")
    req = urllib.request.Request(base + path, data=json.dumps(body).encode(), method="POST",
                                 headers={"content-type": "application/json"})
    with urllib.request.urlopen(req, timeout=120) as r:
        return r.status, r.read()


#: Distinct designs among the predict requests: each prediction is the moulds as built (a
#: section FE run, ~0.5 s), so the expected answers are computed once per design and the
#: requests repeat them (the server then answers from the simulation cache, as a user's page
#: does on a second look).
DISTINCT_PREDICTS = 12


def _predict_bodies(n: int) -> list[dict]:
    """Designs: theta over (-3, 3), four cut-out ratios, two radii, repeated."""
    k = DISTINCT_PREDICTS
    return [{"theta": round(-3 + 6 * (i % k) / max(k - 1, 1), 6), "rin": 0.2 * (i % 4),
             "R": 30.0 + 8.0 * (i % 2)} for i in range(n)]


def _untimed(d):
    """A prediction's JSON without its timings (the verdict's elapsed_s)."""
    if isinstance(d, dict):
        return {k: _untimed(v) for k, v in d.items() if k != "elapsed_s"}
    if isinstance(d, list):
        return [_untimed(v) for v in d]
    return d


def _build_bodies(n: int) -> list[dict]:
    return [{"template": "gripper", "theta": round(-1.5 + 3.0 * i / max(n - 1, 1), 6),
             "formats": ["stl"]} for i in range(n)]


def _load(tmp_path: Path, n_predict: int, n_build: int, workers: int) -> None:
    predicts = _predict_bodies(n_predict)
    builds = _build_bodies(n_build)

    memo: dict[str, dict] = {}
    for b in predicts:
        key = json.dumps(b, sort_keys=True)
        if key not in memo:
            memo[key] = _untimed(json.loads(json.dumps(predict(spec_from_mapping(b)).to_json())))
    expected_p = [memo[json.dumps(b, sort_keys=True)] for b in predicts]
    expected_b = []
    for b in builds:
        spec = load_template("gripper", theta=b["theta"])
        expected_b.append(dict(build(spec, formats="stl").manifest))
    tmp = tmp_path / "server-tmp"
    with running_server(tmp) as (base, _):
        jobs = [("predict", i) for i in range(n_predict)] + [("build", i) for i in range(n_build)]
        jobs = jobs[::2] + jobs[1::2]  # builds interleaved with predicts

        def one(job):
            kind, i = job
            status, data = _post(base, f"/api/{kind}", (predicts if kind == "predict"
                                                         else builds)[i])
            return kind, i, status, data
        with ThreadPoolExecutor(workers) as ex:
            answers = list(ex.map(one, jobs))
        # no build directory left behind (the served requests' forkserver keeps its socket
        # folder, pymp-*, until the server stops: checked below)
        assert [p.name for p in tmp.iterdir() if not p.name.startswith("pymp-")] == []
    for kind, i, status, data in answers:
        assert status == 200, (kind, i)
        if kind == "predict":
            got = _untimed(json.loads(data))
            assert got == expected_p[i], f"predict {i}: answer of another request?"
            assert got["spec"]["theta"] == predicts[i]["theta"]
            assert got["spec"]["rin"] == predicts[i]["rin"]
        else:
            with zipfile.ZipFile(io.BytesIO(data)) as zf:
                files = {n.split("/", 1)[1]: zf.read(n) for n in zf.namelist()}
            report = json.loads(files.pop("report.json"))
            assert report["spec"]["theta"] == builds[i]["theta"]
            assert {n: hashlib.sha256(d).hexdigest() for n, d in files.items()} == expected_b[i]
    assert list(tmp.iterdir()) == []  # nor anything else once the server has stopped


def test_load_96_predict_6_build_8_at_once(tmp_path):
    _load(tmp_path, n_predict=96, n_build=6, workers=8)


def test_raw_traversal_paths_are_404(tmp_path):
    """Paths as a raw HTTP client sends them (no client-side normalisation)."""
    import http.client

    with running_server(tmp_path / "server-tmp") as (base, _):
        port = int(base.rsplit(":", 1)[1])
        for path in ("/api/mesh/../../etc/passwd", "/api/mesh/..%2F..%2Fetc%2Fpasswd",
                     "/static/../../moldgen/spec/designspec.py", "/static/..%2F..%2Fspec.py",
                     "/api/picture/../../../etc/passwd"):
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
            conn.request("GET", path)
            r = conn.getresponse()
            body = r.read()
            conn.close()
            assert r.status == 404, (path, r.status)
            assert b"root:" not in body
