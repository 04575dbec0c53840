"""``--scheduler``: the same catalogue on a Dask LocalCluster equals the local run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from moldgen import catalogue as cat
from moldgen.catalogue import cluster as dask_path

HERE = Path(__file__).resolve().parent
distributed = pytest.importorskip("distributed", reason="dask[distributed] not installed "
                                  "(pip install -e '.[test]')")

GRID = {"theta": "-1.5,1.5", "rin": "0,0.5", "R": "28"}
VOLATILE = ("status", "build_s")


def _comparable(rows):
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0", silence_logs=40) as c:
        yield c


def _run(root, **kw):
    g = cat.parse_grid(GRID)
    return cat.run_catalogue(cat.expand(g), root, grid=g, **kw)


def test_dask_equals_local_standin(tmp_path, cluster, monkeypatch):
    monkeypatch.syspath_prepend(str(HERE))
    local = _run(tmp_path / "local", jobs=2, builder="catalogue_standin:build_design",
                 preview=False)
    remote = _run(tmp_path / "dask", scheduler=cluster.scheduler_address,
                  builder="catalogue_standin:build_design", preview=False)
    assert local.ok and remote.ok and remote.built == 4
    assert _comparable(remote.rows) == _comparable(local.rows)
    again = _run(tmp_path / "dask", scheduler=cluster.scheduler_address,
                 builder="catalogue_standin:build_design", preview=False)
    assert again.skipped == 4  # checked before submitting: nothing sent to the cluster


def test_bad_scheduler_is_a_clear_error(tmp_path, monkeypatch):
    # nothing listens on port 1: the connection is refused at once and retried until the
    # timeout; half a second is enough to take the same path as the default's 20 s
    monkeypatch.setattr(dask_path, "DASK_CONNECT_TIMEOUT_S", 0.5)
    with pytest.raises(cat.CatalogueError, match="cannot connect"):
        _run(tmp_path / "x", scheduler="tcp://127.0.0.1:1", builder="catalogue_standin:build_design",
             preview=False)


def test_dask_equals_local_real_build(tmp_path, cluster):
    """The real pipeline on the cluster: the same rows and byte-identical meshes (STL; the
    report's timings and 3MF zip timestamps differ run to run, so they are left out)."""
    grid = cat.parse_grid({"theta": "-1.5,3", "rin": "0.5", "R": "38", "tolerance": "0.5"})
    kw = dict(grid=grid, parts=["top"], formats=["stl"])
    local = cat.run_catalogue(cat.expand(grid), tmp_path / "local", jobs=1, **kw)
    remote = cat.run_catalogue(cat.expand(grid), tmp_path / "dask",
                               scheduler=cluster.scheduler_address, **kw)
    assert local.built == remote.built == 2

    assert _comparable(remote.rows) == _comparable(local.rows)

    def stl_digests(root):
        out = {}
        for r in local.rows:
            files = json.loads((root / r["id"] / "report.json").read_text())["files"]
            out.update({f"{r['id']}/{k}": v for k, v in files.items() if k.endswith(".stl")})
        return out

    assert stl_digests(tmp_path / "local")  # the build's manifest has the meshes
    assert stl_digests(tmp_path / "dask") == stl_digests(tmp_path / "local")
