"""The index files of a catalogue root: index.json, index.csv and index.html.

The page is rendered by Jinja2 (imported here only, when the page is written) from the template
``moldgen/catalogue/templates/index.html.j2``, read as package data, with autoescape on: design
names, errors and values reach the page escaped; only the summary plots, SVG that
:mod:`moldgen.fabrication.preview` made and escaped itself, are inserted as markup.
"""

from __future__ import annotations

import csv
import functools
import io
import json
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

import moldgen
from moldgen.catalogue.result import CatalogueResult
from moldgen.catalogue.rows import (AS_BUILT_COLUMNS, OPTIONAL_COLUMNS, RESULT_COLUMNS,
                                    SIMULATE_COLUMNS)
from moldgen.catalogue.store import INDEX_FILES, STATUS_FAILED, dumps, write_files
from moldgen.spec.designspec import FIELD_NAMES

TEMPLATE = "index.html.j2"

#: (column header, row key, format) of the result columns of the page; the optional ones are
#: shown when some row has them.
PAGE_COLUMNS = (
    ("φ at 4 mL °", "as_built_phi_4ml_deg", "{:.2f}"),
    ("φ working °", "as_built_phi_working_deg", "{:.2f}"),
    ("working kPa", "as_built_working_kpa", "{:.3g}"),
    ("working point", "as_built_limited_by", "{}"),
    ("convex face", "as_built_convex_face", "{}"),
    ("dome height at 4 mL mm", "dome_height_mm", "{:.2f}"),
    ("cavity at 4 mL mL", "cavity_volume_ml", "{:.2f}"),
    ("channel mL", "channel_volume_ml", "{:.2f}"),
    ("silicone g", "silicone_mass_g", "{:.1f}"),
    ("triangles", "triangles", "{:d}"),
    ("plate φ composite °", "phi_composite_deg", "{:.2f}"),
    ("plate φ thin film °", "phi_thin_deg", "{:.2f}"),
    ("envelope to kPa", "as_built_max_pressure_kpa", "{:.3g}"),
    ("φ large deflection °", "phi_deg_large", "{:.2f}"),
    ("φ FE °", "phi_deg_fe", "{:.2f}"),
    ("adhesion force N", "adhesion_force_n", "{:.3g}"),
    ("cavity pressure kPa", "cavity_pressure_kpa", "{:.3g}"),
    ("gripper aperture mm", "gripper_aperture_mm", "{:.1f}"),
    ("φ simulated °", "phi_deg_simulated", "{:.2f}"),
    ("simulated to kPa", "simulated_pressure_kpa", "{:.3g}"),
    ("simulation stopped", "simulate_stopped", "{}"),
)

FIELD_LABEL = {"R": "R mm", "rin": "R_in/R", "theta": "θ °", "h_s": "h_s mm", "h_f": "h_f mm",
               "h_c": "h_c mm"}
#: Thumbnails per row: (preview kind, width, height) in px.
THUMBS = (("layout", 96, 96), ("profile", 150, 89))


def _index_row(r: Mapping[str, Any]) -> dict[str, Any]:
    """A row as index.json holds it: without a per-file ``manifest`` (which rows of
    catalogues made before the build's manifest was the test carried)."""
    return {k: v for k, v in r.items() if k != "manifest"}


def index_rows(result: "CatalogueResult") -> list[dict[str, Any]]:
    """Rows for index.json: the stored rows (without a per-file ``manifest``)."""
    return [_index_row(r) for r in result.rows]


#: Row values the summary plots draw.
PLOT_KEYS = ("as_built_phi_4ml_deg", "as_built_phi_working_deg", "cavity_volume_ml")


class _Survey:
    """What the index needs to know of all rows before it writes the first: the optional
    columns some row has, the varying spec fields and the summary plots' points -- one pass
    over ``rows``, keeping per row only the few values the plots draw."""

    def __init__(self, rows: Iterable[Mapping[str, Any]], grid: Mapping[str, Sequence[Any]]):
        present: set[str] = set()
        as_built = simulated = False
        keys = {*grid, "R", "rin", "theta"}
        self.plot_rows: list[dict[str, Any]] = []
        for r in rows:
            present.update(k for k in OPTIONAL_COLUMNS if r.get(k) is not None)
            as_built = as_built or bool(r.get("as_built_convex_face"))
            simulated = simulated or bool(r.get("simulate"))
            spec = r.get("spec") or {}
            self.plot_rows.append({"status": r.get("status"),
                                   "spec": {k: v for k, v in spec.items() if k in keys},
                                   **{k: r.get(k) for k in PLOT_KEYS}})
        self.optional = [k for k in OPTIONAL_COLUMNS if k in present]
        if as_built:
            self.optional += list(AS_BUILT_COLUMNS)
        if simulated:
            self.optional += list(SIMULATE_COLUMNS)
        self.varying = _varying(self.plot_rows, grid)


