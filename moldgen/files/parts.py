"""Part and format names: one convention for ``moldgen build``, ``moldgen catalogue`` and the API.

Parts have a short name (``top``, the CLI's) and a report key (``top_mould``, the report's and the
file stem's); both are accepted everywhere, in a list or as ``"a,b"``. A part printed several
times (assistors, fins) is one mesh and several named objects in a 3MF: :func:`object_names`
names them, :func:`checked_3mf` writes and reads back every 3MF moldgen makes.

Imports nothing heavy (the 3MF writer is imported inside :func:`checked_3mf`).
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence

from moldgen.errors import GeometryError, SpecError

#: Short part names (CLI) -> report keys / file stems, in build order. ``pin`` is the top
#: mould's printed port pin (an insert): it comes with the top mould whenever that is built.
#: ``coupon`` is the test coupon's mould (moldgen.geometry.coupon), cast from the same batch.
PART_KEYS = {"top": "top_mould", "bottom": "bottom_mould", "assistor": "assistor", "fins": "fins",
             "coupon": "coupon_mould", "pin": "port_pin"}
PARTS = tuple(PART_KEYS)
FORMATS = ("stl", "3mf")


def default_parts(spec: Any, plate: bool = False) -> list[str]:
    """top and bottom (and the top's port pin); the assistor if the design has assistors, fins
    if it has fins; with the plate (``--plate``) also the test coupon's mould, cast from the
    same batch (``--parts coupon`` builds it alone: the default set stays the moulds, whose
    build time the start-up target measures)."""
    parts = ["top", "bottom"]
    if spec.assistor_count > 0:
        parts.append("assistor")
    if spec.n_fins > 0:
        parts.append("fins")
    return parts + (["coupon"] if plate else []) + ["pin"]


def _items(values: Iterable[str] | str) -> list[str]:
    if isinstance(values, str):
        values = values.split(",")
    return [str(v).strip().lower() for v in values if str(v).strip()]


def normalize_parts(parts: Iterable[str] | str | None, spec: Any,
                    plate: bool = False) -> list[str]:
    """Canonical, ordered short names; accepts short names or report keys, a list or 'a,b'.

    None means :func:`default_parts`. Raises SpecError for an unknown part, an empty list, or a
    part the design does not have (assistors on a design without, fins without ``--fins``).
    """
    if parts is None:
        return default_parts(spec, plate)
    alias = {**{k: k for k in PART_KEYS}, **{v: k for k, v in PART_KEYS.items()}, "fin": "fins"}
    out = []
    for p in _items(parts):
        key = alias.get(p)
        if key is None:
            raise SpecError("--parts", p, "a comma-separated list of " + ", ".join(PARTS))
        if key not in out:
            out.append(key)
    if not out:
        raise SpecError("--parts", "", "at least one of " + ", ".join(PARTS))
    if "assistor" in out and spec.assistor_count <= 0:
        raise SpecError("--assistors", spec.assistor_count, ">= 1 when --parts includes assistor")
    if "fins" in out and spec.n_fins <= 0:
        raise SpecError("--fins", spec.n_fins, ">= 1 when --parts includes fins")
    if "top" in out and "pin" not in out:  # the mould is not usable without its insert
        out.append("pin")
    return [p for p in PARTS if p in out]


def normalize_formats(formats: Iterable[str] | str | None) -> list[str]:
    """Canonical, ordered mesh formats (``stl``, ``3mf``; a leading dot is accepted); None = all."""
    if formats is None:
        return list(FORMATS)
    out = []
    for f in _items(formats):
        key = f.lstrip(".")
        if key not in FORMATS:
            raise SpecError("--format", f, "a comma-separated list of " + ", ".join(FORMATS))
        if key not in out:
            out.append(key)
    if not out:
        raise SpecError("--format", "", "at least one of " + ", ".join(FORMATS))
    return [f for f in FORMATS if f in out]


def copies(spec: Any, part: str) -> int:
    """How many times a part is printed: one per assistor / fin, else once."""
    if part == "assistor":
        return max(1, spec.assistor_count)
    if part == "fins":
        return max(1, spec.n_fins)
    return 1


def object_names(key: str, n: int) -> list[str]:
    """3MF object names of the ``n`` printed copies of the part ``key``: ``key`` for one copy,
    ``key_1`` ... ``key_n`` for several."""
    return [key] if n == 1 else [f"{key}_{k + 1}" for k in range(n)]


def checked_3mf(objects: Sequence[tuple[str, Any, Any, tuple[float, float]]], title: str,
                who: str = "3MF", metadata=None) -> bytes:
    """3MF bytes of ``(name, vertices, faces, (dx, dy))`` objects, read back: every object must
    come back under its name with all its triangles (GeometryError naming it otherwise)."""
    from moldgen.files import export

    data = export.threemf_bytes(objects, title=title, metadata=metadata)
    got = export.read_3mf_names(data)
    for name, _, faces, _ in objects:
        if got.get(name) != len(faces):
            raise GeometryError(name, f"{who} round trip", f"object {name!r} not read back intact")
    return data
