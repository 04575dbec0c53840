"""The as-built verdict's stability checks along its pressure leg, and the harmonic tests of a
run on two threads (moldgen.simulate.run, moldgen.simulate.bifurcation).

Every SIM_CHECK_EVERY-th state the leg accepts (and the state at the last volume, before the
leg starts) is tested against the harmonics n = 1-4; the run stops at the first unstable one.
With SIM_OVERLAP_CHECKS and two or more usable cores:

- the tests of a state run in one worker thread while the continuation goes on from it
  (numpy's kernels and QDLDL's factorisation release the GIL); the states accepted past a
  state that turns out unstable are speculative and are dropped -- the path goes back to a
  copy taken at the tested state -- so the run ends exactly where the serial checks end it,
  with the same states, steps and tests;
- when the continuation has to wait for a state's tests it takes the harmonics the worker has
  not started, and the scan after the run tests the harmonics of each state it needs on both
  threads (:class:`HarmonicTests`).

Tests run at once are of distinct harmonics of one state: each n has its own LDL^T in the
:class:`moldgen.simulate.stability.Harmonic`, whose lazily made caches are locked. The results
do not depend on the thread that made them: tests/test_simulate_checks.py compares serial and
threaded runs (steps, stop, limit point, stability), and ``benchmarks/same_outputs.py`` the
files. The continuation's thread alone touches the FE model.
"""

from __future__ import annotations

import copy
import os
import threading
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Callable

from moldgen.simulate.stability_const import HARMONICS

#: the pressure leg tests every this many accepted states and stops at the first unstable one
SIM_CHECK_EVERY = 2
#: test a state in a worker thread while the continuation goes on (on 2+ cores; False: serial)
SIM_OVERLAP_CHECKS = True


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):      # not on Linux
        return os.cpu_count() or 1


def _snapshot(path):
    """A copy of the path's state that later accepts cannot change (its lists and dicts
    copied; the arrays in it are never written in place)."""
    snap = copy.copy(path)
    for name in ("steps", "hist", "states", "snaps"):
        setattr(snap, name, list(getattr(path, name)))
    snap.peak = dict(path.peak)
    snap.limit = copy.deepcopy(path.limit)
    return snap


class _Jobs:
    """Harmonic tests [(state, n), ...] of distinct n (each n has its own LDL^T in the
    :class:`~moldgen.simulate.stability.Harmonic`), each taken by whichever thread is free."""

    def __init__(self, H, jobs: list):
        if len({n for _, n in jobs}) != len(jobs):
            raise ValueError("tests run at once need distinct harmonics")
        self.H, self.jobs = H, jobs
        self.results: list = [None] * len(jobs)
        self._next = 0
        self._lock = threading.Lock()

    def work(self) -> None:
        while True:
            with self._lock:
                i = self._next
                if i >= len(self.jobs):
                    return
                self._next += 1
            st, n = self.jobs[i]
            self.results[i] = self.H.test(st.x, st.pressure_kpa, n)


class HarmonicTests:
    """The harmonic tests of one run on one or two threads: :meth:`start` hands a batch to the
    worker, :meth:`finish` takes what the worker has not started and waits for the rest;
    :meth:`run` both at once (the scan's batches)."""

    def __init__(self, H, overlap: bool | None = None):
        from moldgen.simulate.stability import B_CACHE_MB

        self.H = H
        if overlap is None:
            overlap = SIM_OVERLAP_CHECKS and _cores() >= 2
        # threads only while two harmonics' arrays fit the cache's budget: a long section's
        # (R = 1000 mm: ~0.7 GB each) are tested one at a time, as the continuation waits,
        # sharing one LDL^T for n >= 2 (measured peak RSS of `predict --R 1000`: 2.24 GB
        # serial with the shared LDL^T, 2.57 GB with one per n, 2.78 GB with the worker,
        # 2.93 GB with two harmonics at once)
        overlap = overlap and 2 * H.harmonic_bytes() <= B_CACHE_MB * 1e6
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="moldgen-checks") if overlap \
            else None
        if overlap:
            H.concurrent = True            # one LDL^T per n

    @property
    def threaded(self) -> bool:
        return self._pool is not None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def start(self, jobs: list):
        batch = _Jobs(self.H, jobs)
        fut: Future
        if self._pool is None:
            fut = Future()
            fut.set_result(None)
        else:
            fut = self._pool.submit(batch.work)
        return batch, fut

    @staticmethod
    def finish(started) -> list:
        batch, fut = started
        batch.work()
        fut.result()
        return batch.results

    def run(self, jobs: list) -> list:
        """The results of ``jobs`` (in order), tested by both threads."""
        return self.finish(self.start(jobs)) if jobs else []


class StabilityChecks:
    """The checks of one run: ``submit`` a state, ``resolve`` the one outstanding (at most one
    is), ``poll`` without waiting; usable as the ``check`` of
    :func:`moldgen.simulate.run._advance`. ``tests``: its :class:`HarmonicTests` (the scan
    goes on using them)."""

    def __init__(self, H, known: dict, overlap: bool | None = None):
        self.known = known
        self.tests = HarmonicTests(H, overlap)
        self._pending = None
        self.last_tested = -1

    def close(self) -> None:
        self.tests.close()

    def submit(self, path, k: int, step, message: Callable[[list[int]], str]):
        """Test state k of ``path`` against every harmonic (``step``: its reported Step,
        re-appended if the run goes back to it; None: nothing to append). Serial: resolved at
        once, returns (reason, step) as :meth:`resolve`; overlapped: returns (None, None)."""
        self.last_tested = k
        snap = _snapshot(path)
        state = path.states[k]
        started = self.tests.start([(state, n) for n in HARMONICS])
        self._pending = (k, started, snap, step, message)
        if not self.tests.threaded:
            return self.resolve(path)
        return None, None

    def resolve(self, path, wait: bool = True):
        """(reason, step) if the outstanding state is unstable -- ``path`` is then back at
        it --, else (None, None) (also while it is untested and ``wait`` is False). Waiting,
        this thread takes the tests the worker has not started."""
        if self._pending is None:
            return None, None
        k, started, snap, step, message = self._pending
        if not wait and not started[1].done():
            return None, None
        self._pending = None
        results = self.tests.finish(started)
        for n, res in zip(HARMONICS, results):
            self.known[k, n] = res
        bad = [n for n, res in zip(HARMONICS, results) if res[0] > 0]
        if not bad:
            return None, None
        vars(path).update(vars(snap))
        return message(bad), step

    def poll(self, path):
        """:meth:`resolve` without waiting (before each solve the continuation tries)."""
        return self.resolve(path, wait=False)

    def __call__(self, path, step, every: int = SIM_CHECK_EVERY):
        """After each accepted state: resolve the outstanding test (waiting for it), then
        submit this state if it is ``every`` states past the last one tested."""
        reason, back = self.resolve(path)
        if reason:
            return reason, back
        k = len(path.states) - 1
        if k - self.last_tested < every:
            return None, step
        P, V = path.P, path.states[k].input_volume_ml

        def message(bad: list[int]) -> str:
            return (f"bifurcation: the axisymmetric state at P = {P:.4g} kPa (V_in = {V:.4g} mL) "
                    f"is unstable against the harmonic(s) n = {', '.join(map(str, bad))}: the "
                    "run stops there")

        reason, back = self.submit(path, k, step, message)
        return (reason, back) if reason else (None, step)
