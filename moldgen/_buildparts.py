"""The part builders of the build pipeline (:mod:`moldgen.build`): the CSG of each part the design
has (top and bottom mould, port pin, assistor, fins, coupon mould), and every check on its mesh --
in memory and after the binary STL round trip a slicer makes -- as a checked
:class:`~moldgen.result.PartResult` with its file bytes. The CAD kernel and the part geometry are
imported inside the builders, for the parts built.
"""

from __future__ import annotations

import io
import time
from typing import Any

from moldgen.files.parts import PART_KEYS, copies
from moldgen.result import PartResult


def finish(solid, part: str, t0: float, genus: int = 0, **fields: Any
           ) -> tuple[PartResult, dict[str, bytes]]:
    """Float32 arrays, STL bytes, and every check (in memory and after the STL round trip)."""
    from moldgen.files import checks
    from moldgen.files import export
    from moldgen.geometry import kernel as K

    key = PART_KEYS[part]
    v32, faces = K.float32_arrays(solid)
    checks.check_mesh(v32, faces, key, expected_genus=genus)
    data = export.stl_bytes(v32, faces)
    stats = checks.check_stl_roundtrip(io.BytesIO(data), key, expected_genus=genus)
    return (PartResult(name=part, vertices=v32, faces=faces, stats=stats,
                       build_s=time.perf_counter() - t0, **fields), {"stl": data})


def _mould(m, part: str, t0: float, genus: int = 0) -> tuple[PartResult, dict[str, bytes]]:
    """Checked mesh of a mould plus its cavity and cast volume (measured and analytic)."""
    return finish(m.solid, part, t0, genus=genus, cavity=m.cavity, cast_mm3=m.cast_mm3,
                 analytic_cast_mm3=m.analytic_cast_mm3)


def _build_top(spec, lay):
    from moldgen.geometry import moulds

    t0 = time.perf_counter()
    # genus 1: the pin's bore runs through the wall into the cavity
    return _mould(moulds.top_mould(spec, lay), "top", t0, genus=1)


def _build_bottom(spec, lay):
    """The bottom mould and, for a design with a sheet, the sheet's 1:1 cutting outline."""
    from moldgen.fabrication import outline
    from moldgen.geometry import nest

    t0 = time.perf_counter()
    m = nest.bottom_mould(spec, lay)
    plan = nest.sheet_plan(spec)
    extra = outline.outline_files(plan, spec.name) if plan is not None else {}
    res, data = finish(m.solid, "bottom", t0, cavity=m.cavity, cast_mm3=m.cast_mm3,
                       analytic_cast_mm3=m.analytic_cast_mm3,
                       info={"sheet_outline": outline.file_names(spec.name)} if extra else {})
    data["extra"] = extra
    return res, data


def _build_pin(spec, lay):
    from moldgen.geometry import inserts, moulds

    t0 = time.perf_counter()
    pin = inserts.port_pin(spec, lay.port, lay.port.s_mouth + moulds.top_wall(spec),
                           spec.mould_floor)
    return finish(pin.solid, "pin", t0, insert=pin.to_dict())


def _build_assistor(spec, lay):
    from moldgen.geometry import assistor
    from moldgen.geometry.assistor_profile import ASSISTOR_GRIP_MM, ASSISTOR_SQUEEZE_MM

    t0 = time.perf_counter()
    info = {"count": spec.assistor_count,
            "angles_deg": assistor.angles_deg(spec, lay.inlet_angle_deg),
            "slot_mm": assistor.slot(spec), "squeeze_mm": ASSISTOR_SQUEEZE_MM - spec.clearance,
            "grip_mm": ASSISTOR_GRIP_MM, "finger_length_mm": spec.finger_length,
            "width_mm": assistor.ASSISTOR_WIDTH_MM, "material": "PLA",
            "print": "flat on its side profile, no supports; one per file"}
    return finish(assistor.assistor(spec), "assistor", t0, info=info,
                  copies=copies(spec, "assistor"))


def _build_fins(spec, lay):
    from moldgen.geometry import fins

    t0 = time.perf_counter()
    info = {"count": spec.n_fins, "angles_deg": fins.angles_deg(spec, lay.inlet_angle_deg),
            **fins.dimensions(spec)}
    res, data = finish(fins.fin(spec), "fins", t0, genus=len(fins.key_holes(spec)), info=info,
                       copies=copies(spec, "fins"))
    data["svg"] = fins.svg(spec, lay.inlet_angle_deg).encode()
    return res, data


def _build_coupon(spec, lay):
    from moldgen.geometry import coupon

    t0 = time.perf_counter()
    return _mould(coupon.coupon_mould(spec), "coupon", t0)


BUILDERS = {"top": _build_top, "bottom": _build_bottom, "assistor": _build_assistor,
            "fins": _build_fins, "coupon": _build_coupon, "pin": _build_pin}
