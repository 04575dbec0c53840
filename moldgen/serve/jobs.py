"""Section-FE runs in the background: one worker process per run, its progress, its cancellation.

A run takes seconds (the as-built verdict) to a minute (a fine pressure sweep), so the page
starts it (``POST /api/simulate``), follows it (server-sent events or polling) and may cancel
it. Each run is a separate process (``forkserver``: forked from a server that has imported the
FE once), so cancelling is ``terminate()`` -- nothing in the server's own process has to stop
a numerical loop half-way -- and a run cannot disturb another's state. The number running at
once is bounded (``MAX_RUNNING``); finished runs are kept (``KEEP``, oldest dropped) and an
identical request is answered from a finished one.

:func:`as_built` is the page's as-built verdict: the library's, as a build reports it.
"""

from __future__ import annotations

import multiprocessing
import threading
import time
import uuid
from dataclasses import dataclass, field
from typing import Any, Callable

from moldgen.errors import MoldgenError, SpecError

#: Runs at once (the machine this targets has 2 cores) and finished runs remembered.
MAX_RUNNING = 2
KEEP = 32
#: What POST /api/simulate runs: the as-built verdict, or a sweep as ``moldgen simulate`` does.
KINDS = ("as_built", "pressure", "volume")
#: Element sizes a request may ask for, mm: finer meshes cost minutes (CLI default: 1.0 mm).
MESH_SIZE_RANGE_MM = (0.5, 5.0)
class Busy(MoldgenError):
    """Too many runs at once."""


# --- the as-built verdict -------------------------------------------------------------------
def as_built(spec, progress: Callable[[float], None] | None = None) -> dict:
    """The as-built verdict of ``spec`` (:func:`moldgen.simulate.verdict.as_built`, the same
    block as a build's report) as a JSON-ready dict."""
    from moldgen.simulate.verdict import as_built as verdict

    return verdict(spec, progress=progress).to_dict()


# --- the worker process -----------------------------------------------------------------------
def _run(kind: str, spec, loads, mesh_size, conn) -> None:
    """In the worker: run, sending ("progress", f), then ("done", result) or ("error", msg)."""
    last = [-1.0]

    def progress(frac: float) -> None:
        if frac - last[0] >= 0.005 or frac >= 1.0:
            last[0] = frac
            conn.send(("progress", float(frac)))
    try:
        if kind == "as_built":
            result = as_built(spec, progress)
        else:
            from moldgen import constants as C
            from moldgen.simulate import output
            from moldgen.simulate.run import simulate

            sim = simulate(spec, pressures=loads if kind == "pressure" else None,
                           volumes=loads if kind == "volume" else None,
                           h=C.SIM_DEFAULT_H_MM if mesh_size is None else mesh_size,
                           progress=progress)
            result = sim.to_dict()
            result["warnings"] = output.warnings(sim)
        conn.send(("done", result))
    except MoldgenError as exc:
        conn.send(("error", str(exc)))
    except Exception as exc:  # reported to the page, not a traceback in a terminal
        conn.send(("error", f"internal error: {type(exc).__name__}: {exc}"))
    finally:
        conn.close()


_CTX = None


def _context():
    global _CTX
    if _CTX is None:
        _CTX = multiprocessing.get_context("forkserver")
        _CTX.set_forkserver_preload(["moldgen.simulate.run", "moldgen.serve.jobs"])
    return _CTX


# --- jobs -------------------------------------------------------------------------------------
@dataclass
class Job:
    id: str
    kind: str
    key: tuple
    state: str = "running"          # running | done | error | cancelled
    progress: float = 0.0
    result: Any = None
    error: str | None = None
    started: float = field(default_factory=time.monotonic)
    finished: float | None = None
    process: Any = None

    def status(self) -> dict:
        end = self.finished if self.finished is not None else time.monotonic()
        return {"id": self.id, "kind": self.kind, "state": self.state,
                "progress": self.progress, "elapsed_s": round(end - self.started, 3),
                "result": self.result, "error": self.error}


