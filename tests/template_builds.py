"""The three templates built once per test session (with the one-plate files), for the
real-slicer and ``moldgen check`` tests: every file moldgen writes for the paper's designs."""

from __future__ import annotations

import functools
from pathlib import Path

TEMPLATES = ("swimmer", "adhesion", "gripper")


@functools.lru_cache(maxsize=None)
def build_templates(base: str) -> dict[str, tuple[Path, dict]]:
    """template -> (out_dir, report), built by moldgen.build.build_design with the plate."""
    from moldgen.build import build_design
    from moldgen.spec.designspec import load_template

    out = {}
    for name in TEMPLATES:
        out_dir = Path(base) / name
        out[name] = (out_dir, build_design(load_template(name), out=out_dir, plate=True).to_dict())
    return out


def part_meshes(report, out_dir):
    """(vertices, faces) of every part of a built design, read back from its files with trimesh:
    from the part's STL when the report names one, else from its object in the design's 3MF."""
    import numpy as np
    import trimesh

    out = Path(out_dir)
    meshes, scene = {}, None
    for key, entry in report["parts"].items():
        if entry["file"].lower().endswith(".stl"):
            m = trimesh.load_mesh(str(out / entry["file"]), file_type="stl", process=True)
        else:
            if scene is None:
                scene = trimesh.load_scene(str(out / report["3mf"]["file"]), file_type="3mf")
            m = scene.geometry.get(key) or scene.geometry[f"{key}_1"]
        meshes[key] = (np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces))
    return meshes


def written_files(builds, suffixes=(".stl", ".3mf")) -> list[Path]:
    return sorted(p for d, _ in builds.values() for p in d.iterdir()
                  if p.suffix.lower() in suffixes)
