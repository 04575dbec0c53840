"""A stand-in for ``moldgen.build.build_design`` used by the catalogue's orchestration tests.

It takes the real one's arguments (``spec, options, out=``), writes small deterministic files,
the two real preview pictures when asked, and a ``report.json`` of the real one's shape with its
manifest (``files``: name -> sha256), so tests of ids, skipping, failure isolation and crash
safety need no CSG. Importable by the catalogue's workers (multiprocessing passes ``sys.path``
on). Environment knobs (read in the worker):

* ``STANDIN_CALLS``: a file; each call appends the design id (counts builds across processes).
* ``STANDIN_FAIL_THETA``: raise for designs with this theta.
* ``STANDIN_CRASH_THETA``: ``os._exit`` the worker process for this theta (a hard crash).
* ``STANDIN_KILL_THETA``: SIGKILL the worker process for this theta (as the OOM killer would).
* ``STANDIN_SLEEP``: seconds to sleep per design (so a test can kill a run part-way).
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from pathlib import Path

import moldgen
from moldgen.files.parts import PART_KEYS, normalize_formats, normalize_parts
from moldgen.result import BuildOptions


def build_design(spec, options: BuildOptions | None = None, *, out=None):
    options = options or BuildOptions()
    out = Path(out)
    did = spec.digest(moldgen.__version__)
    calls = os.environ.get("STANDIN_CALLS")
    if calls:
        with open(calls, "a") as fh:
            fh.write(did + "\n")
    if os.environ.get("STANDIN_FAIL_THETA") not in (None, "") and \
            float(os.environ["STANDIN_FAIL_THETA"]) == spec.theta:
        raise ValueError(f"stand-in failure at theta={spec.theta:g}")
    if os.environ.get("STANDIN_CRASH_THETA") not in (None, "") and \
            float(os.environ["STANDIN_CRASH_THETA"]) == spec.theta:
        os._exit(7)
    if os.environ.get("STANDIN_KILL_THETA") not in (None, "") and \
            float(os.environ["STANDIN_KILL_THETA"]) == spec.theta:
        import signal

        os.kill(os.getpid(), signal.SIGKILL)
    delay = float(os.environ.get("STANDIN_SLEEP") or 0)
    names = [PART_KEYS[p] for p in normalize_parts(options.parts, spec)]
    formats = normalize_formats(options.formats)
    files: dict[str, bytes] = {}
    report_parts = {}
    for i, name in enumerate(names):
        for fmt in formats:
            files[f"{name}.{fmt}"] = f"{name} {fmt} {did}\n".encode() * 200
            if delay:
                time.sleep(delay / (len(names) * len(formats)))
        data = files[f"{name}.{formats[0]}"]
        report_parts[name] = {"file": f"{name}.{formats[0]}", "triangles": 100 * (i + 1),
                              "volume_mm3": 1000.0 + i, "bbox_mm": [1, 1, 1],
                              "sha256": hashlib.sha256(data).hexdigest()}
    phi = 10.0 + 2.0 * spec.theta + 5 * spec.rin
    plate = {"phi_deg_thin": phi, "phi_deg_composite": 0.9 * phi,
             "tiers": {"thin": {"valid": True, "reasons": []},
                       "composite": {"valid": True, "reasons": []}},
             "r_mm": [spec.R * k / 10 for k in range(11)],
             "u_z_mm": [spec.R / 5 * (1 - (k / 10) ** 2) for k in range(11)]}
    # the report's shape: the as-built headline and the plate block (moldgen.prediction)
    prediction = {"phi_deg": 0.3 * phi, "dome_height_mm": spec.R / 5,
                  "cavity_volume_ml": spec.R / 2 + spec.theta, "plate": plate}
    preview = None
    if options.preview:
        from moldgen.fabrication import preview as pv

        pictures = pv.preview_files(spec, prediction=plate)
        files.update(pictures)
        preview = dict(zip(("layout", "profile"), pictures))
    for name, data in files.items():
        (out / name).write_bytes(data)
    report = {
        "spec": spec.to_dict(),
        "prediction": prediction,
        "channel": {"volume_ml": 3.5},
        "parts": report_parts,
        "silicone": {"top": {"volume_ml": 20.0, "mass_g": 21.4},
                     "bottom": {"volume_ml": 5.0, "mass_g": 5.35}},
        "spec_digest": did,
        "tool_version": moldgen.__version__,
        "files": {name: hashlib.sha256(data).hexdigest() for name, data in files.items()},
        "up_to_date": False,
    }
    if preview is not None:
        report["preview"] = preview
    if options.verify:   # the real report's as-built block (shape only; made-up numbers)
        pts = [{"label": lab, "input_volume_ml": v, "pressure_kpa": p, "phi_deg": 0.5 * phi,
                "dome_height_mm": 1.0, "cavity_volume_ml": 2.0}
               for lab, v, p in (("4 mL", 4.0, 3.0), ("working", 30.0, 30.0))]
        report["as_built"] = {"model": "stand-in", "convex_face": "top", "points": pts,
                              "envelope": {"max_pressure_kpa": 30.0, "max_input_volume_ml": 30.0,
                                           "limited_by": "stand-in"}}
    (out / "report.json").write_text(json.dumps(report, indent=1))
    return report
