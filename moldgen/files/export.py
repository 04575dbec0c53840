"""The one module that writes files: binary STL, 3MF, SVG and the JSON report, atomically.

The bytes come from :mod:`moldgen.files.stl` (binary STL, numpy) and :mod:`moldgen.files.threemf` (core-spec
3MF, standard library); neither needs trimesh, so a build never imports it.

A build stages every file as a temporary file in the output directory, and only when all of
them are written does :meth:`Staging.commit` move them into place with ``os.replace`` (atomic
per file on POSIX and Windows), the report last -- so a reader never sees a half-written file,
and a report always describes files that are complete. Any error while staging removes every
temporary file and, if this build created the output directory, the directory too: a failed
build leaves nothing behind. A staging file is named ``.<name>.<pid>.<random>.tmp``: a build
killed outright (kill -9) cannot remove its own, so the next staging in that directory removes
those whose process is gone (never those of a build still running there). An OSError while
writing (a full disk) is :class:`WriteError`: one line naming the file.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import re
import tempfile
import threading
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from moldgen.errors import MoldgenError

def stl_bytes(vertices: np.ndarray, faces: np.ndarray) -> bytes:
    """Binary STL (little-endian float32) of an indexed mesh; normals from the winding."""
    from moldgen.files import stl

    return stl.to_bytes(vertices, faces)


def threemf_bytes(objects: Iterable[tuple[str, np.ndarray, np.ndarray, tuple[float, float]]],
                  title: str = "", metadata=None) -> bytes:
    """One 3MF (unit: millimetre) with a named object per (name, vertices, faces, xy offset),
    each placed by one build item (core specification only: :mod:`moldgen.files.threemf`)."""
    from moldgen.files import threemf

    return threemf.to_bytes(objects, title=title, metadata=metadata)


def read_3mf_names(data: bytes) -> dict[str, int]:
    """Object names -> triangle counts of a 3MF (to verify what was written)."""
    from moldgen.files import threemf

    return threemf.object_triangles(data)


def json_bytes(data: Any) -> bytes:
    return (json.dumps(data, indent=2, sort_keys=False, allow_nan=False) + "\n").encode()


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def files_intact(root: str | os.PathLike, manifest: Any) -> bool:
    """Whether every file of ``manifest`` (relative path -> sha256) exists under ``root`` with
    that digest; an empty or malformed manifest is not intact."""
    if not isinstance(manifest, dict) or not manifest:
        return False
    try:
        return all((Path(root) / rel).is_file() and sha256_file(Path(root) / rel) == digest
                   for rel, digest in manifest.items())
    except OSError:
        return False


def sha256_file(path: str | os.PathLike) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def read_json(path: str | os.PathLike) -> Any:
    with open(path, "rb") as fh:
        return json.load(fh)


@functools.lru_cache(maxsize=1)
def _umask() -> int:
    """The process umask, read once: os.umask can only be read by setting it, which must not
    interleave between threads (a server builds in several), so it is read under a lock,
    through a restrictive 0o077 (never 0), and kept."""
    with _UMASK_LOCK:
        mask = os.umask(0o077)
        os.umask(mask)
    return mask


_UMASK_LOCK = threading.Lock()


class WriteError(MoldgenError):
    """A file of the output could not be written (a full disk, no permission, a path that is a
    file): one line naming the file and the system's reason. Nothing partial is left."""

    def __init__(self, path: str | os.PathLike, exc: OSError):
        self.path = str(path)
        reason = exc.strerror or type(exc).__name__
        super().__init__(f"cannot write {self.path}: {reason} (errno {exc.errno}); nothing "
                         "was written")


#: A staging temp file: ``.<name>.<pid>.<random>.tmp`` -- the pid says whose it is, so a later
#: build removes those a killed build (kill -9, power loss) left, never a live build's.
_TEMP_RE = re.compile(r"^\..+\.(\d+)\.[A-Za-z0-9_]+\.tmp$")


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # EPERM: alive, someone else's
        return True
    return True


def remove_dead_temp_files(directory: str | os.PathLike) -> list[Path]:
    """Delete the staging temp files in ``directory`` whose writer process is gone."""
    removed = []
    try:
        entries = list(Path(directory).iterdir())
    except OSError:
        return removed
    for p in entries:
        m = _TEMP_RE.match(p.name)
        if m and not _pid_alive(int(m.group(1))):
            try:
                p.unlink()
                removed.append(p)
            except OSError:
                pass
    return removed


class Staging:
    """Stage files in ``out_dir`` and move them into place together, or remove them all.

    Use as a context manager; call :meth:`commit` inside the ``with`` block. Leaving the block
    with an exception (or without committing) removes the temporary files and, if this
    staging created ``out_dir`` (and parents), those directories.
    """

    def __init__(self, out_dir: str | os.PathLike):
        self.out_dir = Path(out_dir)
        self._created: list[Path] = []
        self._staged: list[tuple[Path, Path]] = []  # (temp, final)
        self._committed = False

    def __enter__(self) -> "Staging":
        missing = []
        p = self.out_dir.resolve()
        while not p.exists():
            missing.append(p)
            p = p.parent
        try:
            self.out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:  # a file in the way, no permission, a full disk
            self._created = missing
            self._cleanup()
            raise WriteError(self.out_dir, exc) from None
        self._created = missing  # deepest first
        remove_dead_temp_files(self.out_dir)  # what a killed build left
        return self

    def add(self, name: str, data: bytes | Iterable[bytes]) -> Path:
        """Write ``data`` (bytes, or an iterable of byte pieces written as they come) to a
        temporary file next to ``out_dir / name``; returns the final path."""
        final = self.out_dir / name
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.{os.getpid()}.", suffix=".tmp",
                                       dir=self.out_dir)
        except OSError as exc:
            raise WriteError(final, exc) from None
        try:
            os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; files are for sharing
            with os.fdopen(fd, "wb") as fh:
                if isinstance(data, (bytes, bytearray, memoryview)):
                    fh.write(data)
                else:
                    for piece in data:
                        fh.write(piece)
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as exc:  # ENOSPC, EDQUOT, EIO: one line, the temp file removed
            Path(tmp).unlink(missing_ok=True)
            raise WriteError(final, exc) from None
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        self._staged.append((Path(tmp), final))
        return final

    def commit(self, stale: Iterable[str] = ()) -> None:
        """Move every staged file into place (in the order added), then delete ``stale`` names
        (files of a previous build in this directory that this build does not produce)."""
        for tmp, final in self._staged:
            try:
                os.replace(tmp, final)
            except OSError as exc:  # e.g. a directory where the file goes
                raise WriteError(final, exc) from None
        self._committed = True
        keep = {final.name for _, final in self._staged}
        for name in stale:
            if name not in keep and "/" not in name and "\\" not in name:
                (self.out_dir / name).unlink(missing_ok=True)

    def _cleanup(self) -> None:
        for tmp, _ in self._staged:
            tmp.unlink(missing_ok=True)
        for d in self._created:  # deepest first; only if we made it and it is empty again
            try:
                d.rmdir()
            except OSError:
                break

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None or not self._committed:
            self._cleanup()