class Jobs:
    """The server's runs: start, look up, cancel, shut down. Thread-safe."""

    def __init__(self, max_running: int = MAX_RUNNING, keep: int = KEEP):
        self.max_running = max_running
        self.keep = keep
        self._jobs: dict[str, Job] = {}
        self._lock = threading.Lock()

    def start(self, kind: str, spec, loads=None, mesh_size: float | None = None) -> Job:
        if kind not in KINDS:
            raise SpecError("kind", kind, "one of " + ", ".join(KINDS))
        if kind != "as_built" and not loads:
            raise SpecError(f"--{kind}", loads, "loads for a sweep: a value, 'a,b,c' or "
                            "'start:stop:step'")
        if mesh_size is not None:
            lo, hi = MESH_SIZE_RANGE_MM
            if not (isinstance(mesh_size, (int, float)) and not isinstance(mesh_size, bool)
                    and lo <= mesh_size <= hi):
                raise SpecError("--mesh-size", mesh_size, f"[{lo:g}, {hi:g}] mm in moldgen serve")
        import moldgen

        key = (kind, spec.digest(moldgen.__version__), tuple(loads or ()), mesh_size)
        with self._lock:
            for job in self._jobs.values():
                if job.key == key and job.state in ("done", "running"):
                    return job  # the same request: its result, or the run under way
            running = sum(j.state == "running" for j in self._jobs.values())
            if running >= self.max_running:
                raise Busy(f"simulate: {running} runs under way (at most {self.max_running}); "
                           "cancel one or wait")
            job = Job(id=uuid.uuid4().hex, kind=kind, key=key)
            parent, child = _context().Pipe(duplex=False)
            proc = _context().Process(target=_run, args=(kind, spec, loads, mesh_size, child),
                                      daemon=True)
            proc.start()
            child.close()
            job.process = proc
            self._jobs[job.id] = job
            self._forget_old()
        threading.Thread(target=self._follow, args=(job, parent), daemon=True).start()
        return job

    def _follow(self, job: Job, conn) -> None:
        """Read the worker's messages until it is done, fails, dies or is cancelled."""
        try:
            while True:
                try:
                    kind, value = conn.recv()
                except (EOFError, OSError):
                    break
                with self._lock:
                    if job.state != "running":
                        break
                    if kind == "progress":
                        job.progress = value
                    elif kind == "done":
                        job.result, job.progress, job.state = value, 1.0, "done"
                    else:
                        job.error, job.state = value, "error"
                if kind != "progress":
                    break
        finally:
            conn.close()
            job.process.join(timeout=5)
            with self._lock:
                if job.state == "running":  # the worker died without a word
                    job.state = "error"
                    job.error = f"simulate: the worker stopped (exit code {job.process.exitcode})"
                job.finished = job.finished or time.monotonic()

    def get(self, job_id: str) -> Job | None:
        with self._lock:
            return self._jobs.get(job_id)

    def cancel(self, job_id: str) -> Job | None:
        with self._lock:
            job = self._jobs.get(job_id)
            if job is None or job.state != "running":
                return job
            job.state = "cancelled"
            job.finished = time.monotonic()
            proc = job.process
        proc.terminate()
        proc.join(timeout=5)
        if proc.is_alive():
            proc.kill()
            proc.join(timeout=5)
        return job

    def running(self) -> list[Job]:
        with self._lock:
            return [j for j in self._jobs.values() if j.state == "running"]

    def shutdown(self) -> None:
        for job in list(self._jobs.values()):
            self.cancel(job.id)
        if _CTX is not None:
            _release_forkserver()

    def _forget_old(self) -> None:
        done = [j for j in self._jobs.values() if j.state != "running"]
        for job in sorted(done, key=lambda j: j.started)[: max(0, len(self._jobs) - self.keep)]:
            del self._jobs[job.id]


def _release_forkserver() -> None:
    """Stop the forkserver the runs were forked from and remove multiprocessing's temporary
    folder (``pymp-*``, its socket). multiprocessing does both at exit, but uvicorn ends the
    server by re-raising SIGTERM after its shutdown, so atexit never runs and every stopped
    server that had run a simulation left its ``pymp-*`` folder behind (issue 27's load run).
    The next run, if any, starts a new forkserver in a new folder."""
    from multiprocessing import forkserver, util

    stop = getattr(getattr(forkserver, "_forkserver", None), "_stop", None)
    if stop is not None:
        try:
            stop()
        except OSError:
            pass
    remove = getattr(util, "_remove_temp_dir", None)  # the finalizer atexit would have run
    for fin in list(getattr(util, "_finalizer_registry", {}).values()):
        if remove is not None and getattr(fin, "_callback", None) is remove:
            try:
                fin()  # runs once: removes the folder, forgets it, unregisters itself
            except OSError:
                pass
