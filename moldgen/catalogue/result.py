"""A catalogue run's result: its rows, spooled to disk as they arrive, and their counts.

:class:`RowStore` keeps the rows of one run in an anonymous temporary file rather than in
memory; :class:`CatalogueResult` is what :func:`moldgen.catalogue.run.run_catalogue` returns and
what :mod:`moldgen.catalogue.index` writes the index files from.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping

from moldgen.catalogue import store
from moldgen.catalogue.store import STATUS_BUILT, STATUS_FAILED, STATUS_SKIPPED


class RowStore(Sequence):
    """The rows of one run, in grid order, kept on disk rather than in this process.

    Each row is appended as one JSON line to an anonymous temporary file in the root's temp
    area (unlinked at once: nothing is left behind, even after ``kill -9``) as it arrives;
    this process holds only its offset and the counts per status, so a run's memory does not
    grow with the number of designs. Reading a row parses its line again (the JSON that
    ``design.json`` and ``index.json`` hold: lists where a worker sent tuples). Read it while
    the result is alive: the file closes with it.
    """

    def __init__(self, directory: Path) -> None:
        import tempfile
        import weakref

        directory.mkdir(parents=True, exist_ok=True)
        self._fh = tempfile.TemporaryFile("w+b", dir=directory)
        weakref.finalize(self, self._fh.close)
        self._offset: dict[str, int] = {}
        self._status: dict[str, str] = {}
        self._order: list[str] = []

    def add(self, row: Mapping[str, Any]) -> int:
        """Store ``row`` (a later row of the same id replaces it); the number of ids stored."""
        fh = self._fh
        fh.seek(0, os.SEEK_END)
        self._offset[row["id"]] = fh.tell()
        self._status[row["id"]] = row["status"]
        fh.write(store.dumps_line(row))
        return len(self._offset)

    def order(self, ids: Iterable[str]) -> None:
        """The rows to show, in this order (the grid's): every id must have been stored."""
        self._order = [i for i in ids]
        missing = [i for i in self._order if i not in self._offset]
        if missing:
            raise KeyError(missing[0])

    def __len__(self) -> int:
        return len(self._order)

    def _read(self, did: str) -> dict[str, Any]:
        self._fh.seek(self._offset[did])
        return json.loads(self._fh.readline())

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self._read(d) for d in self._order[i]]
        return self._read(self._order[i])

    def __iter__(self) -> Iterator[dict[str, Any]]:
        for did in self._order:
            yield self._read(did)

    def count(self, status: str) -> int:  # type: ignore[override]  (Sequence.count: a value)
        return sum(1 for i in self._order if self._status[i] == status)


@dataclass
class CatalogueResult:
    root: Path
    rows: Sequence[dict[str, Any]]  # a RowStore after run_catalogue, or any list of rows
    grid: dict[str, list[Any]]
    wall_s: float
    removed_stale: list[str]

    def count(self, status: str) -> int:
        if isinstance(self.rows, RowStore):
            return self.rows.count(status)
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
