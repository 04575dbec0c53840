"""3MF (core specification 1.3) with the standard library and numpy: write named mesh objects in
millimetres, one build item per object with its translation; read object names back.

A 3MF is a ZIP package (Open Packaging Conventions) of three parts: ``[Content_Types].xml``,
``_rels/.rels`` pointing at the model, and the model ``3D/3dmodel.model``, an XML document of
``<object>`` meshes (vertices, triangles) and a ``<build>`` of items placing them. Only the core
namespace is written -- no extension attributes (a production-extension ``p:UUID`` without the
rest of that extension fails lib3mf's strict reader) -- so any 3MF reader can open it.

Vertices are written with 9 significant digits, which round-trips every float32 exactly: a
reader gets the same coordinates as the STL holds. The ZIP entries carry a fixed timestamp, so
the same objects give the same bytes.
"""

from __future__ import annotations

import io
import zipfile
from typing import Iterable, Mapping

import numpy as np

CORE_NS = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"
MODEL_PART = "3D/3dmodel.model"
MODEL_REL = "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"

CONTENT_TYPES = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">'
    '<Default Extension="rels" '
    'ContentType="application/vnd.openxmlformats-package.relationships+xml"/>'
    '<Default Extension="model" '
    'ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/>'
    '</Types>\n')
RELS = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">'
    f'<Relationship Target="/{MODEL_PART}" Id="rel0" Type="{MODEL_REL}"/>'
    '</Relationships>\n')

_FIXED_TIME = (1980, 1, 1, 0, 0, 0)  # the ZIP epoch: reproducible bytes
#: zlib level 3: on mesh XML about 6x faster than the default 6 for ~15 % larger files.
DEFLATE_LEVEL = 3


def _attr(text: str) -> str:
    """``text`` escaped for a double-quoted XML attribute (or element text)."""
    return (str(text).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
            .replace('"', "&quot;"))


def _mesh_xml(vertices: np.ndarray, faces: np.ndarray) -> str:
    v = np.asarray(vertices, dtype=np.float32).astype(np.float64).reshape(-1, 3)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(f) and (f.min() < 0 or f.max() >= len(v)):
        raise ValueError("3MF: a triangle refers to a vertex that does not exist")
    return ("<mesh><vertices>\n"
            + ('<vertex x="%.9g" y="%.9g" z="%.9g"/>\n' * len(v)) % tuple(v.ravel().tolist())
            + "</vertices><triangles>\n"
            + ('<triangle v1="%d" v2="%d" v3="%d"/>\n' * len(f)) % tuple(f.ravel().tolist())
            + "</triangles></mesh>")


#: The namespace of moldgen's own 3MF metadata (the core specification, section 2.1.1: a
#: metadata name outside the well-known set is qualified by a namespace declared on <model>).
MOLDGEN_NS = "https://moldgen.invalid/3mf/prediction/2026"
MOLDGEN_PREFIX = "moldgen"


def model_xml(objects: Iterable[tuple[str, np.ndarray, np.ndarray, tuple[float, float]]],
              title: str = "", metadata: Mapping[str, str] | None = None) -> bytes:
    """The model part: one object per (name, vertices, faces, (dx, dy)), each placed once;
    ``metadata``: name -> value, written as ``moldgen:name`` (namespaced)."""
    ns = f' xmlns:{MOLDGEN_PREFIX}="{MOLDGEN_NS}"' if metadata else ""
    parts = ['<?xml version="1.0" encoding="UTF-8"?>\n'
             f'<model unit="millimeter" xml:lang="en-US" xmlns="{CORE_NS}"{ns}>\n']
    if title:
        parts.append(f'<metadata name="Title">{_attr(title)}</metadata>\n')
    for key, value in (metadata or {}).items():
        parts.append(f'<metadata name="{MOLDGEN_PREFIX}:{_attr(key)}">{_attr(value)}'
                     '</metadata>\n')
    parts.append("<resources>\n")
    items, meshes = [], {}  # meshes: the XML of arrays already written (copies of one part)
    for i, (name, v, f, (dx, dy)) in enumerate(objects, start=1):
        key = (id(v), id(f))
        if key not in meshes:
            meshes[key] = (_mesh_xml(v, f), v, f)  # keep v, f referenced: ids stay unique
        parts += [f'<object id="{i}" name="{_attr(name)}" type="model">', meshes[key][0],
                  "</object>\n"]
        items.append(f'<item objectid="{i}" transform="1 0 0 0 1 0 0 0 1 '
                     f'{float(dx)!r} {float(dy)!r} 0"/>\n')
    parts += ["</resources>\n<build>\n", *items, "</build>\n</model>\n"]
    return "".join(parts).encode("utf-8")


def to_bytes(objects: Iterable[tuple[str, np.ndarray, np.ndarray, tuple[float, float]]],
             title: str = "", metadata: Mapping[str, str] | None = None) -> bytes:
    """A 3MF package of the objects (see :func:`model_xml`)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name, data in (("[Content_Types].xml", CONTENT_TYPES.encode()),
                           ("_rels/.rels", RELS.encode()),
                           (MODEL_PART, model_xml(objects, title, metadata))):
            info = zipfile.ZipInfo(name, date_time=_FIXED_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, data, compresslevel=DEFLATE_LEVEL)
    return buf.getvalue()


def object_triangles(data: bytes) -> dict[str, int]:
    """Object name -> triangle count of every mesh object in a 3MF's model part, to verify what
    :func:`to_bytes` wrote: the ZIP entry is read (its CRC checked) and the XML parsed with
    expat, namespace-aware, counting ``<triangle>`` elements per ``<object>``."""
    import pyexpat

    with zipfile.ZipFile(io.BytesIO(data)) as z:
        model = z.read(MODEL_PART)
    obj_tag, tri_tag = f"{CORE_NS} object", f"{CORE_NS} triangle"
    counts: dict[str, int] = {}
    current = [""]

    def start(tag: str, attrs: dict[str, str]) -> None:
        if tag == tri_tag:
            counts[current[0]] += 1
        elif tag == obj_tag:
            current[0] = attrs.get("name", attrs.get("id", ""))
            counts[current[0]] = 0

    parser = pyexpat.ParserCreate(namespace_separator=" ")
    parser.StartElementHandler = start
    parser.Parse(model, True)
    return counts