def optional_columns(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """The optional prediction and simulation columns that some row has a value for (the
    simulation's all three when any row was simulated)."""
    return _Survey(rows, {}).optional


def write_index(result: "CatalogueResult") -> dict[str, Path]:
    """index.json, index.csv and index.html in the root, written atomically together.

    Streamed: the rows are read (from the run's :class:`~moldgen.catalogue.result.RowStore`)
    once to survey them and once per file, and each file is written row by row, so writing
    the index holds one row at a time, not the catalogue."""
    root = result.root
    rows = result.rows
    survey = _Survey(rows, result.grid)
    summary = {"built": result.built, "skipped": result.skipped, "failed": result.failed,
               "total": len(rows)}
    head = {"tool_version": moldgen.__version__, "grid": result.grid, "summary": summary}
    texts = {"index.json": _json_chunks(head, "designs", (_index_row(r) for r in rows)),
             "index.csv": _csv_chunks(rows, survey.optional),
             "index.html": _html_chunks(rows, result.grid, summary, survey)}
    write_files(root, texts)
    return {name: root / name for name in INDEX_FILES}


def _json_chunks(head: Mapping[str, Any], key: str, items: Iterable[Any]) -> Iterator[str]:
    """:func:`~moldgen.catalogue.store.dumps` of ``{**head, key: list(items)}``, as pieces,
    one item at a time (the same text: with ``indent=2`` an item at depth 2 is its own
    ``dumps`` with every line indented by 4 spaces; JSON strings hold no raw newline)."""
    text = dumps(head).rstrip("\n")
    if head:
        assert text.endswith("\n}"), text[-10:]
        yield text[:-2] + ",\n  " + json.dumps(key) + ": ["
    else:
        yield "{\n  " + json.dumps(key) + ": ["
    first = True
    for item in items:
        yield ("\n    " if first else ",\n    ") + dumps(item).rstrip("\n").replace("\n", "\n    ")
        first = False
    yield "]\n}\n" if first else "\n  ]\n}\n"


def index_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    return "".join(_csv_chunks(rows, optional_columns(rows)))


def _csv_chunks(rows: Iterable[Mapping[str, Any]], optional: Sequence[str]) -> Iterator[str]:
    spec_cols = [*FIELD_NAMES, "R_in"]
    result_cols = [*RESULT_COLUMNS, *optional]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")

    def take() -> str:
        text = buf.getvalue()
        buf.seek(0)
        buf.truncate()
        return text
    w.writerow(["id", "status", "error", *spec_cols, *result_cols, "files"])
    yield take()
    for r in rows:
        spec = r.get("spec") or {}
        w.writerow([r["id"], r["status"], r.get("error") or "",
                    *[_csv(spec.get(c)) for c in spec_cols],
                    *[_csv(r.get(c)) for c in result_cols],
                    ";".join(f"{r['id']}/{f}" for f in r.get("files") or [])])
        yield take()


def _csv(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.10g}"
    return str(v)


# --- the page ----------------------------------------------------------------------------------

def prepare() -> None:
    """Import and load what writing the index needs -- the page template, the summary plots,
    the atomic writer -- now (a catalogue does this while its workers start, so that it is
    not on the critical path after the last design)."""
    from moldgen.files import export
    del export  # (imported for store.write_files, the atomic writer)

    _template()


@functools.lru_cache(maxsize=1)
def _template():
    import importlib.resources

    import jinja2

    from moldgen.fabrication import preview
    del preview  # (imported for the summary plots)

    text = importlib.resources.files("moldgen.catalogue").joinpath("templates", TEMPLATE) \
        .read_text(encoding="utf-8")
    env = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined,
                             keep_trailing_newline=True)
    return env.from_string(text)


def index_html(rows: Sequence[Mapping[str, Any]], grid: Mapping[str, Sequence[Any]],
               summary: Mapping[str, Any]) -> str:
    """The catalogue page (paths relative to the catalogue root)."""
    return "".join(_html_chunks(rows, grid, summary, _Survey(rows, grid)))


