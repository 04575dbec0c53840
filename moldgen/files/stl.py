"""Binary STL with numpy only: write an indexed mesh, read the bytes back, weld like a slicer.

A binary STL is an 80-byte header, a little-endian uint32 triangle count and one 50-byte record
per triangle (normal, three vertices as float32, a 2-byte attribute). It stores a triangle soup:
a slicer rebuilds the connectivity by merging vertices with identical coordinates, so two points
that round to the same float32 become one vertex and the triangles between them degenerate.
:func:`weld` does exactly that merge -- equal float32 values, nothing within a tolerance -- so
the mesh the build checks after :func:`read_binary` is the one a slicer sees.

Importing this module costs numpy only.
"""

from __future__ import annotations

import numpy as np

#: Header of every STL moldgen writes (80 bytes, must not start with "solid").
HEADER = b"moldgen binary STL, units: mm"

#: One triangle record of a binary STL.
RECORD = np.dtype([("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("attr", "<u2")])
HEADER_BYTES = 84  # 80-byte header + uint32 count


class STLFormatError(ValueError):
    """Bytes that are not a complete binary STL (the message says what is wrong)."""


def to_bytes(vertices: np.ndarray, faces: np.ndarray) -> bytes:
    """Binary STL (little-endian float32) of an indexed mesh; normals from the winding."""
    v = np.asarray(vertices, dtype=np.float32)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    tri = v[f]  # (m, 3, 3) float32: what the file holds
    t64 = tri.astype(np.float64)
    nrm = np.cross(t64[:, 1] - t64[:, 0], t64[:, 2] - t64[:, 0])
    length = np.linalg.norm(nrm, axis=1, keepdims=True)
    nrm = np.divide(nrm, length, out=np.zeros_like(nrm), where=length > 0)
    rec = np.zeros(len(f), dtype=RECORD)
    rec["n"] = nrm
    rec["v"] = tri
    return HEADER.ljust(80, b" ") + np.uint32(len(f)).tobytes() + rec.tobytes()


def header(text: str) -> bytes:
    """An 80-byte binary STL header of ASCII ``text`` (cut to 80; never starting with
    "solid", which readers take for an ASCII STL)."""
    raw = text.encode("ascii", "replace")[:80]
    if raw.lower().startswith(b"solid"):
        raw = (b"_" + raw)[:80]
    return raw.ljust(80, b" ")


def with_header(data: bytes, text: str) -> bytes:
    """``data`` (a binary STL) with its header replaced by :func:`header` of ``text``."""
    return header(text) + data[80:]


def declared_triangles(data: bytes) -> int | None:
    """The triangle count in a binary STL header (None when shorter than the header)."""
    if len(data) < HEADER_BYTES:
        return None
    return int(np.frombuffer(data, dtype="<u4", count=1, offset=80)[0])


def read_binary(data: bytes) -> np.ndarray:
    """The (m, 3, 3) float32 triangles of a binary STL; STLFormatError unless the byte count is
    exactly 84 + 50 m for the m the header declares."""
    m = declared_triangles(data)
    if m is None:
        raise STLFormatError(f"{len(data)} bytes: shorter than the {HEADER_BYTES}-byte header "
                             "of a binary STL")
    want = HEADER_BYTES + RECORD.itemsize * m
    if len(data) != want:
        what = "truncated" if len(data) < want else f"{len(data) - want} bytes too long"
        raise STLFormatError(f"binary STL header declares {m} triangles ({want} bytes) but the "
                             f"data has {len(data)} bytes ({what})")
    rec = np.frombuffer(data, dtype=RECORD, count=m, offset=HEADER_BYTES)
    return np.array(rec["v"], dtype=np.float32)


def weld(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, faces) from a triangle soup, merging corners with equal float32 coordinates.

    Equality is by value (``-0.0 == 0.0``), not within a tolerance: the merge every STL reader
    does. Vertices come out in lexicographic order; faces keep the file's order and winding.
    """
    corners = np.asarray(triangles, dtype=np.float32).reshape(-1, 3) + np.float32(0.0)  # -0 -> 0
    if len(corners) == 0:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int64)
    order = np.lexsort((corners[:, 2], corners[:, 1], corners[:, 0]))
    s = corners[order]
    new = np.empty(len(s), dtype=bool)
    new[0] = True
    np.any(s[1:] != s[:-1], axis=1, out=new[1:])
    ids = np.cumsum(new) - 1
    inverse = np.empty(len(s), dtype=np.int64)
    inverse[order] = ids
    return s[new], inverse.reshape(-1, 3)


def read_welded(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """:func:`read_binary` then :func:`weld`: the indexed mesh a slicer builds from the bytes."""
    return weld(read_binary(data))
