"""The on-disk store of a catalogue: design directories, locks, atomic commits, the up-to-date test.

Layout of a catalogue root (default ``out/catalogue``)::

    <root>/<design-id>/        one complete design: the build's files, previews and report
                               (with the sha256 of every file), and ``design.json`` (its row)
    <root>/.tmp/               designs being built (each with a ``.lock`` held by its builder)
    <root>/.catalogue.lock     held by the running catalogue (one run per root at a time)
    <root>/index.{csv,json,html}

A design is built into ``<root>/.tmp/<id>-<nonce>/`` (:func:`workspace`) and renamed into
``<root>/<id>/`` only when complete (:func:`commit`; ``design.json`` is its last file), so a
directory ``<root>/<id>/`` is always whole. After ``kill -9`` the next run removes the abandoned
temp dirs (:func:`clean_stale`: their lock is free) and rebuilds what is missing.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import uuid
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

import moldgen
from moldgen.errors import MoldgenError

#: The file a complete design directory ends with; written last, read first on a re-run.
DESIGN_FILE = "design.json"
#: The section simulation of a design built with ``--simulate`` (with simulate.csv, .svg).
SIMULATE_FILE = "simulate.json"
TMP_DIR = ".tmp"
LOCK_FILE = ".catalogue.lock"
INDEX_FILES = ("index.json", "index.csv", "index.html")

STATUS_BUILT, STATUS_SKIPPED, STATUS_FAILED = "built", "skipped", "failed"


class CatalogueError(MoldgenError):
    """A catalogue that cannot run at all (bad grid, root busy, no scheduler)."""


def write_files(directory: str | os.PathLike,
                files: Mapping[str, str | bytes | Iterable[str]]) -> None:
    """Write text/bytes files into ``directory`` atomically, together (moldgen.files.export.Staging:
    temp files, fsync, rename). A file may be given as an iterable of text pieces, written
    as they come (the catalogue's index, row by row)."""
    from moldgen.files import export

    with export.Staging(directory) as st:
        for name, data in files.items():
            if isinstance(data, str):
                data = data.encode("utf-8")
            elif not isinstance(data, (bytes, bytearray)):
                data = (piece.encode("utf-8") for piece in data)
            st.add(name, data)
        st.commit()


def dumps(obj: Any) -> str:
    return json.dumps(obj, indent=2, sort_keys=False, default=_json_default) + "\n"


def dumps_line(obj: Any) -> bytes:
    """``obj`` as one line of compact JSON (newline-terminated bytes): the catalogue's row
    spool (:class:`moldgen.catalogue.result.RowStore`); read back, it dumps as :func:`dumps` of
    ``obj`` does."""
    return (json.dumps(obj, separators=(",", ":"), default=_json_default) + "\n").encode()


def _json_default(o: Any) -> Any:
    if hasattr(o, "tolist"):
        return o.tolist()
    if isinstance(o, Path):
        return o.as_posix()
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")


def flock(path: Path, blocking: bool = False):
    """An exclusive advisory lock on ``path`` (created); the open file, or None when busy."""
    import fcntl

    fh = open(path, "a+")
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
    except BlockingIOError:
        fh.close()
        return None
    return fh


@contextlib.contextmanager
def root_lock(root: Path) -> Iterator[None]:
    """Hold the root's lock (created with the root) for one catalogue run, else CatalogueError."""
    root.mkdir(parents=True, exist_ok=True)
    lock = flock(root / LOCK_FILE)
    if lock is None:
        raise CatalogueError(f"another catalogue is running in {root} (lock {root / LOCK_FILE})")
    try:
        yield
    finally:
        lock.close()


def rmtree(path: Path) -> None:
    shutil.rmtree(path, ignore_errors=True)
    if path.exists() or path.is_symlink():
        try:
            path.unlink()
        except OSError:
            pass


def clean_stale(root: str | os.PathLike) -> list[str]:
    """Remove temp dirs of builds whose builder is gone (its lock is free), and index files
    half-staged by a killed run; return their names. Call with the root's lock held.

    Safe while other builders run (Dask workers of a killed client): a live builder holds the
    lock of its temp dir.
    """
    removed = []
    # index files staged by a run killed while writing them (moldgen.files.export.Staging names)
    for p in Path(root).glob(".index.*.tmp"):
        p.unlink(missing_ok=True)
        removed.append(p.name)
    tmp_root = Path(root) / TMP_DIR
    if not tmp_root.is_dir():
        return removed
    entries = sorted(tmp_root.iterdir())
    stems = {e.name.split(".", 1)[0] for e in entries}
    for stem in sorted(stems):
        lock_path = tmp_root / f"{stem}.lock"
        held = None
        if lock_path.exists():
            held = flock(lock_path)
            if held is None:
                continue  # a live builder
        try:
            for e in entries:
                if e.name.split(".", 1)[0] == stem and e != lock_path:
                    rmtree(e)
                    removed.append(e.name)
            if lock_path.exists():
                lock_path.unlink()
        finally:
            if held is not None:
                held.close()
    return removed


def check_design(root: str | os.PathLike, did: str, parts: Sequence[str] | str | None = None,
                 formats: Sequence[str] | str | None = None, preview: bool = True,
                 simulate: Mapping[str, Any] | None = None,
                 verify: bool = False) -> dict[str, Any] | None:
    """The stored row of a complete, unchanged design, or None if it must be (re)built.

    Complete and unchanged: ``design.json`` names this id and tool version and says it was
    built with (at least) the requested parts, formats and previews (with ``verify``, with
    its as-built verdict; with ``simulate``, simulated with these options); the build's
    report is of
    this design (its spec digest is the id) and every file of the build's manifest (the
    report's ``files``, the same test ``moldgen build`` makes) has its recorded sha256.
    """
    from moldgen.result import manifest_intact, read_report
    from moldgen.files.parts import PART_KEYS, normalize_formats

    d = Path(root) / did
    try:
        row = json.loads((d / DESIGN_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(row, dict) or row.get("id") != did or row.get("status") == STATUS_FAILED:
        return None
    if row.get("tool_version") != moldgen.__version__:
        return None
    req = requested_parts(parts)
    if req is None:
        if row.get("parts_requested") is not None:
            return None
    elif not {PART_KEYS[p] for p in req} <= set(row.get("parts") or ()):
        return None
    if not set(normalize_formats(formats)) <= set(row.get("formats") or ()):
        return None
    if preview and not row.get("preview"):
        return None
    if verify and not row.get("as_built_convex_face"):
        return None
    if simulate and (row.get("simulate") != dict(simulate)
                     or not (d / SIMULATE_FILE).is_file()):
        return None
    report = read_report(d)
    if report is None or report.get("spec_digest") != did:
        return None
    return row if manifest_intact(d, report) else None


class _AnyDesign:
    """A design with every optional part, to check part names before there is a spec."""

    assistor_count = 1
    n_fins = 1


def requested_parts(parts: Sequence[str] | str | None) -> list[str] | None:
    """The requested parts as canonical short names (``moldgen.files.parts``' convention), or None
    for each design's defaults; SpecError for a name that is not a part."""
    if parts is None:
        return None
    from moldgen.files.parts import normalize_parts

    return normalize_parts(parts, _AnyDesign())


# --- one design's build: a locked temp dir, renamed into place when complete --------------------

@contextlib.contextmanager
def workspace(root: str | os.PathLike, did: str) -> Iterator[tuple[Path, Path]]:
    """``(work, old)``: an empty temp dir for design ``did`` under ``<root>/.tmp``, locked for
    as long as the block runs, and the name an out-of-date ``<root>/<did>`` is moved aside to.
    Both are removed on the way out (after :func:`commit` the work dir is gone already)."""
    tmp_root = Path(root) / TMP_DIR
    tmp_root.mkdir(parents=True, exist_ok=True)
    stem = f"{did}-{uuid.uuid4().hex[:8]}"
    lock_path = tmp_root / f"{stem}.lock"
    lock = flock(lock_path, blocking=True)
    work, old = tmp_root / stem, tmp_root / f"{stem}.old"
    try:
        work.mkdir()
        yield work, old
    finally:
        rmtree(work)
        rmtree(old)
        try:
            lock_path.unlink()
        except OSError:
            pass
        lock.close()


def commit(work: Path, dest: Path, old: Path) -> None:
    """Rename the complete ``work`` dir to ``dest``; an existing ``dest`` (out of date) is moved
    aside into the temp area first, so ``dest`` is at every instant absent or whole."""
    if dest.exists():
        try:
            os.rename(dest, old)
        except FileNotFoundError:  # another builder of this design moved it first
            pass
    try:
        os.rename(work, dest)
    except OSError:
        # Two builders of one design (a Dask worker of a killed client and a re-run): the
        # other committed in between; its directory is as complete as ours, keep it.
        if not (dest / DESIGN_FILE).is_file():
            raise
