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
#: The longest one served request may compute, s (``moldgen serve``'s time bound; the CLI
#: has none): the as-built section FE of ``POST /api/predict`` and ``GET /api/picture/...``
#: (a normal design takes well under a second; extreme ones -- a 1000 mm disc, 0.1 mm
#: layers -- took minutes) and a whole ``POST /api/build`` (CSG, verdict, files). Each runs
#: in a worker process that is killed when its time is up; the request is then answered 422
#: with one line saying so (the CLI command that runs it without a limit).
FE_DEADLINE_S = 10.0
BUILD_DEADLINE_S = 60.0
#: Served FE computations at once (their worker processes); a request that cannot get a slot
#: within its deadline is answered 429.
FE_CONCURRENCY = 2
#: The longest a background run (``POST /api/simulate``) may take, s: a fine sweep takes a
#: minute; past this the run is stopped and reports the limit as its error.
SIMULATE_DEADLINE_S = 600.0
#: What the served-request workers' forkserver imports once (each worker is forked ready):
#: with the modules the FE and the CSG import only when they run (scikit-fem, scipy.sparse,
#: qdldl, manifold3d: ~0.6 s of imports in every worker when they were left out --
#: benchmarks/serve_headline.py).
PRELOAD = ["moldgen.simulate.run", "moldgen.serve.jobs", "moldgen.prediction",
           "moldgen.fabrication.preview", "moldgen.build",
           "moldgen.simulate.fe", "moldgen.simulate.verdict", "moldgen.simulate.cache",
           "moldgen.simulate.stability", "moldgen.simulate.bifurcation",
           "moldgen.simulate.linsolve", "qdldl", "moldgen.geometry.layout", "moldgen.model.api",
           "moldgen.geometry.moulds", "moldgen.files.export", "manifold3d"]


class Busy(MoldgenError):
    """Too many runs at once."""


class TooSlow(MoldgenError):
    """A served computation that did not finish within its time bound (answered 422)."""


class _Remote(MoldgenError):
    """A MoldgenError raised in a worker, with its one line and parameter."""

    def __init__(self, message: str, param: str | None = None):
        super().__init__(message)
        self.param = param


# --- the as-built verdict -------------------------------------------------------------------
def as_built(spec, progress: Callable[[float], None] | None = None) -> dict:
    """The as-built verdict of ``spec`` (:func:`moldgen.simulate.verdict.as_built`, the same
    block as a build's report) as a JSON-ready dict."""
    from moldgen.simulate.verdict import as_built as verdict

    return verdict(spec, progress=progress).to_dict()


# --- what served requests compute (in a Bounded worker) -------------------------------------
def predict_json(spec) -> dict:
    """What ``moldgen predict --json`` prints: the moulds as built (the section FE) and the
    plate block (moldgen.prediction)."""
    from moldgen.prediction import predict

    return predict(spec).to_json()


def headline_json(spec) -> dict:
    """serve's headline while the whole prediction runs: the as-built 4 mL point alone
    (:func:`moldgen.simulate.verdict.reference_dome`: ``predict --json``'s ``phi_deg``,
    ``dome_height_mm``, ``cavity_volume_ml``, ``condition`` and ``fold``, the same numbers --
    none where the dome is left before 4 mL, as there), saying what is still to come."""
    from moldgen.simulate.verdict import _point, reference_dome

    step, fold = reference_dome(spec)
    p = _point("4 mL", step)
    dome = fold is None
    return {"phi_deg": p.phi_deg if dome else None,
            "dome_height_mm": p.dome_height_mm if dome else None,
            "cavity_volume_ml": p.cavity_volume_ml if dome else None,
            "condition": p.condition(), "fold": fold,
            "pending": "the working point, the plate model and the warnings: POST /api/predict"}


def preview_svgs(spec) -> list[bytes]:
    """The build's ``--preview`` pictures (layout, profile: the as-built FE's dome)."""
    from moldgen.fabrication.preview import preview_files

    return list(preview_files(spec).values())


