"""Faults during ``moldgen build``: kill -9 at a random moment, a full disk, two builds at once.

* **kill -9** (10 times, slow): a rebuild of a design over its previous build (same name,
  another theta) is killed at a random moment. Every visible file left is complete -- byte for
  byte the previous build's or the new build's file of that name -- and the next build gives
  exactly the files of a clean build (the report equal but for its timings); the staging temp
  files the killed process left are removed by that next build.
* **ENOSPC** at the write layer (the file objects moldgen.files.export writes through fail after N
  bytes): one line naming the file and "No space left on device", exit != 0, and nothing
  partial -- no temp file; a new folder is removed again, a previous build is left as it was.
* **Two builds at once** of one design into one folder: both succeed, and the folder holds
  exactly a clean build's files.
"""

from __future__ import annotations

import errno
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import fuzz_support as F

ROOT = Path(__file__).resolve().parents[1]
BUILD = ["build", "--template", "gripper", "--no-verify", "--name", "g"]
TIMING_KEYS = ("build_s", "elapsed_s")


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(
        p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)}


def _cli(args: list[str], **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "moldgen.cli", *args], env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)


def _visible(d: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())
            if p.is_file() and not p.name.startswith(".")} if d.is_dir() else {}


def _hidden(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir() if p.name.startswith(".")) if d.is_dir() else []


def _strip(obj):
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items() if k not in TIMING_KEYS}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


def _same_file(name: str, got: bytes, want: bytes | None) -> bool:
    """Byte for byte; the report (which holds its build's timings) but for its timings."""
    if want is None:
        return False
    if name != "report.json":
        return got == want
    try:
        return _strip(json.loads(got)) == _strip(json.loads(want))
    except ValueError:
        return False


def _same_build(got: dict[str, bytes], want: dict[str, bytes]) -> bool:
    return set(got) == set(want) and all(_same_file(n, got[n], want[n]) for n in want)


@pytest.fixture(scope="module")
def references(tmp_path_factory):
    """Clean builds: A (the template) and B (theta 1.0), both named g; B's wall time."""
    root = tmp_path_factory.mktemp("refs")
    out = {}
    for key, extra in (("A", []), ("B", ["--theta", "1.0"])):
        t0 = time.perf_counter()
        p = _cli([*BUILD, *extra, "--out", str(root / key)])
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err.decode()
        out[key] = _visible(root / key)
        out[f"{key}_s"] = time.perf_counter() - t0
    assert set(out["A"]) == set(out["B"]) and out["A"] != out["B"]
    return out


def kill_once(refs: dict, work: Path, rng: random.Random, aim_at_writes: bool = False) -> dict:
    """One kill -9 of build B over a copy of build A at a random moment (``aim_at_writes``:
    0-30 ms after its first staging file appears, so the kill lands among the writes and
    renames); then the check and the next build. Returns what was seen (for the tally)."""
    d = work / "g"
    if d.exists():
        shutil.rmtree(d)
    d.mkdir(parents=True)
    for name, data in refs["A"].items():
        (d / name).write_bytes(data)
    p = _cli([*BUILD, "--theta", "1.0", "--out", str(d)])
    t0 = time.perf_counter()
    if aim_at_writes:  # the first staging temp file appears, then a random few ms
        while not _hidden(d) and p.poll() is None and time.perf_counter() - t0 < 60:
            time.sleep(0.0005)
        time.sleep(rng.uniform(0.0, 0.03))
    else:
        time.sleep(rng.uniform(0.0, refs["B_s"] * 1.1))
    p.send_signal(signal.SIGKILL)
    delay = time.perf_counter() - t0
    p.communicate(timeout=60)
    left = _visible(d)
    incomplete = [n for n, data in left.items()
                  if not any(_same_file(n, data, refs[k].get(n)) for k in ("A", "B"))]
    state = ("previous build" if _same_build(left, refs["A"]) else
             "new build" if _same_build(left, refs["B"]) else "mixed, each file complete")
    temps = _hidden(d)
    q = _cli([*BUILD, "--theta", "1.0", "--out", str(d)])
    _, err = q.communicate(timeout=300)
    after = _visible(d)
    rec = {"delay_s": round(delay, 3), "aimed": aim_at_writes, "killed_rc": p.returncode, "state": state,
           "temp_files_left": len(temps), "incomplete": incomplete,
           "next_rc": q.returncode, "next_identical": _same_build(after, refs["B"]),
           "temp_after_next": _hidden(d)}
    bad = (["partial"] if incomplete else []) + ([] if rec["next_identical"] else
                                                  ["next build differs"])
    bad += ["temp left after next build"] if rec["temp_after_next"] else []
    bad += [] if q.returncode == 0 else ["next build failed"]
    if incomplete and state != "previous build":
        state = "INCOMPLETE"
    F.tally("kill -9 build", "killed", bad, **{k: v for k, v in rec.items()
                                              if k not in ("incomplete",)})
    rec["violations"] = bad
    rec["next_err"] = err.decode()[-500:]
    return rec


