"""The pressure leg's stability checks (moldgen.simulate.checks): overlapped with the
continuation in a worker thread, they end the run exactly where the serial checks end it --
the same steps, stop, limit point and stability scan -- on a run that bifurcates in the
pressure leg, one already unstable at 4 mL and one that reaches its working pressure; a plain
pressure run's scan on two threads as on one; and the rollback itself on a stand-in path."""

from __future__ import annotations

import dataclasses
import threading

import numpy as np
import pytest

from moldgen.simulate import checks
from moldgen.simulate.problem import _Path
from moldgen.simulate.run import simulate
from moldgen.spec.designspec import load_template

RUNS = {
    # (spec, working pressure): measured stops on the 2 mm mesh
    "bifurcates under pressure": (load_template("gripper"), 30.0),       # n = 2 at ~18.5 kPa
    "unstable at 4 mL": (load_template("swimmer", R=20.0, sheet_petals=0), 30.0),   # n = 3, 4
    "reaches the working pressure": (load_template("gripper"), 8.0),
}


def _run(spec, working, overlap: bool, monkeypatch):
    monkeypatch.setattr(checks, "SIM_OVERLAP_CHECKS", overlap)
    monkeypatch.setattr(checks, "_cores", lambda: 2)
    return simulate(spec, volumes=[4.0], then_pressures=[working], h=2.0,
                    stop_at_bifurcation=True)


def test_plain_runs_scan_on_two_threads_as_on_one(monkeypatch):
    """simulate --pressure (no checks along it): the scan's own tests, the harmonics of a
    state on two threads, give the serial scan (R = 20 whole sheet: n = 4 first, ~5 kPa)."""
    spec = load_template("swimmer", R=20.0, sheet_petals=0, theta=-4.5)
    out = []
    for overlap in (False, True):
        monkeypatch.setattr(checks, "SIM_OVERLAP_CHECKS", overlap)
        monkeypatch.setattr(checks, "_cores", lambda: 2)
        out.append(simulate(spec, pressures=[8.0], h=2.0))
    assert out[1].stability == out[0].stability
    assert out[0].stability["first"]["n"] == 4


def test_tests_at_once_need_distinct_harmonics():
    with pytest.raises(ValueError, match="distinct harmonics"):
        checks._Jobs(None, [(None, 2), (None, 2)])


@pytest.mark.parametrize("case", sorted(RUNS))
def test_overlapped_checks_end_the_run_as_the_serial_ones(case, monkeypatch):
    spec, working = RUNS[case]
    a = _run(spec, working, False, monkeypatch)
    b = _run(spec, working, True, monkeypatch)
    assert b.stopped == a.stopped
    assert repr(b.steps) == repr(a.steps)
    assert b.limit_point == a.limit_point
    assert b.stability == a.stability
    if case == "reaches the working pressure":
        assert a.stopped is None and a.steps[-1].pressure_kpa == pytest.approx(working)
    else:
        assert a.stopped.startswith("bifurcation")
        assert ("does not go on under pressure" in a.stopped) == (case == "unstable at 4 mL")


class _StandIn:
    """A Harmonic stand-in: state k is unstable against n = 2 from ``first_bad`` on; the
    tests of state ``hold`` wait for ``gate`` (so the worker's result can be held back)."""

    def __init__(self, first_bad: int, hold: int | None = None):
        self.first_bad, self.hold = first_bad, hold
        self.gate = threading.Event()

    def test(self, x, pressure, n):
        if x[0] == self.hold:
            assert self.gate.wait(10)
        return (1, -1.0) if (n == 2 and x[0] >= self.first_bad) else (0, 1.0)

    def harmonic_bytes(self) -> int:
        return 1000


def _accept(path: _Path, k: int):
    from moldgen.simulate.bifurcation import PathState

    path.x = np.array([float(k)])
    path.P = path.lam = float(k)
    path.hist.append((float(k), 0.0))
    path.states.append(PathState(path.x, float(k), float(k), "pressure", float(k), 0.0, 0.0, 0.0))