def _html_chunks(rows: Sequence[Mapping[str, Any]], grid: Mapping[str, Sequence[Any]],
                 summary: Mapping[str, Any], survey: _Survey) -> Iterator[str]:
    """The page as pieces (Jinja's ``generate``), each row made as the template reaches it."""
    from markupsafe import Markup

    varying = survey.varying
    shown = [c for c in PAGE_COLUMNS if c[1] in RESULT_COLUMNS or c[1] in survey.optional]
    columns = [{"key": k, "label": FIELD_LABEL.get(k, k)} for k in varying]
    columns += [{"key": key, "label": label} for label, key, _ in shown]
    grid_text = "; ".join(f"{k} = {', '.join(_g(v) for v in vs)}" for k, vs in grid.items())
    return _template().generate(
        summary={"total": summary.get("total", len(rows)), "built": summary.get("built", 0),
                 "skipped": summary.get("skipped", 0), "failed": summary.get("failed", 0)},
        grid_text=grid_text,
        plots=[Markup(svg) for svg in summary_plots(survey.plot_rows, grid)],
        columns=columns,
        rows=(_page_row(r, varying, shown) for r in rows),
        data={"n": len(rows)},
    )


def _page_row(r: Mapping[str, Any], varying: Sequence[str],
              shown: Sequence[tuple[str, str, str]]) -> dict[str, Any]:
    did = str(r["id"])
    spec = r.get("spec") or {}
    failed = r.get("status") == STATUS_FAILED
    prev = r.get("preview") or {}
    thumbs = [{"kind": kind, "w": w, "h": h,
               "src": f"{did}/{prev[kind]}" if prev.get(kind) and not failed else None}
              for kind, w, h in THUMBS]
    cells = [{"col": None, "v": "" if spec.get(k) is None else spec.get(k),
              "text": "" if spec.get(k) is None else _g(spec.get(k))} for k in varying]
    cells += [{"col": key, "v": "" if r.get(key) is None else r.get(key),
               "text": _fmt(r.get(key), fmt)} for _, key, fmt in shown]
    return {"id": did, "name": r.get("name") or spec.get("name", ""), "failed": failed,
            "thumbs": thumbs, "cells": cells, "files": list(r.get("files") or []),
            "status": r.get("status", ""), "error": r.get("error") or ""}


def _g(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _fmt(v: Any, fmt: str) -> str:
    if v is None:
        return ""
    try:
        return fmt.format(v)
    except (ValueError, TypeError):
        return str(v)


def _varying(rows: Sequence[Mapping[str, Any]], grid: Mapping[str, Sequence[Any]]) -> list[str]:
    cols = [k for k, vs in grid.items() if len(vs) > 1]
    return cols or [k for k in ("R", "rin", "theta") if any(k in (r.get("spec") or {})
                                                           for r in rows)]


def summary_plots(rows: Sequence[Mapping[str, Any]], grid: Mapping[str, Sequence[Any]]
                  ) -> list[str]:
    """φ as built vs θ (at 4 mL solid, at the working point dashed) and the cavity at 4 mL vs
    θ, one line per setting of the other grid fields (per R_in, and per R when R varies too)."""
    from moldgen.fabrication.preview import line_plot_svg

    varying = _varying(rows, grid)
    xkey = "theta" if "theta" in varying or not varying else varying[0]
    groups = _groups(rows, xkey, [k for k in varying if k != xkey])
    xl = FIELD_LABEL.get(xkey, xkey).replace("θ °", "θ, degrees")
    phi: dict[str, list] = {}
    dashed = []
    for label, rs in groups.items():
        phi[f"{label} (4 mL)"] = [(r["spec"][xkey], r.get("as_built_phi_4ml_deg")) for r in rs]
        phi[f"{label} (working)"] = [(r["spec"][xkey], r.get("as_built_phi_working_deg"))
                                     for r in rs]
        dashed.append(f"{label} (working)")
    vol = {label: [(r["spec"][xkey], r.get("cavity_volume_ml")) for r in rs]
           for label, rs in groups.items()}
    return [
        line_plot_svg(phi, xl, "doming angle φ as built, degrees",
                      f"φ vs {xl.split(',')[0]} (solid: at 4 mL, dashed: working point)",
                      dashed=dashed),
        line_plot_svg(vol, xl, "cavity volume at 4 mL, mL",
                      f"cavity volume vs {xl.split(',')[0]}"),
    ]


def _groups(rows: Sequence[Mapping[str, Any]], xkey: str, others: Sequence[str]
            ) -> dict[str, list[Mapping[str, Any]]]:
    """The built rows by their setting of the ``others`` fields (a legend label each)."""
    groups: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        spec = r.get("spec") or {}
        if r.get("status") == STATUS_FAILED or xkey not in spec:
            continue
        label = ", ".join(f"{FIELD_LABEL.get(k, k).split(' ')[0]}={spec.get(k):g}"
                          if isinstance(spec.get(k), (int, float)) else f"{k}={spec.get(k)}"
                          for k in others) or "all"
        groups.setdefault(label, []).append(r)
    return groups
