"""The catalogue's index files and its process hygiene: the page escapes what it shows, shows
optional prediction columns when present, the progress display, no child process left behind."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

import moldgen
from moldgen import catalogue as cat
from moldgen.catalogue import index, rows
from moldgen.cli.catalogue import _Progress

from test_catalogue import GRID24, MAIN, STANDIN, _env, _run

HERE = Path(__file__).resolve().parent
EVIL = "<script>alert('x')</script>"


def _row(did="abc", **kw):
    base = {"id": did, "name": "n1", "status": "built", "spec": {"theta": 0.0, "rin": 0.0},
            "phi_thin_deg": 1.0, "phi_composite_deg": 0.9, "files": ["a.stl"], "preview": {}}
    base.update(kw)
    return base


def test_page_escapes_names_values_errors_and_files():
    rs = [_row(name=EVIL, spec={"theta": 0.0, "profile": EVIL}, files=[EVIL + ".stl"]),
          _row("invalid-x", status="failed", error=f"bad {EVIL} & worse", files=[],
               spec={"theta": 1.0, "profile": "flat"})]
    page = index.index_html(rs, {"theta": [0.0, 1.0], "profile": [EVIL, "flat"]},
                            {"total": 2, "built": 1, "failed": 1})
    assert "alert(" in page  # it is shown ...
    assert EVIL not in page and "<script>alert" not in page  # ... but never as markup
    assert "&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt;" in page
    assert "bad &lt;script&gt;" in page and "&amp; worse" in page
    # the page's own scripts: the sorting code and the JSON data, nothing else
    assert page.count("<script") == 2


def test_optional_prediction_columns_shown_when_present():
    plain = [_row("a"), _row("b")]
    page = index.index_html(plain, {}, {"total": 2})
    assert "phi_deg_fe" not in page and "adhesion_force_n" not in page
    assert "phi_deg_fe" not in index.index_csv(plain).splitlines()[0]
    extra = [_row("a", phi_deg_fe=12.345, adhesion_force_n=0.25), _row("b")]
    page = index.index_html(extra, {}, {"total": 2})
    assert 'data-key="phi_deg_fe"' in page and 'data-key="adhesion_force_n"' in page
    assert 'data-col="phi_deg_fe" data-v="12.345">12.35<' in page
    assert 'data-key="cavity_pressure_kpa"' not in page  # no row has it
    header = index.index_csv(extra).splitlines()[0].split(",")
    assert header[-3:] == ["phi_deg_fe", "adhesion_force_n", "files"]


def test_summarise_copies_optional_prediction_values():
    from moldgen.spec.designspec import DesignSpec

    tiers = {"thin": {"valid": False, "reasons": ["thin-film limit"]},
             "composite": {"valid": True, "reasons": []},
             "large": {"valid": True, "reasons": []}}
    report = {"prediction": {"phi_deg": 3.0, "plate": {
        "phi_deg_thin": 10.0, "phi_deg_composite": 9.0, "phi_deg_large": 8.5,
        "gripper_aperture_mm": float("nan"), "tiers": tiers}}}
    row = rows.summarise(report, DesignSpec())
    assert row["phi_deg_large"] == 8.5 and row["phi_composite_deg"] == 9.0
    assert row["phi_thin_deg"] is None  # an invalid tier: no number in the index
    assert row["gripper_aperture_mm"] is None  # not finite: no value
    assert "phi_deg_fe" not in row  # absent: no column


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_on_a_terminal_lines_otherwise():
    statuses = ["skipped", "built", "failed"]
    tty = _Tty()
    with _Progress(3, stream=tty) as p:
        for i, s in enumerate(statuses, 1):
            p({"id": f"d{i}", "status": s}, i, 3)
    out = tty.getvalue()
    assert "3/3" in out and out.count("\r") >= 3 and "built 1 skipped 1 failed 1" in out
    assert "[1/3]" not in out
    plain = io.StringIO()
    with _Progress(3, stream=plain) as p:
        for i, s in enumerate(statuses, 1):
            p({"id": f"d{i}", "status": s, "error": "boom" if s == "failed" else None}, i, 3)
    lines = plain.getvalue().splitlines()
    assert [ln.split()[0] for ln in lines] == ["[1/3]", "[2/3]", "[3/3]"]
    assert "d3 failed: boom" in lines[2] and "\r" not in plain.getvalue()


# --- no process left behind --------------------------------------------------------------------

def _procs() -> dict[int, tuple[int, int]]:
    """pid -> (ppid, session) of every process (zombies included)."""
    out = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            stat = Path(f"/proc/{d}/stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        out[int(d)] = (int(fields[1]), int(fields[3]))
    return out


def _descendants(pid: int) -> set[int]:
    procs = _procs()
    found, todo = set(), [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, (pp, _) in procs.items() if pp == p]
        found.update(kids)
        todo.extend(kids)
    return found


pytestmark_linux = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")


@pytestmark_linux
@pytest.mark.parametrize("method", ["forkserver", "spawn"])
def test_no_child_process_alive_after_run_catalogue(tmp_path, monkeypatch, method):
    from moldgen.catalogue import pool

    monkeypatch.setattr(pool, "CATALOGUE_START_METHOD", method)
    monkeypatch.syspath_prepend(str(HERE))
    monkeypatch.setenv("STANDIN_CRASH_THETA", "1.5")  # a worker replaced part-way, too
    before = _descendants(os.getpid())
    r = _run(tmp_path / "cat", jobs=2)
    assert r.built == 18 and r.failed == 6
    assert _descendants(os.getpid()) - before == set()


@pytestmark_linux
def test_no_process_of_the_cli_alive_after_it_exits(tmp_path):
    grid = [a for k, v in GRID24.items() for a in (f"--{k}", v)]
    proc = subprocess.Popen([sys.executable, "-c", MAIN, "catalogue", *grid, "--out",
                             str(tmp_path / "cat"), "--builder", STANDIN, "--no-preview",
                             "--jobs", "2"], env=_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True)
    seen: set[int] = set()
    try:
        while proc.poll() is None:  # the workers, forkserver and tracker while it runs
            seen |= {p for p, (_, sid) in _procs().items() if sid == proc.pid}
            time.sleep(0.02)
        err = proc.stderr.read().decode()
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.stderr.close()
    assert proc.returncode == 0, err
    assert len(seen - {proc.pid}) >= 2, "expected to see the worker processes"
    left = {p for p, (_, sid) in _procs().items() if sid == proc.pid}
    assert left == set(), f"processes of the catalogue still alive after it exited: {left}"


#: ``moldgen`` as a terminal's foreground job runs it: SIGINT raises KeyboardInterrupt. Set in
#: the child because a process started with SIGINT ignored keeps ignoring it (Python installs
#: its handler only over SIG_DFL), and a shell starts its background jobs so: under
#: ``pytest ... &`` the child ignored the Ctrl-C below and built all 10 designs.
MAIN_FOREGROUND = "import signal; signal.signal(signal.SIGINT, signal.default_int_handler); " + MAIN


def _interrupted_catalogue(root: Path, ready) -> tuple[int, str, int]:
    """Run a 10-design catalogue (2 workers), SIGINT its process group -- what a terminal's
    Ctrl-C sends -- once ``ready(session_id)`` is true; (exit code, stderr, designs built)."""
    import signal

    proc = subprocess.Popen([sys.executable, "-c", MAIN_FOREGROUND, "catalogue", "--theta",
                             "-1.5:3:0.5", "--R", "28", "--out", str(root), "--builder", STANDIN,
                             "--no-preview", "--jobs", "2"], env=_env(STANDIN_SLEEP="0.3"),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        t0 = time.monotonic()
        while not ready(proc.pid):
            assert proc.poll() is None and time.monotonic() - t0 < 60
            time.sleep(0.02)
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=30)
        err = proc.stderr.read().decode()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.stderr.close()
    assert {p for p, (_, sid) in _procs().items() if sid == proc.pid} == set(), err
    return proc.returncode, err, len(list(root.glob("*/" + cat.DESIGN_FILE)))


@pytestmark_linux
def test_ctrl_c_stops_the_catalogue_and_its_workers(tmp_path):
    """Ctrl-C part-way: the workers ignore it, the catalogue kills them and exits; no
    traceback, no process left."""
    root = tmp_path / "cat"
    code, err, built = _interrupted_catalogue(
        root, lambda _sid: len(list(root.glob("*/" + cat.DESIGN_FILE))) >= 2)
    assert code != 0 and "Traceback" not in err, err
    assert built < 10  # stopped part-way


@pytestmark_linux
def test_ctrl_c_while_the_forkserver_starts(tmp_path):
    """Ctrl-C while the forkserver is still importing the build's modules (a second or more)
    and the workers are being forked: neither child dies of it with a traceback, and the
    catalogue still stops them all."""
    def forkserver_importing(sid: int) -> bool:
        """The forkserver has numpy loaded: it is importing PRELOAD (the CAD kernel, moldgen's
        geometry come after numpy)."""
        for pid, (_, s) in _procs().items():
            if s == sid:
                try:
                    if b"multiprocessing.forkserver" in Path(f"/proc/{pid}/cmdline").read_bytes() \
                            and "_multiarray_umath" in Path(f"/proc/{pid}/maps").read_text():
                        return True
                except OSError:
                    pass
        return False

    code, err, built = _interrupted_catalogue(tmp_path / "cat", forkserver_importing)
    assert code != 0 and "Traceback" not in err, err
    assert built < 10


def test_workers_are_pinned_one_core_each_only_when_they_fit():
    """Two or more workers on at most as many usable cores: one core each (round robin);
    otherwise no pinning (a single worker, or more workers than cores, shares them all)."""
    import os

    from moldgen.catalogue.pool import _worker_cpus

    cpus = sorted(os.sched_getaffinity(0))
    assert _worker_cpus(1) == []
    assert _worker_cpus(len(cpus) + 1) == []
    if len(cpus) >= 2:
        assert _worker_cpus(2) == cpus


# --- the index is streamed from the run's row store -----------------------------------------

def _store_of(tmp_path, rows_list):
    from moldgen.catalogue.result import RowStore

    store_ = RowStore(tmp_path / ".tmp")
    for r in reversed(rows_list):  # arrival order is not grid order
        store_.add(r)
    store_.order(r["id"] for r in rows_list)
    return store_


def _many_rows(n):
    out = []
    for i in range(n):
        r = _row(f"d{i:05d}", spec={"theta": -3 + 6 * i / max(n - 1, 1), "rin": 0.0,
                                    "R": 38.0, "name": f"n{i}", "profile": "flat"},
                 as_built_phi_4ml_deg=1.0 + i, cavity_volume_ml=4.0, triangles=1000 + i,
                 preview={"layout": "layout.svg"}, files=[f"f{j}.stl" for j in range(8)],
                 manifest={"a.stl": "0" * 64}, nested={"l": [], "d": {}, "x": [1, {"y": None}]})
        if i % 7 == 3:
            r = dict(r, status="failed", error=f"boom <{i}> & \"q\"", files=[])
        out.append(r)
    return out


@pytest.mark.parametrize("n", [0, 1, 5])
def test_streamed_index_is_the_whole_document_dumped(tmp_path, n):
    """index.json written row by row is byte for byte ``dumps`` of the whole document (the
    text written before the index was streamed), and the CSV and page are what the functions
    over a list of rows give."""
    from moldgen.catalogue.result import CatalogueResult
    from moldgen.catalogue.store import dumps

    rows_list = _many_rows(n)
    grid = {"theta": sorted({r["spec"]["theta"] for r in rows_list}) or [0.0]}
    rs = _store_of(tmp_path, rows_list)
    assert list(rs) == rows_list and len(rs) == n and rs[-1:] == rows_list[-1:]
    root = tmp_path / "cat"
    root.mkdir()
    result = CatalogueResult(root, rs, grid, 0.0, [])
    index.write_index(result)
    plain = [{k: v for k, v in r.items() if k != "manifest"} for r in rows_list]
    summary = {"built": sum(r["status"] == "built" for r in rows_list), "skipped": 0,
               "failed": sum(r["status"] == "failed" for r in rows_list), "total": n}
    doc = {"tool_version": moldgen.__version__,
           "grid": grid, "summary": summary, "designs": plain}
    assert (root / "index.json").read_text() == dumps(doc)
    assert (root / "index.csv").read_text() == index.index_csv(plain)
    assert (root / "index.html").read_text() == index.index_html(plain, grid, summary)
    assert (result.built, result.failed) == (summary["built"], summary["failed"])


def test_row_store_keeps_the_last_row_of_an_id(tmp_path):
    rs = _store_of(tmp_path, [_row("a"), _row("b")])
    rs.add(_row("a", status="failed", error="again"))
    assert [r["status"] for r in rs] == ["failed", "built"] and rs.count("failed") == 1
    with pytest.raises(KeyError):
        rs.order(["a", "zzz"])


def test_writing_the_index_holds_one_row_at_a_time(tmp_path):
    """The allocations while the index is written do not grow with the number of rows
    beyond the few values per row that the summary plots draw (< 1.5 kB a row here; each
    row is ~3 kB of JSON, and holding the rows, or the page's text, took > 10 kB a row)."""
    import tracemalloc

    from moldgen.catalogue.result import CatalogueResult

    index.prepare()
    peaks = {}
    for n in (60, 360):
        rs = _store_of(tmp_path / str(n), _many_rows(n))
        root = tmp_path / f"cat{n}"
        root.mkdir()
        result = CatalogueResult(root, rs, {"theta": [0.0, 1.0]}, 0.0, [])
        index.write_index(result)  # warm (imports, caches)
        tracemalloc.start()
        try:
            base = tracemalloc.get_traced_memory()[0]
            index.write_index(result)
            peaks[n] = tracemalloc.get_traced_memory()[1] - base
        finally:
            tracemalloc.stop()
    per_row = (peaks[360] - peaks[60]) / 300
    assert per_row < 1500, (peaks, per_row)
