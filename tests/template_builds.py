"""The three templates built once per test session (with the one-plate files), for the
real-slicer and ``moldgen check`` tests: every file moldgen writes for the paper's designs."""

from __future__ import annotations

import functools
from pathlib import Path

TEMPLATES = ("swimmer", "adhesion", "gripper")


@functools.lru_cache(maxsize=None)
def build_templates(base: str) -> dict[str, tuple[Path, dict]]:
    """template -> (out_dir, report), built by moldgen.build.build_design (+ write_plate)."""
    from moldgen.build import build_design
    from moldgen.cli.options import template_path
    from moldgen.printprep import save_report, write_plate
    from moldgen.spec import load_toml, spec_from_mapping

    out = {}
    for name in TEMPLATES:
        spec = spec_from_mapping(load_toml(str(template_path(name))))
        out_dir = Path(base) / name
        report = build_design(spec, out_dir)
        write_plate(report, out_dir)
        save_report(report, out_dir)
        out[name] = (out_dir, report)
    return out


def written_files(builds, suffixes=(".stl", ".3mf")) -> list[Path]:
    return sorted(p for d, _ in builds.values() for p in d.iterdir()
                  if p.suffix.lower() in suffixes)
