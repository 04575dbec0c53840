"""Catalogue orchestration: grid parsing, ids, incremental skip, failure isolation, crash safety.

The build itself is the stand-in of ``catalogue_standin.py`` (no CSG), so these tests are about
the runner; ``test_catalogue_real.py`` runs the real pipeline.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import moldgen
from moldgen import catalogue as cat
from moldgen.catalogue import store
from moldgen.errors import SpecError

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
STANDIN = "catalogue_standin:build_design"
MAIN = "from moldgen.cli import main; main()"
GRID24 = {"theta": "-1.5:3:1.5", "rin": "0,0.25,0.5", "R": "28,38"}


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(HERE), str(REPO), env.get("PYTHONPATH", "")])
    env.update(extra)
    return env


def _run(root, grid=GRID24, **kw):
    g = cat.parse_grid(grid)
    kw.setdefault("builder", STANDIN)
    kw.setdefault("preview", False)
    kw.setdefault("jobs", 1)
    return cat.run_catalogue(cat.expand(g), root, grid=g, **kw)


def _calls(path: Path) -> list[str]:
    return path.read_text().split() if path.exists() else []


# --- grid parsing ----------------------------------------------------------------------------

def test_lists_and_inclusive_ranges():
    assert cat.parse_values("theta", "-1.5:3:0.75") == \
        ("theta", [-1.5, -0.75, 0.0, 0.75, 1.5, 2.25, 3.0])
    assert cat.parse_values("rin", "0,0.25,0.5") == ("rin", [0.0, 0.25, 0.5])
    # float noise of the step neither drops the end nor leaks into the values (-> the ids)
    assert cat.parse_values("theta", "0:0.3:0.1")[1] == [0.0, 0.1, 0.2, 0.3]
    assert cat.parse_values("theta", "3:-1.5:-1.5")[1] == [3.0, 1.5, 0.0, -1.5]
    # an off-grid stop is not included
    assert cat.parse_values("theta", "0:1:0.75")[1] == [0.0, 0.75]
    # mixed items, duplicates dropped, order kept
    assert cat.parse_values("R", "38, 28:30:1, 38")[1] == [38.0, 28.0, 29.0, 30.0]
    assert cat.parse_values("R", 38)[1] == [38.0]


def test_aliases_types_and_toml_values():
    assert cat.parse_values("hs", "9,10") == ("h_s", [9.0, 10.0])
    assert cat.parse_values("--Ef", "80") == ("E_f", [80.0])
    assert cat.parse_values("channel-width", "3") == ("channel_width", [3.0])
    assert cat.parse_values("assistors", "0:3:1") == ("n_assistors", [0, 1, 2, 3])
    assert cat.parse_values("model", "thin,composite") == ("model", ["thin", "composite"])
    assert cat.parse_values("theta", [-1.5, "0:1.5:1.5"])[1] == [-1.5, 0.0, 1.5]
    # -0.0 would hash differently from 0.0
    _, vals = cat.parse_values("theta", "-0.0")
    assert vals == [0.0] and str(vals[0]) == "0.0"


@pytest.mark.parametrize("key,value", [
    ("theta", "0:1:0"),          # zero step
    ("theta", "1:0:0.5"),        # step away from stop
    ("theta", "0:1"),            # not start:stop:step
    ("theta", "50"),             # outside the field's range
    ("theta", "a,b"),
    ("theta", "1,,2"),
    ("assistors", "1.5"),        # int field
    ("R", "1:1000000:0.001"),    # too many values
    ("bogus", "1"),
    ("name", "x"),               # not griddable
])
def test_bad_grids_fail_before_building(key, value):
    with pytest.raises(SpecError):
        cat.parse_values(key, value)


def test_repeated_axis_rejected():
    with pytest.raises(SpecError):
        cat.parse_grid({"hs": "9", "h_s": "10"})


def test_expand_ids_and_invalid_points():
    grid = cat.parse_grid(GRID24)
    designs = cat.expand(grid, {"h_f": 2.0})
    assert len(designs) == 24
    assert len({d.id for d in designs}) == 24
    for d in designs:
        assert d.spec.h_f == 2.0
        assert d.id == d.spec.digest(moldgen.__version__)
    # the same spec twice is one design
    assert len(cat.expand(cat.parse_grid({"rin": "0.5", "assistors": "-1,3"}))) == 1
    # each value valid, the combination not (h_c >= h_s): a failed design, not an abort
    ds = cat.expand(cat.parse_grid({"hc": "5,9", "hs": "9"}))
    assert [d.spec is None for d in ds] == [False, True]
    assert ds[1].id.startswith("invalid-") and "h_s" in ds[1].error


def test_example_config(tmp_path):
    cfg = cat.load_config(REPO / "templates" / "catalogue-example.toml")
    assert len(cat.expand(cat.parse_grid(cfg.grid), cfg.base)) == 24
    assert cfg.parts == ["top_mould", "bottom_mould"]
    bad = tmp_path / "bad.toml"
    bad.write_text("[grid]\ntheta = '0'\n[oops]\nx = 1\n")
    with pytest.raises(SpecError):
        cat.load_config(bad)


# --- runner ----------------------------------------------------------------------------------

def test_builds_then_skips_without_building(tmp_path, monkeypatch):
    calls = tmp_path / "calls.txt"
    monkeypatch.setenv("STANDIN_CALLS", str(calls))
    monkeypatch.syspath_prepend(str(HERE))
    root = tmp_path / "cat"
    r1 = _run(root)
    assert (r1.built, r1.skipped, r1.failed) == (24, 0, 0)
    assert len(_calls(calls)) == 24
    ids = [row["id"] for row in r1.rows]
    assert sorted(p.name for p in root.iterdir() if not p.name.startswith(".")
                  and not p.name.startswith("index.")) == sorted(ids)
    # the index has one row per design
    doc = json.loads((root / "index.json").read_text())
    assert [d["id"] for d in doc["designs"]] == ids
    assert len((root / "index.csv").read_text().splitlines()) == 25
    assert doc["designs"][0]["phi_thin_deg"] is not None
    assert doc["designs"][0]["silicone_mass_g"] == pytest.approx(26.75)

    r2 = _run(root)
    assert (r2.built, r2.skipped, r2.failed) == (0, 24, 0)
    assert len(_calls(calls)) == 24  # nothing rebuilt
    # the skipped rows carry the same results
    strip = lambda rows: [{k: v for k, v in r.items() if k not in ("status", "build_s")}
                          for r in rows]
    assert strip(r2.rows) == strip(r1.rows)

    # a changed file, a missing design.json, an extra part: exactly those rebuilt
    (root / ids[0] / "top_mould.stl").write_bytes(b"tampered")
    (root / ids[1] / cat.DESIGN_FILE).unlink()
    r3 = _run(root)
    assert r3.built == 2 and r3.skipped == 22
    assert _calls(calls)[24:] == [ids[0], ids[1]]
    r4 = _run(root, parts=["top_mould"])  # a subset of what was built: up to date
    assert r4.skipped == 24
    r5 = _run(root, force=True, grid={"theta": "0", "rin": "0", "R": "38"})
    assert r5.built == 1


def test_failure_isolation_and_worker_crash(tmp_path, monkeypatch):
    monkeypatch.setenv("STANDIN_FAIL_THETA", "0")
    monkeypatch.setenv("STANDIN_CRASH_THETA", "1.5")
    monkeypatch.syspath_prepend(str(HERE))
    root = tmp_path / "cat"
    r = _run(root, jobs=2)
    assert (r.built, r.failed) == (12, 12)
    for row in r.rows:
        theta = row["spec"]["theta"]
        if theta == 0:
            assert row["status"] == "failed" and "stand-in failure" in row["error"]
        elif theta == 1.5:
            assert row["status"] == "failed" and "worker process died" in row["error"]
        else:
            assert row["status"] == "built"
            assert cat.check_design(root, row["id"], preview=False) is not None
        if row["status"] == "failed":
            assert not (root / row["id"]).exists()
    csv_text = (root / "index.csv").read_text()
    assert csv_text.count(",failed,") == 12
    # the crashed workers' temp dirs are removed by the next run, which rebuilds the failures
    monkeypatch.delenv("STANDIN_FAIL_THETA")
    monkeypatch.delenv("STANDIN_CRASH_THETA")
    r2 = _run(root, jobs=2)
    assert (r2.built, r2.skipped, r2.failed) == (12, 12, 0)
    assert r2.removed_stale  # the crashed workers left theirs
    assert list((root / cat.TMP_DIR).iterdir()) == []


def test_killed_worker_fails_only_its_design(tmp_path, monkeypatch):
    """A worker killed by a signal mid-build (the OOM killer): that design fails, the designs
    queued behind it in the same worker are built by a fresh one."""
    monkeypatch.setenv("STANDIN_KILL_THETA", "-1.5")
    monkeypatch.syspath_prepend(str(HERE))
    r = _run(tmp_path / "cat", jobs=2)
    assert (r.built, r.failed) == (18, 6)
    for row in r.rows:
        if row["spec"]["theta"] == -1.5:
            assert "worker process died (exit code -9)" in row["error"]
        else:
            assert row["status"] == "built"


def test_stale_temp_dirs_removed_live_ones_kept(tmp_path):
    root = tmp_path / "cat"
    tmp = root / cat.TMP_DIR
    tmp.mkdir(parents=True)
    (tmp / "dead-1").mkdir()
    (tmp / "dead-1" / "half.stl").write_bytes(b"x")
    (tmp / "dead-1.lock").write_text("")
    (tmp / "dead-2.old").mkdir()          # no lock at all: stale
    (tmp / "live-3").mkdir()
    live = store.flock(tmp / "live-3.lock")  # a builder that is still running
    try:
        removed = cat.clean_stale(root)
        assert sorted(removed) == ["dead-1", "dead-2.old"]
        assert sorted(p.name for p in tmp.iterdir()) == ["live-3", "live-3.lock"]
    finally:
        live.close()
    cat.clean_stale(root)
    assert list(tmp.iterdir()) == []


def test_one_run_per_root(tmp_path):
    root = tmp_path / "cat"
    root.mkdir()
    held = store.flock(root / cat.LOCK_FILE)
    try:
        with pytest.raises(cat.CatalogueError, match="another catalogue"):
            _run(root)
    finally:
        held.close()


def test_cli_exit_code_and_summary(tmp_path):
    root = tmp_path / "cat"
    cmd = [sys.executable, "-c", MAIN, "catalogue", "--theta", "-1.5,0", "--R", "28",
           "--out", str(root), "--builder", STANDIN, "--no-preview", "--jobs", "1"]
    ok = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert "2 built, 0 skipped" in ok.stderr and "[2/2]" in ok.stderr
    bad = subprocess.run(cmd + ["--hc", "5,9", "--hs", "9", "--force"], env=_env(STANDIN_FAIL_THETA="0"),
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 1
    assert "FAILED" in bad.stderr and "3 failed" in bad.stderr


def test_local_path_does_not_import_dask(tmp_path):
    code = (
        "import sys, moldgen.catalogue as cat\n"
        "g = cat.parse_grid({'theta': '0,1.5', 'R': '28'})\n"
        f"r = cat.run_catalogue(cat.expand(g), {str(tmp_path / 'cat')!r}, jobs=2,"
        f" builder={STANDIN!r}, preview=False)\n"
        "assert r.built == 2, r.rows\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed'))\n"
        "assert not bad, bad\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=_env(), capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0 and "ok" in out.stdout, out.stderr


def _kill9_scenario(root: Path, grid_args: list[str], n: int, extra: list[str], env: dict,
                    min_done: int, timeout: float) -> None:
    """Start the CLI, kill -9 it once ``min_done`` designs are complete, re-run, check all."""
    cmd = [sys.executable, "-c", MAIN, "catalogue", *grid_args, "--out", str(root),
           "--jobs", "2", *extra]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    t0 = time.monotonic()

    def complete() -> int:
        return sum(1 for p in root.glob("*/" + cat.DESIGN_FILE))

    try:
        while complete() < min_done:
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() - t0 < timeout, "the catalogue made no progress"
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)  # the parent only: its workers must die with it
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.stderr.close()
    done_at_kill = complete()
    assert 0 < done_at_kill < n, "kill -9 did not land part-way"
    time.sleep(0.5)  # orphaned workers (if any survived) would keep writing now
    rerun = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout * 4)
    assert rerun.returncode == 0, rerun.stderr
    doc = json.loads((root / "index.json").read_text())
    rows = doc["designs"]
    assert len(rows) == n and len({r["id"] for r in rows}) == n
    assert all(r["status"] in ("built", "skipped") for r in rows)
    assert sum(r["status"] == "skipped" for r in rows) >= done_at_kill
    dirs = sorted(p.name for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
    assert dirs == sorted(r["id"] for r in rows)  # nothing lost, nothing duplicated
    for r in rows:
        assert cat.check_design(root, r["id"], preview=False) is not None, r["id"]  # every file verified
    assert list((root / cat.TMP_DIR).iterdir()) == []  # nothing half-written left


def test_kill9_then_rerun_completes_fast(tmp_path):
    _kill9_scenario(tmp_path / "cat", ["--theta", "-1.5:3:1.5", "--rin", "0,0.5", "--R", "28"],
                    8, ["--builder", STANDIN, "--no-preview"], _env(STANDIN_SLEEP="0.4"),
                    min_done=2, timeout=60)


@pytest.mark.parametrize("option,value,bad", [("--formats", "stl,obj", "obj"),
                                              ("--parts", "top,lid", "lid")])
def test_cli_bad_part_or_format_name_is_one_line(tmp_path, option, value, bad, monkeypatch):
    # in-process (click's runner): the message and exit code, not the process, are the point;
    # test_cli_exit_code_and_summary runs the command as a real process
    from click.testing import CliRunner

    from moldgen.cli import main

    monkeypatch.syspath_prepend(str(HERE))
    root = tmp_path / "cat"
    out = CliRunner().invoke(main, ["catalogue", "--theta", "0", option, value,
                                    "--out", str(root), "--builder", STANDIN])
    assert out.exit_code == 1, out.output
    assert f"{option} = '{bad}' is invalid" in out.stderr and "Traceback" not in out.output
    assert not root.exists()  # nothing written
