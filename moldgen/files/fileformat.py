"""What a file is, from its bytes: why it cannot be an STL or a 3MF, before any mesh reader.

``moldgen check`` runs :func:`format_problem` on every file first, so bytes that are not a mesh
(random data, a truncated binary STL, a text file, a ZIP archive without a 3D model, a model
that is not XML) are named in one line -- what is wrong with the file -- instead of surfacing
as a reader's exception (or an encoding detector's missing import). Standard library and
:mod:`moldgen.files.stl` only.
"""

from __future__ import annotations

import io


def format_problem(data: bytes, kind: str) -> str | None:
    """Why ``data`` cannot be an STL (``kind`` "stl") or a 3MF ("3mf"), as the end of a sentence
    starting with the file name; None if it looks like one (the reader then parses it)."""
    return _stl_problem(data) if kind == "stl" else _3mf_problem(data)


#: Most bytes the entries of a 3MF may inflate to, read from the ZIP directory before any is
#: inflated (Python's zipfile never inflates an entry past its declared size). A 3MF of a
#: whole Ultimaker plate of moulds is tens of MB; a ZIP bomb is gigabytes.
MAX_3MF_INFLATED_BYTES = 512 << 20

#: Bytes a text file may hold (no control characters but whitespace).
_TEXT_BYTES = bytes(range(32, 256)) + b"\t\n\r\f\v"


def text(data: bytes) -> str | None:
    """``data`` as text -- no control characters but whitespace; UTF-8, else Latin-1 (an ASCII
    STL whose name has an accent) -- or None."""
    if data.translate(None, _TEXT_BYTES):
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def is_binary_stl(data: bytes) -> bool:
    from moldgen.files import stl

    n = stl.declared_triangles(data)
    return n is not None and len(data) == stl.HEADER_BYTES + stl.RECORD.itemsize * n


def _first_line(txt: str) -> str:
    line = txt.strip().splitlines()[0] if txt.strip() else ""
    return line[:40] + ("..." if len(line) > 40 else "")


def _stl_problem(data: bytes) -> str | None:
    from moldgen.files import stl

    n = stl.declared_triangles(data)
    want = None if n is None else stl.HEADER_BYTES + stl.RECORD.itemsize * n
    if want == len(data):  # a binary STL: the size matches the count in its header
        return None if n else "is a binary STL with no triangles"
    txt = text(data)
    if txt is not None and txt.lstrip()[:5].lower() == "solid":
        low = txt.lower()
        if "facet" not in low or "vertex" not in low:
            return "is an ASCII STL without triangles (no 'facet' / 'vertex' lines)"
        return None
    if txt is not None:
        return (f"is a text file, not an STL (an ASCII STL starts with 'solid'; this one starts "
                f"with '{_first_line(txt)}')")
    if n is None:
        return (f"is not an STL: {len(data)} bytes, shorter than the 84-byte header of a binary "
                "STL, and not ASCII text")
    return (f"is not an STL: not ASCII text, and as a binary STL its header declares {n:,} "
            f"triangles ({want:,} bytes) but the file has {len(data):,} bytes (truncated, or not "
            "an STL)")


def _3mf_problem(data: bytes) -> str | None:
    import zipfile
    import zlib

    # what a damaged archive raises: a bad deflate stream is zlib.error, an encrypted entry
    # RuntimeError, a bad header struct.error (a ValueError) or BadZipFile
    _ZIP_ERRORS = (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError,
                   NotImplementedError, RuntimeError, zlib.error, MemoryError)

    if not data.startswith(b"PK"):
        txt = text(data)
        if txt is not None:
            return (f"is a text file, not a 3MF (a 3MF is a ZIP package; this one starts with "
                    f"'{_first_line(txt)}')")
        return "is not a 3MF: not a ZIP archive (a 3MF is a ZIP package)"
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            names = z.namelist()
            inflated = sum(i.file_size for i in z.infolist())
            if inflated > MAX_3MF_INFLATED_BYTES:  # before inflating anything (a ZIP bomb)
                return (f"is a ZIP archive that would inflate to {inflated:,} bytes, more than "
                        f"the {MAX_3MF_INFLATED_BYTES:,} a 3MF may hold here (refused unread)")
            bad = z.testzip()
    except _ZIP_ERRORS as exc:
        return f"is not a readable ZIP archive (a 3MF is one): {exc}"
    if bad is not None:
        return f"is a damaged ZIP archive: the entry '{bad}' fails its CRC check"
    models = sorted((n for n in names if n.lower().endswith(".model")),
                    key=lambda n: n.lower() != "3d/3dmodel.model")  # the usual root part first
    if not models:
        held = ", ".join(names[:3]) + (", ..." if len(names) > 3 else "") or "nothing"
        return (f"is a ZIP archive but not a 3MF: it has no 3D model part ("
                f"3D/3dmodel.model); it holds {held}")
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            xml = z.read(models[0])
    except _ZIP_ERRORS as exc:
        return f"is not a readable ZIP archive (a 3MF is one): {exc}"
    return _model_problem(models[0], xml)


class _Doctype(Exception):
    """A model part with a document type declaration (where entities are declared)."""


def _model_problem(part: str, xml: bytes) -> str | None:
    """A 3MF model part that is not well-formed XML, has no triangles, or places nothing."""
    import pyexpat

    seen = {"object": 0, "triangle": 0, "item": 0}

    def start(tag: str, attrs: dict) -> None:
        local = tag.rsplit(" ", 1)[-1]
        if local in seen:
            seen[local] += 1

    def doctype(*args) -> None:
        raise _Doctype()

    parser = pyexpat.ParserCreate(namespace_separator=" ")
    parser.StartElementHandler = start
    parser.StartDoctypeDeclHandler = doctype  # entities (billion laughs, XXE) never reached
    try:
        parser.Parse(xml, True)
    except pyexpat.ExpatError as exc:
        return f"is a 3MF whose model part {part} is not well-formed XML ({exc})"
    except LookupError as exc:  # <?xml ... encoding="U-F-8"?>: expat looks the codec up
        return f"is a 3MF whose model part {part} declares an unknown encoding ({exc})"
    except _Doctype:
        return (f"is a 3MF whose model part {part} declares a DTD (<!DOCTYPE>), which 3MF "
                "(an OPC package) does not allow; refused before any entity is expanded")
    if not seen["triangle"]:
        return f"is a 3MF without triangles: its model part {part} holds no mesh"
    if not seen["item"]:
        return f"is a 3MF that places nothing: the build of {part} has no items"
    return None