@pytest.mark.parametrize("overlap", [False, True])
def test_rollback_to_the_first_unstable_tested_state(overlap):
    H = _StandIn(first_bad=4, hold=4 if overlap else None)
    known: dict = {}
    c = checks.StabilityChecks(H, known, overlap=overlap)
    path = _Path(x=np.zeros(1), vch0=1.0)
    _accept(path, 0)
    stops = []
    try:
        # the state at the last volume first (stable here), as the verdict's run does
        assert c.submit(path, 0, None, lambda bad: "at 4 mL") == (None, None)
        for k in range(1, 9):
            _accept(path, k)
            if overlap and k == 5:
                # state 4 is still being tested: polling neither waits nor stops the run
                assert c.poll(path) == (None, None)
                H.gate.set()
            reason, step = c(path, f"step {k}")
            if reason:
                stops.append((reason, step, len(path.states) - 1, path.P))
                break
    finally:
        H.gate.set()
        c.close()
    # checks at states 2 and 4 (every 2nd); 4 is unstable: the path is back at state 4,
    # whichever state the continuation had reached when the test came back
    assert len(stops) == 1
    reason, step, k, P = stops[0]
    assert (step, k, P) == ("step 4", 4, 4.0)
    assert "n = 2" in reason and "P = 4 kPa" in reason
    assert [s.pressure_kpa for s in path.states] == [0, 1, 2, 3, 4]
    assert path.hist[-1] == (4.0, 0.0)
    assert set(known) == {(k, n) for k in (0, 2, 4) for n in (1, 2, 3, 4)}


def test_serial_when_one_core(monkeypatch):
    monkeypatch.setattr(checks, "_cores", lambda: 1)
    c = checks.StabilityChecks(_StandIn(0), {})
    assert not c.tests.threaded
    c.close()


def test_snapshot_is_not_changed_by_later_accepts():
    path = _Path(x=np.zeros(1), vch0=1.0)
    _accept(path, 0)
    path.limit = {"minimum": {"pressure_kpa": 1.0}}
    snap = checks._snapshot(path)
    _accept(path, 1)
    path.limit["minimum"]["pressure_kpa"] = 0.5
    path.peak["P"] = 9.0
    assert len(snap.states) == 1 and len(snap.hist) == 1
    assert snap.limit == {"minimum": {"pressure_kpa": 1.0}} and snap.peak["P"] == 0.0
    assert dataclasses.is_dataclass(snap) and snap is not path


class _Meeting(_StandIn):
    """Each test waits for one on the other thread (a barrier of two): it passes only if the
    batch really runs on two threads."""

    def __init__(self, nbytes: int):
        super().__init__(first_bad=99)
        self.nbytes = nbytes
        self.barrier = threading.Barrier(2, timeout=10)
        self.threads: list[str] = []

    def test(self, x, pressure, n):
        self.threads.append(threading.current_thread().name)
        if self.nbytes < 10**6:
            self.barrier.wait()
        return super().test(x, pressure, n)

    def harmonic_bytes(self) -> int:
        return self.nbytes


def test_a_batch_runs_on_two_threads_unless_the_section_is_long():
    from moldgen.simulate.bifurcation import PathState

    st = PathState(np.zeros(1), 1.0, 1.0, "pressure", 1.0, 0.0, 0.0, 0.0)
    jobs = [(st, n) for n in (1, 2, 3, 4)]
    small = _Meeting(1000)
    t = checks.HarmonicTests(small, overlap=True)
    try:
        assert t.run(jobs) == [(0, 1.0)] * 4
    finally:
        t.close()
    assert len(set(small.threads)) == 2
    # a long section (one harmonic's arrays past half the cache budget): one at a time
    from moldgen.simulate.stability import B_CACHE_MB

    long = _Meeting(int(B_CACHE_MB * 1e6))
    t = checks.HarmonicTests(long, overlap=True)
    assert not t.threaded                # no worker at all: serial, as without threads
    try:
        assert t.run(jobs) == [(0, 1.0)] * 4
    finally:
        t.close()
    assert set(long.threads) == {threading.current_thread().name}
