"""Batch design catalogue: a grid of specs built in parallel, incrementally and crash-safely.

The on-disk layout of a catalogue root is described in :mod:`moldgen.catalogue.store`.

Guarantees:

* **Ids.** A design's id is ``spec.digest(moldgen.__version__)``: the resolved spec plus the tool
  version. Two grid points resolving to the same spec are one design.
* **Incremental.** Before any work is submitted, each design's ``design.json`` is read and every
  file of the build's manifest (``report.json``'s ``files``, the test ``moldgen build`` makes
  too) is re-hashed; a design whose id, requested parts/formats and sha256s all match is
  *skipped* without CSG.
* **Crash-safe.** A design is built into ``<root>/.tmp/<id>-<nonce>/`` and renamed into
  ``<root>/<id>/`` only when complete (``design.json`` is its last file). A directory
  ``<root>/<id>/`` is therefore always whole. After ``kill -9`` the next run removes the
  abandoned temp dirs (their lock is free) and rebuilds what is missing: nothing half-written,
  duplicated or lost.
* **Isolation.** Each design builds in a worker process; an exception, or even a crashed
  worker, fails that design only (recorded with its error) and the others go on.

Workers take and return plain dicts (Manifold objects do not pickle); the same worker function
:func:`build_one` runs under the local process pool (forked from a forkserver that has imported
the build's modules once) and, with ``scheduler=``, on a Dask distributed cluster
(``client.map``). It builds through ``moldgen.build.build_design``, as ``moldgen build`` does. Dask is imported only on that path; on a cluster the root
must be on a filesystem the workers share.

Modules, one role each: :mod:`~moldgen.catalogue.grid` (grid parsing, the TOML config),
:mod:`~moldgen.catalogue.store` (the root on disk: locks, temp dirs, commits, the up-to-date
check), :mod:`~moldgen.catalogue.rows` (a design's index row), :mod:`~moldgen.catalogue.worker`
(the worker function: one design, task in, row out; and running it inline),
:mod:`~moldgen.catalogue.pool` (the local process pool: its workers and their scheduling),
:mod:`~moldgen.catalogue.interrupts` (Ctrl-C and parent death around the pool's children),
:mod:`~moldgen.catalogue.cluster` (submission to a Dask cluster),
:mod:`~moldgen.catalogue.result` (a run's rows, spooled to disk, and its counts),
:mod:`~moldgen.catalogue.index` (index.json, .csv, .html) and :mod:`~moldgen.catalogue.run`
(one run, start to end).

Layer: above the build pipeline (it builds every design with :mod:`moldgen.build`) and
everything under it; independent of :mod:`moldgen.serve`; imported only by the CLI
(pyproject.toml, ``[tool.importlinter]``).
"""

from moldgen.catalogue.grid import (CatalogueConfig, Design, design_id, expand, field_name,
                                    load_config, parse_grid, parse_values)
from moldgen.catalogue.index import index_rows, write_index
from moldgen.catalogue.rows import OPTIONAL_COLUMNS, RESULT_COLUMNS, summarise
from moldgen.catalogue.result import CatalogueResult
from moldgen.catalogue.run import run_catalogue
from moldgen.catalogue.store import (DESIGN_FILE, INDEX_FILES, LOCK_FILE, STATUS_BUILT,
                                     STATUS_FAILED, STATUS_SKIPPED, TMP_DIR, CatalogueError,
                                     check_design, clean_stale, requested_parts)
from moldgen.catalogue.worker import DEFAULT_BUILDER, build_one

__all__ = [
    "CatalogueConfig", "CatalogueError", "CatalogueResult", "DEFAULT_BUILDER",
    "DESIGN_FILE", "Design", "INDEX_FILES", "LOCK_FILE", "OPTIONAL_COLUMNS",
    "RESULT_COLUMNS", "STATUS_BUILT", "STATUS_FAILED", "STATUS_SKIPPED", "TMP_DIR", "build_one",
    "check_design", "clean_stale", "design_id", "expand", "field_name", "index_rows",
    "load_config", "parse_grid", "parse_values", "run_catalogue",
    "requested_parts", "summarise", "write_index",
]