def build_zip(req, tmp_dir: str | None) -> bytes:
    """``build_design(spec, options, out=fresh dir)``: the files ``moldgen build`` writes,
    zipped (``<name>/...``), the directory removed. (A worker process of its own: the
    process umask that moldgen.files.export sets and restores is this build's alone.)"""
    import io
    import tempfile
    import zipfile
    from pathlib import Path

    from moldgen.build import build_design

    with tempfile.TemporaryDirectory(prefix="moldgen-serve-", dir=tmp_dir) as tmp:
        out = Path(tmp) / req.spec.name
        build_design(req.spec, req.options(), out=out)
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(p for p in out.rglob("*") if p.is_file()):
                info = zipfile.ZipInfo(f"{req.spec.name}/{path.relative_to(out).as_posix()}",
                                       date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                zf.writestr(info, path.read_bytes())
    return buf.getvalue()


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
        _CTX.set_forkserver_preload(PRELOAD)
    return _CTX


def _stop(proc, grace_s: float = 2.0) -> None:
    """Join ``proc``; terminate it, then kill it, if it does not exit within ``grace_s``."""
    proc.join(timeout=grace_s)
    if proc.is_alive():
        proc.terminate()
        proc.join(timeout=grace_s)
    if proc.is_alive():
        proc.kill()
        proc.join()


# --- one request's computation, bounded in time -------------------------------------------
def _call(target: str, args: tuple, conn) -> None:
    """In the worker: ``target(*args)`` (``module:function``), sent back as ("done", value),
    ("refused", message, param) for a MoldgenError or ("error", text) for anything else."""
    import importlib

    try:
        mod, _, attr = target.partition(":")
        value = getattr(importlib.import_module(mod), attr)(*args)
        conn.send(("done", value))
    except MoldgenError as exc:
        conn.send(("refused", str(exc), getattr(exc, "param", None)))
    except Exception as exc:  # noqa: BLE001 - a bug: a 500 in the server, as in-process
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


class Bounded:
    """Computations of served requests, each in a worker process with a deadline.

    :meth:`run` waits for a slot (of ``slots``) up to the deadline (else :class:`Busy`, 429),
    forks a worker, and waits for its answer until the deadline, counted from the worker's
    start; then the worker is killed and :class:`TooSlow` raised (422). The worker is
    joined on every path (answer, refusal, deadline, an exception here), so no process or
    thread outlives the request.
    """

    def __init__(self, slots: int = FE_CONCURRENCY):
        self.slots = threading.BoundedSemaphore(slots)

    def run(self, what: str, target: str, args: tuple, deadline_s: float,
            slots: threading.Semaphore | None = None, cli: str = "moldgen predict"):
        slots = slots or self.slots
        if not slots.acquire(timeout=deadline_s):
            raise Busy(f"{what}: the server's computations are all busy (for {deadline_s:g} s); "
                       "try again")
        # the deadline bounds the computation, from its start: a request that waited for a
        # slot is not answered "too slow" for the others' time (that is 429's "busy")
        end = time.monotonic() + deadline_s
        try:
            parent, child = _context().Pipe(duplex=False)
            proc = _context().Process(target=_call, args=(target, args, child), daemon=True)
            try:
                proc.start()
                child.close()
                if not parent.poll(max(0.0, end - time.monotonic())):
                    proc.kill()
                    raise TooSlow(f"{what} did not finish within {deadline_s:g} s (moldgen "
                                  f"serve's limit); `{cli}` computes it without one")
                try:
                    answer = parent.recv()
                except (EOFError, OSError):
                    proc.join(timeout=5)
                    raise RuntimeError(f"{what}: the worker stopped (exit code "
                                       f"{proc.exitcode})") from None
            finally:
                parent.close()
                if proc.pid is not None:
                    _stop(proc)
        finally:
            slots.release()
        if answer[0] == "done":
            return answer[1]
        if answer[0] == "refused":
            raise _Remote(answer[1], answer[2])
        raise RuntimeError(f"{what}: {answer[1]}")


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
        if kind != "as_built":      # the section FE's size bound, refused here as simulate would
            from moldgen import constants as C
            from moldgen.simulate.section import check_elements, section_from_spec

            check_elements(section_from_spec(spec),
                           C.SIM_DEFAULT_H_MM if mesh_size is None else mesh_size)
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
            end = job.started + SIMULATE_DEADLINE_S
            while True:
                try:
                    if not conn.poll(max(0.0, end - time.monotonic())):
                        with self._lock:
                            if job.state == "running":
                                job.state = "error"
                                job.error = (f"simulate: stopped after {SIMULATE_DEADLINE_S:g} s "
                                             "(moldgen serve's limit); `moldgen simulate` "
                                             "runs it without one")
                                job.finished = time.monotonic()
                        job.process.kill()
                        break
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
