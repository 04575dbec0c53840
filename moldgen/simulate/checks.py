"""The as-built verdict's stability checks along its pressure leg (moldgen.simulate.run).

Every SIM_CHECK_EVERY-th state the leg accepts (and the state at the last volume, before the
leg starts) is tested against the harmonics (:func:`moldgen.simulate.bifurcation.
unstable_harmonics`); the run stops at the first unstable one. With SIM_OVERLAP_CHECKS and two
or more cores the tests of a state run in one worker thread while the continuation goes on
from it (numpy's kernels and QDLDL's factorisation release the GIL): the states accepted past a
state that turns out unstable are speculative and are dropped -- the path goes back to a copy
taken at the tested state -- so the run ends exactly where the serial checks end it, with the
same states, steps and tests (tests/test_simulate_checks.py compares the two). The worker only
touches the :class:`moldgen.simulate.stability.Harmonic` (its own factorisations and caches);
the continuation only the model.
"""

from __future__ import annotations

import copy
import os
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Callable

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


class StabilityChecks:
    """The checks of one run: ``submit`` a state, ``resolve`` the one outstanding (at most one
    is), ``poll`` without waiting; usable as the ``check`` of
    :func:`moldgen.simulate.run._advance`."""

    def __init__(self, H, known: dict, overlap: bool | None = None):
        from moldgen.simulate.bifurcation import unstable_harmonics

        self._unstable = unstable_harmonics
        self.H, self.known = H, known
        if overlap is None:
            overlap = SIM_OVERLAP_CHECKS and _cores() >= 2
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="moldgen-checks") if overlap \
            else None
        self._pending = None
        self.last_tested = -1

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def _tests(self, k: int, state) -> list[int]:
        return self._unstable(self.H, state, cache=self.known, k=k)

    def submit(self, path, k: int, step, message: Callable[[list[int]], str]):
        """Test state k of ``path`` (``step``: its reported Step, re-appended if the run goes
        back to it; None: nothing to append). Serial: resolved at once, returns (reason,
        step) as :meth:`resolve`; overlapped: returns (None, None)."""
        self.last_tested = k
        snap = _snapshot(path)
        if self._pool is None:
            fut: Future = Future()
            fut.set_result(self._tests(k, path.states[k]))
            self._pending = (fut, snap, step, message)
            return self.resolve(path)
        self._pending = (self._pool.submit(self._tests, k, path.states[k]), snap, step,
                         message)
        return None, None

    def resolve(self, path, wait: bool = True):
        """(reason, step) if the outstanding state is unstable -- ``path`` is then back at
        it --, else (None, None) (also while it is untested and ``wait`` is False)."""
        if self._pending is None:
            return None, None
        fut, snap, step, message = self._pending
        if not wait and not fut.done():
            return None, None
        self._pending = None
        bad = fut.result()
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
