"""The files of a design's built parts: their names, each part's STL (its header carrying the
as-built headline), the fins' outline, and the design's 3MF with every printed copy laid out on
the bed. From the parts the build made in memory (``moldgen.result.PartResult``); writes nothing.
"""

from __future__ import annotations

import dataclasses

from moldgen.files.parts import PART_KEYS, checked_3mf, object_names
from moldgen.spec.designspec import DesignSpec


def part_files(spec: DesignSpec, options, built: list, prediction) -> tuple:
    """``(parts with their file names, {file name: bytes}, the report's "3mf")`` of the built
    ``(PartResult, {"stl": bytes, "svg": bytes})`` pairs (``options``: the resolved
    ``BuildOptions``): each part's STL, the fins' outline, the design's 3MF; the STL headers and
    the 3MF's metadata carry ``prediction``'s as-built headline."""
    from moldgen.files import stl

    names = file_names(spec, options.parts, options.formats)
    parts = tuple(dataclasses.replace(p, file=names.get(p.key, names.get("3mf")),
                                      svg=names.get("fins_svg") if p.name == "fins" else None)
                  for p, _ in built)
    files: dict[str, bytes] = {}
    for p, data in built:
        if "stl" in options.formats:
            files[names[p.key]] = stl.with_header(data["stl"], prediction.stl_header())
        if "svg" in data:
            files[names["fins_svg"]] = data["svg"]
        files.update(data.get("extra", {}))  # e.g. the sheet's cutting outline (SVG, DXF)
    threemf = None
    if "3mf" in options.formats:
        files[names["3mf"]], objects = design_3mf(spec, parts, prediction.metadata())
        threemf = {"file": names["3mf"], "objects": objects, "unit": "millimeter"}
    return parts, files, threemf


def file_names(spec: DesignSpec, parts, formats) -> dict[str, str]:
    """Output file names of the parts and the design's 3MF (relative to the report)."""
    names = {}
    for p in parts:
        if "stl" in formats:
            names[PART_KEYS[p]] = f"{spec.name}-{PART_KEYS[p]}.stl"
        if p == "fins":
            names["fins_svg"] = f"{spec.name}-fins.svg"
    if "3mf" in formats:
        names["3mf"] = f"{spec.name}.3mf"
    return names


def design_3mf(spec: DesignSpec, parts: tuple, metadata=None) -> tuple[bytes, list[str]]:
    """The design's 3MF: every printed copy of every part (``moldgen.result.PartResult``) as a
    named object, laid out on the bed by the plate packer (:func:`.plate.arrange`): unrotated
    where they fit so, else with quarter turns about z baked into the objects' vertices (as the
    plate does). Parts that do not fit one bed even so still get their 3MF, objects in a row for
    the slicer to arrange; ``--plate`` is the option that guarantees a printable single plate."""
    import numpy as np

    from moldgen.fabrication.plate import PLATE_SPACING_MM, PlateError, arrange, transform

    objects = [(name, p) for p in parts for name in object_names(p.key, p.copies)]
    boxes = [(p.stats.bbox_min, p.stats.bbox_max) for _, p in objects]
    sizes = {str(i): (x1 - x0, y1 - y0) for i, ((x0, y0, _), (x1, y1, _)) in enumerate(boxes)}
    placed = []
    for rotate in (False, True):
        try:
            layout = arrange(sizes, rotate=rotate)
        except PlateError:
            continue
        for i, ((name, p), box) in enumerate(zip(objects, boxes)):
            m = np.asarray(transform(layout[str(i)], box), dtype=np.float64)
            m[2, 3] = 0.0  # the parts' own heights, as the unrotated objects keep them
            if layout[str(i)].rotated:
                v = (np.asarray(p.vertices, np.float64) @ m[:3, :3].T + m[:3, 3]).astype(
                    np.float32)
                placed.append((name, v, p.faces, (0.0, 0.0)))
            else:
                placed.append((name, p.vertices, p.faces, (m[0, 3], m[1, 3])))
        break
    else:
        x = 0.0
        for (name, p), ((x0, y0, _), (x1, _, _)) in zip(objects, boxes):
            placed.append((name, p.vertices, p.faces, (x - x0, -y0)))
            x += x1 - x0 + PLATE_SPACING_MM
    return (checked_3mf(placed, title=spec.name, metadata=metadata),
            [name for name, _ in objects])
