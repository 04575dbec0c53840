"""One catalogue run: lock the root, clean up, skip what is up to date, build the rest, index."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from moldgen.catalogue import pool, store
from moldgen.catalogue.grid import Design
from moldgen.catalogue.rows import failed_row
from moldgen.catalogue.store import (DESIGN_FILE, STATUS_BUILT, STATUS_FAILED,
                                     STATUS_SKIPPED, CatalogueError)

Progress = Callable[[dict[str, Any], int, int], None]


@dataclass
class CatalogueResult:
    root: Path
    rows: list[dict[str, Any]]
    grid: dict[str, list[Any]]
    wall_s: float
    removed_stale: list[str]

    def count(self, status: str) -> int:
        return sum(1 for r in self.rows if r["status"] == status)

    @property
    def built(self) -> int:
        return self.count(STATUS_BUILT)

    @property
    def skipped(self) -> int:
        return self.count(STATUS_SKIPPED)

    @property
    def failed(self) -> int:
        return self.count(STATUS_FAILED)

    @property
    def ok(self) -> bool:
        return self.failed == 0


class _Recorder:
    """Collects rows by id and reports each to ``progress(row, done, total)``."""

    def __init__(self, total: int, progress: Progress | None) -> None:
        self.rows: dict[str, dict[str, Any]] = {}
        self.total, self.progress = total, progress

    def __call__(self, row: dict[str, Any]) -> None:
        self.rows[row["id"]] = row
        if self.progress is not None:
            self.progress(row, len(self.rows), self.total)


def run_catalogue(designs: Iterable[Design], root: str | os.PathLike, *,
                  parts: Sequence[str] | None = None,
                  formats: Sequence[str] | None = None,
                  jobs: int | None = None, scheduler: Any = None, force: bool = False,
                  preview: bool = True, builder: str = pool.DEFAULT_BUILDER,
                  grid: Mapping[str, Sequence[Any]] | None = None,
                  progress: Progress | None = None,
                  simulate: Mapping[str, Any] | None = None,
                  verify: bool = True) -> CatalogueResult:
    """Build every design under ``root``; return the rows (in grid order) and write the index.

    ``jobs``: worker processes (default ``os.cpu_count()``; 1 builds in this process).
    ``scheduler``: a Dask scheduler address — the same work via ``client.map``.
    ``progress(row, done, total)`` is called once per design as it finishes (skips first).
    ``simulate``: also run the section FE of every design (``pressure_kpa``: the loads,
    ``mesh_size_mm``); a design stored without it, or with other options, is rebuilt.
    ``verify``: every build with its as-built verdict (section FE of the moulds as built;
    a design stored without one is rebuilt); False skips it.
    Every worker process has exited when this returns.
    """
    from moldgen.catalogue import index
    from moldgen.files.parts import normalize_formats

    t0 = time.perf_counter()
    designs = list(designs)
    root = Path(root)
    parts = store.requested_parts(parts)  # bad names fail here, before anything is written
    formats = tuple(normalize_formats(formats))
    n = (os.cpu_count() or 1) if jobs is None else int(jobs)
    if n < 1:
        raise CatalogueError(f"--jobs = {n}: need at least 1")
    with store.root_lock(root), contextlib.ExitStack() as workers:
        local = None
        if scheduler is None and n > 1 and _likely_work(root, designs, force) > 1:
            local = workers.enter_context(pool.LocalPool(n))
            local.warm_up()  # the forkserver imports on one core while we plan ...
            index.prepare()  # ... and load the page template on the other
        removed = store.clean_stale(root)
        record = _Recorder(len(designs), progress)
        simulate = dict(simulate) if simulate else None
        tasks = _plan(designs, root, parts, formats, preview, builder, force, record, simulate,
                      verify)
        if tasks and scheduler is not None:
            pool.run_dask(tasks, scheduler, record)
        elif tasks and (local is not None or (n > 1 and len(tasks) > 1)):
            local = local or workers.enter_context(pool.LocalPool(n))
            local.run(tasks, record)
        elif tasks:
            pool.run_inline(tasks, record)
        # the workers exit while the index is written; leaving the block joins them
        result = CatalogueResult(root, [record.rows[d.id] for d in designs], dict(grid or {}),
                                 time.perf_counter() - t0, removed)
        index.write_index(result)
    return result


def _likely_work(root: Path, designs: Sequence[Design], force: bool) -> int:
    """Designs that will be built unless their files fail the check: a stat, no hashing."""
    valid = [d for d in designs if d.spec is not None]
    if force:
        return len(valid)
    return sum(1 for d in valid if not (root / d.id / DESIGN_FILE).is_file())


def _plan(designs: Sequence[Design], root: Path, parts: list[str] | None,
          formats: Sequence[str], preview: bool, builder: str, force: bool,
          record: _Recorder, simulate: dict[str, Any] | None = None,
          verify: bool = True) -> list[dict[str, Any]]:
    """Record the invalid and the up-to-date designs; return the tasks of the rest."""
    to_check = [d.id for d in designs if d.spec is not None and not force]
    checked = _check_all(root, to_check, parts, formats, preview, simulate, verify)
    tasks = []
    for d in designs:
        if d.spec is None:
            record(failed_row({"id": d.id, "point": d.point}, d.error or "invalid spec"))
        elif d.id in checked:
            record(dict(checked[d.id], status=STATUS_SKIPPED))
        else:
            tasks.append({
                "id": d.id, "spec": dataclasses.asdict(d.spec), "root": str(root.resolve()),
                "parts": parts, "formats": list(formats),
                "builder": builder, "preview": preview, "simulate": simulate,
                "verify": verify,
            })
    return tasks


def _check_all(root: Path, ids: list[str], parts, formats, preview, simulate=None,
               verify: bool = False) -> dict[str, dict]:
    """Up-to-date check of many designs (re-hashing their files) on a few threads: hashlib
    releases the GIL, so this is I/O-bound, not CSG."""
    if not ids:
        return {}
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=min(8, len(ids))) as ex:
        rows = list(ex.map(lambda i: store.check_design(root, i, parts, formats, preview,
                                                           simulate, verify), ids))
    return {i: r for i, r in zip(ids, rows) if r is not None}
