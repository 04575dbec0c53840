"""One catalogue run: lock the root, clean up, skip what is up to date, build the rest, index."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping

from moldgen.catalogue import cluster, pool, store, worker
from moldgen.catalogue.grid import Design
from moldgen.catalogue.result import CatalogueResult, RowStore
from moldgen.catalogue.rows import failed_row
from moldgen.catalogue.store import DESIGN_FILE, STATUS_SKIPPED, TMP_DIR, CatalogueError

Progress = Callable[[dict[str, Any], int, int], None]


class _Recorder:
    """Stores each row (:class:`RowStore`) and reports it to ``progress(row, done, total)``."""

    def __init__(self, total: int, progress: Progress | None, rows: RowStore) -> None:
        self.rows = rows
        self.total, self.progress = total, progress

    def __call__(self, row: dict[str, Any]) -> None:
        done = self.rows.add(row)
        if self.progress is not None:
            self.progress(row, done, self.total)


def run_catalogue(designs: Iterable[Design], root: str | os.PathLike, *,
                  parts: Sequence[str] | None = None,
                  formats: Sequence[str] | None = None,
                  jobs: int | None = None, scheduler: Any = None, force: bool = False,
                  preview: bool = True, builder: str = worker.DEFAULT_BUILDER,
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
        rows = RowStore(root / TMP_DIR)
        record = _Recorder(len(designs), progress, rows)
        simulate = dict(simulate) if simulate else None
        tasks = _plan(designs, root, parts, formats, preview, builder, force, record, simulate,
                      verify)
        if tasks and scheduler is not None:
            cluster.run_dask(tasks, scheduler, record)
        elif tasks and (local is not None or (n > 1 and len(tasks) > 1)):
            local = local or workers.enter_context(pool.LocalPool(n))
            local.run(tasks, record)
        elif tasks:
            worker.run_inline(tasks, record)
        # the workers exit while the index is written; leaving the block joins them
        rows.order(d.id for d in designs)
        result = CatalogueResult(root, rows, dict(grid or {}), time.perf_counter() - t0,
                                 removed)
        index.write_index(result)
    return result


def _likely_work(root: Path, designs: Sequence[Design], force: bool) -> int:
    """Designs that will be built unless their files fail the check: a stat, no hashing."""
    valid = [d for d in designs if d.spec is not None]
    if force:
        return len(valid)
    return sum(1 for d in valid if not (root / d.id / DESIGN_FILE).is_file())


class _Tasks(Sequence):
    """The build tasks of ``designs``, each task dict made when it is taken (a worker's
    queue holds a few; the rest of the catalogue is the designs themselves)."""

    def __init__(self, designs: list[Design], common: Mapping[str, Any]) -> None:
        self.designs, self.common = designs, dict(common)

    def __len__(self) -> int:
        return len(self.designs)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self._task(d) for d in self.designs[i]]
        return self._task(self.designs[i])

    def _task(self, d: Design) -> dict[str, Any]:
        return {"id": d.id, "spec": dataclasses.asdict(d.spec), **self.common}


def _plan(designs: Sequence[Design], root: Path, parts: list[str] | None,
          formats: Sequence[str], preview: bool, builder: str, force: bool,
          record: _Recorder, simulate: dict[str, Any] | None = None,
          verify: bool = True) -> _Tasks:
    """Record the invalid and the up-to-date designs (in grid order, as they are checked);
    return the tasks of the rest."""
    to_check = (d.id for d in designs if d.spec is not None and not force)
    checked = _check_all(root, to_check, parts, formats, preview, simulate, verify)
    pending = next(checked, None)
    build = []
    for d in designs:
        if d.spec is None:
            record(failed_row({"id": d.id, "point": d.point}, d.error or "invalid spec"))
            continue
        row = None
        if pending is not None and pending[0] == d.id:
            row = pending[1]
            pending = next(checked, None)
        if row is not None:
            record(dict(row, status=STATUS_SKIPPED))
        else:
            build.append(d)
    # (the task's keys in the order they always had: id, spec, then these)
    return _Tasks(build, {"root": str(root.resolve()), "parts": parts,
                          "formats": list(formats), "builder": builder, "preview": preview,
                          "simulate": simulate, "verify": verify})


#: Up-to-date checks under way at once (threads; each reads one design's files).
CHECK_THREADS = 8


def _check_all(root: Path, ids: Iterable[str], parts, formats, preview, simulate=None,
               verify: bool = False) -> Iterator[tuple[str, dict | None]]:
    """``(id, stored row or None)`` of each id in turn: the up-to-date check of many designs
    (re-hashing their files) on a few threads -- hashlib releases the GIL, so this is
    I/O-bound, not CSG -- with at most ``2 * CHECK_THREADS`` checks submitted ahead."""
    from collections import deque
    from concurrent.futures import ThreadPoolExecutor

    it = iter(ids)
    first = next(it, None)
    if first is None:
        return
    with ThreadPoolExecutor(max_workers=CHECK_THREADS) as ex:
        window: deque = deque()

        def submit(did: str) -> None:
            window.append((did, ex.submit(store.check_design, root, did, parts, formats,
                                          preview, simulate, verify)))
        submit(first)
        for did in it:
            if len(window) >= 2 * CHECK_THREADS:
                done, fut = window.popleft()
                yield done, fut.result()
            submit(did)
        while window:
            done, fut = window.popleft()
            yield done, fut.result()
