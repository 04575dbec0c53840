"""The local process pool of a catalogue: ``jobs`` worker processes, scheduled by this one.

The pool forks its workers from a forkserver that has imported the build's modules once
(numpy, the CAD kernel, moldgen's geometry), so a worker is ready in milliseconds and a worker
that crashed is replaced as cheaply. The forkserver is a fresh interpreter that only imported
modules -- no CAD kernel threads exist yet when it forks, unlike a plain fork of this process.
Each worker runs :func:`moldgen.catalogue.worker.build_one` and holds up to
:data:`CATALOGUE_PREFETCH` tasks, so it never waits for this process between designs; when a
worker dies, the design it was building fails and the ones queued behind it go back to the
pending list. The signal handling around the children is :mod:`moldgen.catalogue.interrupts`.
"""

from __future__ import annotations

import os
import signal
import time
from collections import deque
from typing import Any, Sequence

from moldgen.catalogue.interrupts import set_parent_death_signal, sigint_deferred
from moldgen.catalogue.rows import failed_row
from moldgen.catalogue.worker import OnRow, build_one

#: How the local catalogue pool starts its workers: "forkserver" forks each from a server that
#: imported the build's modules once (a worker is ready in ms; no CAD-kernel threads exist in
#: the server, so forking it is safe, unlike a fork of a process that has run CSG); "spawn"
#: starts a fresh interpreter per worker (each imports everything again).
CATALOGUE_START_METHOD = "forkserver"
#: Tasks a catalogue worker holds at once: the one it builds and the next, so it never waits
#: for the parent between designs; more only re-queues more work when a worker dies.
CATALOGUE_PREFETCH = 2
#: How long the catalogue waits for its workers to exit after the last design, s, before it
#: kills them: a worker exits in well under a second once its pipe says stop.
CATALOGUE_JOIN_TIMEOUT_S = 5.0

#: Modules a worker needs for a build, imported once by the forkserver before it forks workers
#: (missing ones are skipped). Imports only: nothing here may start threads.
#: ``__main__`` is the calling script (children would each re-import it otherwise).
PRELOAD = ("__main__", "numpy", "manifold3d", "moldgen.build", "moldgen.files.parts",
           "moldgen.result", "moldgen.geometry.layout", "moldgen.geometry.kernel",
           "moldgen.geometry.moulds", "moldgen.geometry.assistor", "moldgen.geometry.fins",
           "moldgen.files.checks", "moldgen.files.export", "moldgen.files.stl", "moldgen.files.threemf", "moldgen.model",
           "moldgen.fabrication.plate", "moldgen.fabrication.casting", "moldgen.fabrication.preview",
           "moldgen.catalogue.worker", "moldgen.catalogue.pool")


def _worker_main(conn, client_pid: int, cpu: int | None = None) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C: the catalogue stops its workers
    if hasattr(signal, "pthread_sigmask"):  # started with it blocked (sigint_deferred)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    set_parent_death_signal(client_pid)
    if cpu is not None:
        # One core per worker: the CAD kernel's thread pool otherwise sizes itself to every
        # core in each worker, and N workers x N threads on N cores contend (measured: one
        # design at a time already uses ~1.3 of 2 cores).
        try:
            os.sched_setaffinity(0, {cpu})
        except (AttributeError, OSError):
            pass
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        conn.send(build_one(task))


def _worker_cpus(jobs: int) -> list[int]:
    """The cores to pin workers to, one each: only when there are at least two workers and no
    more workers than usable cores (else no pinning); Linux only."""
    try:
        cpus = sorted(os.sched_getaffinity(0))
    except AttributeError:
        return []
    return cpus if 2 <= jobs <= len(cpus) else []


class _Worker:
    def __init__(self, ctx, cpu: int | None = None) -> None:
        parent, child = ctx.Pipe()
        self.cpu = cpu
        self.proc = ctx.Process(target=_worker_main, args=(child, os.getpid(), cpu),
                                daemon=True, name="moldgen-catalogue-worker")
        self.proc.start()
        child.close()
        self.conn = parent
        self.inflight: deque[dict] = deque()
        self.stopping = False


