"""The Dask path of a catalogue (``--scheduler``): the designs' tasks submitted to a cluster.

Each task runs :func:`moldgen.catalogue.worker.build_one` on a Dask worker, a bounded window
of them in flight at once. Dask is imported only here, when a scheduler is given; the root must
be on a filesystem the workers share.
"""

from __future__ import annotations

from typing import Any, Sequence

from moldgen.catalogue.rows import error_text, failed_row
from moldgen.catalogue.store import CatalogueError
from moldgen.catalogue.worker import OnRow, build_one

#: How long ``--scheduler`` waits to reach the Dask scheduler, s: long enough for a scheduler on
#: another host that is still starting, short enough that a typo'd address fails promptly.
DASK_CONNECT_TIMEOUT_S = 20.0
#: Designs a catalogue keeps submitted to a Dask cluster at once, per worker thread of the
#: cluster (at least :data:`DASK_MIN_INFLIGHT`): enough that no thread waits for the client,
#: few enough that the client's futures and tasks do not grow with the catalogue.
DASK_INFLIGHT_PER_THREAD = 2
DASK_MIN_INFLIGHT = 16


def run_dask(tasks: Sequence[dict], scheduler: Any, on_row: OnRow) -> None:
    import uuid

    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise CatalogueError("--scheduler needs Dask: pip install 'moldgen-doming[dask]'") from None
    try:
        client = Client(scheduler, timeout=f"{DASK_CONNECT_TIMEOUT_S}s")
    except Exception as exc:  # noqa: BLE001 - OSError, TimeoutError, ... from distributed
        raise CatalogueError(f"cannot connect to the Dask scheduler {scheduler}: {exc}") from None
    with client:
        nonce = uuid.uuid4().hex[:8]
        try:
            threads = sum(client.nthreads().values())
        except Exception:  # noqa: BLE001 - an old scheduler: the floor
            threads = 0
        window = max(DASK_MIN_INFLIGHT, DASK_INFLIGHT_PER_THREAD * threads)
        pending = iter(tasks)
        task_of: dict[str, dict] = {}
        running = as_completed()

        def submit() -> None:
            task = next(pending, None)
            if task is not None:
                fut = client.submit(build_one, task, pure=False,
                                    key=f"moldgen-build-{task['id']}-{nonce}")
                task_of[fut.key] = task
                running.add(fut)
        for _ in range(window):
            submit()
        for fut in running:
            task = task_of.pop(fut.key)
            try:
                row = fut.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker etc.: this design only
                row = failed_row(task, f"dask: {error_text(exc)}")
            on_row(row)
            submit()