@pytest.mark.slow
def test_kill_9_mid_build_ten_times(references, tmp_path):
    rng = random.Random(int(os.environ.get("MOLDGEN_FAULT_SEED", "27")))
    for i in range(10):  # half at any moment, half among the writes
        rec = kill_once(references, tmp_path / f"k{i}", rng, aim_at_writes=i % 2 == 1)
        assert not rec["violations"], rec


def test_kill_9_once(references, tmp_path):
    """The default run's slice: one kill during the write phase's neighbourhood."""
    rec = kill_once(references, tmp_path, random.Random(1), aim_at_writes=True)
    assert not rec["violations"], rec


# --- a full disk -------------------------------------------------------------------------------
class _FullDisk:
    """``os.fdopen`` for moldgen.files.export whose files take ``budget`` bytes in all, then fail
    with ENOSPC as a full file system does."""

    def __init__(self, budget: int):
        self.budget = budget
        self.real = os.fdopen

    def __call__(self, fd, mode="r", *a, **kw):
        fh = self.real(fd, mode, *a, **kw)
        owner = self

        class Limited:
            def __enter__(self):
                return self

            def __exit__(self, *exc):
                fh.close()

            def write(self, data):
                if len(data) > owner.budget:
                    fh.write(data[:owner.budget])
                    owner.budget = 0
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
                owner.budget -= len(data)
                return fh.write(data)

            def __getattr__(self, name):
                return getattr(fh, name)
        return Limited()


@pytest.mark.parametrize("budget", [0, 50_000, 400_000, 10 ** 9 - 1])
@pytest.mark.parametrize("previous", [False, True])
def test_full_disk_is_one_line_and_nothing_partial(tmp_path, monkeypatch, budget, previous,
                                                   references):
    from moldgen.files import export

    out = tmp_path / "work" / "out" / "g"
    if previous:
        out.mkdir(parents=True)
        for name, data in references["A"].items():
            (out / name).write_bytes(data)
    before = _visible(out)
    total = sum(len(v) for k, v in references["B"].items())
    if budget >= total:  # the last file (the report) fails
        budget = total - 10
    monkeypatch.setattr(export.os, "fdopen", _FullDisk(budget))
    o = F.run_cli("ENOSPC build", [*BUILD, "--theta", "1.0", "--out", "out/g"], tmp_path,
                  outs=("work/out",))
    F.assert_clean(o)
    assert o.exit_code != 0, o.output
    assert F.lines_of(o.output) == [o.error_line], o.output
    assert "No space left on device" in o.error_line and "out/g/" in o.error_line
    assert _hidden(out) == []
    if previous:
        assert _visible(out) == before
    else:
        assert not out.exists() and not out.parent.exists()


# --- two builds at once ------------------------------------------------------------------------
def concurrent_once(refs: dict, d: Path) -> dict:
    procs = [_cli([*BUILD, "--theta", "1.0", "--out", str(d), "--force"]) for _ in range(2)]
    res = [p.communicate(timeout=300) for p in procs]
    rcs = [p.returncode for p in procs]
    ok = _same_build(_visible(d), refs["B"]) and not _hidden(d) and not F.partial_files(d)
    bad = ([] if rcs == [0, 0] else ["build failed"]) + ([] if ok else ["inconsistent"])
    F.tally("concurrent builds", "ok" if not bad else "error", bad)
    return {"rcs": rcs, "consistent": ok, "violations": bad,
            "stderr": [e.decode()[-300:] for _, e in res]}


def test_two_builds_of_one_design_into_one_folder(references, tmp_path):
    rec = concurrent_once(references, tmp_path / "g")
    assert not rec["violations"], rec


@pytest.mark.slow
def test_two_builds_at_once_ten_times(references, tmp_path):
    for i in range(10):
        rec = concurrent_once(references, tmp_path / f"g{i}")
        assert not rec["violations"], rec


# --- a stopped server ----------------------------------------------------------------------------
def test_stopped_server_leaves_no_process_and_no_temp_folder(tmp_path):
    """``moldgen serve`` stopped (SIGTERM, as running_server does) while a simulation runs:
    no worker left, and nothing left in its TMPDIR -- uvicorn re-raises SIGTERM after its
    shutdown, so multiprocessing's atexit never removed its ``pymp-*`` folder (issue 27)."""
    import urllib.request

    psutil = pytest.importorskip("psutil")
    pytest.importorskip("uvicorn", reason="the test extra has it: pip install -e '.[test]'")
    from serve_server import running_server

    tmp = tmp_path / "server-tmp"
    with running_server(tmp) as (base, proc):
        req = urllib.request.Request(base + "/api/simulate", method="POST",
                                     data=json.dumps({"template": "swimmer"}).encode(),
                                     headers={"content-type": "application/json"})
        with urllib.request.urlopen(req, timeout=60) as r:
            assert r.status == 202
        time.sleep(0.5)
        kids = psutil.Process(proc.pid).children(recursive=True)
        assert kids and any(p.name.startswith("pymp-") for p in tmp.iterdir())
    gone, alive = psutil.wait_procs(kids, timeout=10)
    assert not alive, [p.cmdline() for p in alive]
    assert list(tmp.iterdir()) == []