class _Pending:
    """The tasks not sent yet: the ones a dead worker held (first), then the rest of
    ``tasks`` in order, each taken only when it is sent (``tasks`` is sized and may make its
    task dicts on demand; this queue holds just the re-queued ones)."""

    def __init__(self, tasks: Sequence[dict]) -> None:
        self._rest = iter(tasks)
        self._left = len(tasks)
        self._back: deque[dict] = deque()

    def __len__(self) -> int:
        return len(self._back) + self._left

    def popleft(self) -> dict:
        if self._back:
            return self._back.popleft()
        self._left -= 1
        return next(self._rest)

    def appendleft(self, task: dict) -> None:
        self._back.appendleft(task)

    def extendleft(self, tasks) -> None:
        self._back.extendleft(tasks)


class LocalPool:
    """``jobs`` worker processes, each running :func:`build_one` on the tasks it is sent.

    Its own small pool rather than ProcessPoolExecutor: when a worker dies (a segfault in the
    CAD kernel, the OOM killer) we know which design it was building, fail just that one and
    start a fresh worker; ProcessPoolExecutor would break and fail every pending design.

    Use as a context manager: :meth:`warm_up` early (the forkserver imports while the caller
    plans), :meth:`run` the tasks, and on the way out every worker -- and the forkserver and
    resource tracker processes if this pool started them -- is joined.
    """

    def __init__(self, jobs: int, method: str | None = None) -> None:
        import multiprocessing as mp

        self.jobs = jobs
        self.method = method or CATALOGUE_START_METHOD
        self.ctx = mp.get_context(self.method)
        self.workers: list[_Worker] = []
        self._started_helpers: list[Any] = []
        self._preload_before: list[str] | None = None
        self._warm = False
        self._cpus = _worker_cpus(jobs)

    def _new_worker(self, cpu: int | None = None) -> _Worker:
        """Start a worker on ``cpu``, or on the next core in turn (None: no pinning), and add
        it to :attr:`workers` (before a Ctrl-C during its start is raised here)."""
        from multiprocessing import resource_tracker

        if cpu is None and self._cpus:
            cpu = self._cpus[len(self.workers) % len(self._cpus)]
        resource_tracker.ensure_running()  # (its start unblocks SIGINT: not inside the block)
        with sigint_deferred():
            w = _Worker(self.ctx, cpu)
            self.workers.append(w)
        return w

    # -- life cycle --
    def __enter__(self) -> "LocalPool":
        return self

    def __exit__(self, exc_type: Any, *exc: Any) -> None:
        self.close(abort=exc_type is not None)

    def warm_up(self) -> None:
        """Start the forkserver (it imports :data:`PRELOAD` in the background). Notes which
        of multiprocessing's helper processes (forkserver, resource tracker) were not running
        yet: :meth:`close` stops those again."""
        from multiprocessing import forkserver, resource_tracker

        if self._warm:
            return
        self._warm = True
        tracker = resource_tracker._resource_tracker
        if getattr(tracker, "_fd", 0) is None:
            self._started_helpers.append(tracker)
        if self.method == "forkserver":
            server = forkserver._forkserver
            if getattr(server, "_forkserver_pid", 0) is None:
                self._preload_before = list(getattr(server, "_preload_modules", ()))
                self.ctx.set_forkserver_preload(list(PRELOAD))
                self._started_helpers.insert(0, server)
            resource_tracker.ensure_running()  # (its start unblocks SIGINT: not inside the block)
            with sigint_deferred():
                server.ensure_running()

    def stop(self) -> None:
        """Ask every worker to exit (they do so while the caller goes on; :meth:`close`
        joins them)."""
        for w in self.workers:
            if not w.stopping:
                w.stopping = True
                try:
                    w.conn.send(None)
                except OSError:
                    pass

    def close(self, abort: bool = False) -> None:
        """Stop and join every worker (all at once), then the helper processes. ``abort``
        (an exception, Ctrl-C): kill the workers -- and the forkserver if this pool started
        it -- rather than let them finish; the next run removes what they leave in the temp
        area. A Ctrl-C while joining kills what is left and is re-raised."""
        try:
            self._close(abort)
        except BaseException:
            self._close(abort=True, quiet=True)
            raise

    def _close(self, abort: bool, quiet: bool = False) -> None:
        self.stop()
        deadline = time.monotonic() + CATALOGUE_JOIN_TIMEOUT_S
        if abort:
            for w in self.workers:
                w.proc.kill()
        while self.workers:
            w = self.workers[0]
            w.proc.join(timeout=max(0.0, deadline - time.monotonic()))
            if w.proc.exitcode is None:
                w.proc.kill()
                w.proc.join()
            w.conn.close()
            self.workers.pop(0)
        while self._started_helpers:
            helper = self._started_helpers[0]
            pid = getattr(helper, "_forkserver_pid", None)
            try:
                if abort and pid is not None:  # it may still be importing PRELOAD
                    os.kill(pid, signal.SIGKILL)
                stop = getattr(helper, "_stop", None)
                if stop is not None:  # stops and waits for the process (CPython 3.8+)
                    stop()
            except Exception:  # noqa: BLE001 - a second pass after an interrupted first
                if not quiet:
                    raise
            self._started_helpers.pop(0)
        self._warm = False
        if self._preload_before is not None:
            self.ctx.set_forkserver_preload(self._preload_before)
            self._preload_before = None

    # -- work --
    def run(self, tasks: Sequence[dict], on_row: OnRow) -> None:
        """Build ``tasks``; ``on_row`` gets each row as it arrives (a dead worker's design as
        a failed row)."""
        from multiprocessing.connection import wait

        self.warm_up()
        pending = _Pending(tasks)
        while len(self.workers) < min(self.jobs, len(pending)):
            self._new_worker()
        for w in self.workers:
            self._feed(w, pending)
        while pending or any(w.inflight for w in self.workers):
            busy = [w for w in self.workers if w.inflight]
            if not busy:  # every worker died between two designs: start afresh
                for dead in [w for w in self.workers if w.proc.exitcode is not None]:
                    self._replace(dead, pending, on_row)
                if not any(w.inflight for w in self.workers):
                    self._feed(self._new_worker(), pending)
                continue
            ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy]))
            for w in busy:
                if w.conn in ready or w.proc.sentinel in ready:
                    if not self._collect(w, on_row):
                        self._replace(w, pending, on_row)
                    else:
                        self._feed(w, pending)
        self.stop()

    def _feed(self, w: _Worker, pending: "_Pending") -> None:
        """Top up the worker's queue; near the end only idle workers get a task (a task
        queued behind a long one while another worker idles would lengthen the run)."""
        while pending and (not w.inflight or (len(w.inflight) < CATALOGUE_PREFETCH
                                               and len(pending) > len(self.workers))):
            task = pending.popleft()
            try:
                w.conn.send(task)
            except OSError:  # died after its last result: its sentinel fires next
                pending.appendleft(task)
                return
            w.inflight.append(task)

    @staticmethod
    def _collect(w: _Worker, on_row: OnRow) -> bool:
        """Hand on every row the worker has sent; False if it has died."""
        try:
            while w.inflight and w.conn.poll():
                row = w.conn.recv()
                w.inflight.popleft()
                on_row(row)
        except (EOFError, OSError):
            return False
        return w.proc.exitcode is None

    def _replace(self, w: _Worker, pending: "_Pending", on_row: OnRow) -> None:
        """A dead worker: fail the design it was building, re-queue the rest, start another."""
        w.proc.join(timeout=CATALOGUE_JOIN_TIMEOUT_S)
        w.conn.close()
        self.workers.remove(w)
        if w.inflight:
            on_row(failed_row(w.inflight.popleft(), f"worker process died (exit code "
                                                    f"{w.proc.exitcode}) while building this design"))
            pending.extendleft(reversed(w.inflight))
        if pending:
            self._feed(self._new_worker(w.cpu), pending)
