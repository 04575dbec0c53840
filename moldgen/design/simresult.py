"""The records of design by simulation (:mod:`.simdesign`): the load the target is met at, one
FE evaluation, and the search's result with its JSON object (``moldgen design --by simulate
--json``)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from moldgen.design.simparams import PARAMETERS, current_value
from moldgen.spec.designspec import DesignSpec


@dataclass(frozen=True)
class Load:
    """The load the target is met at: ``kind`` "volume" (mL) or "pressure" (kPa)."""

    kind: str
    value: float

    @property
    def label(self) -> str:
        return f"{self.value:g} mL" if self.kind == "volume" else f"{self.value:g} kPa"

    def kwargs(self) -> dict:
        return {"volumes": [self.value]} if self.kind == "volume" else {"pressures": [self.value]}


@dataclass(frozen=True)
class Evaluation:
    """One FE run: parameter value, mesh, phi at the load (None: not reached) and why not."""

    parameter: str
    x: float
    h: float
    phi_deg: float | None
    pressure_kpa: float | None
    input_volume_ml: float | None
    limit: str | None
    elapsed_s: float

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class SimDesignResult:
    spec: DesignSpec
    target: float
    load: Load
    achieved: float               # default mesh, at the reported design
    pressure_kpa: float
    input_volume_ml: float
    parameter: str                # the parameter that met the target
    sensitivity: float            # d phi / d parameter at the solution (per its unit)
    sensitivity_mesh_mm: float
    dphi_dtheta: float            # d phi / d theta, deg per deg
    free: tuple[str, ...]
    mesh_mm: float
    coarse_mesh_mm: float
    material: str
    evaluations: tuple[Evaluation, ...]
    envelope: dict | None
    elapsed_s: float
    notes: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict:
        field_, unit, _ = PARAMETERS[self.parameter]
        return {"by": "simulate", "target_kind": "angle", "target": self.target, "unit": "deg",
                "at": {"kind": self.load.kind, "value": self.load.value,
                       "unit": "mL" if self.load.kind == "volume" else "kPa"},
                "achieved": self.achieved, "error": self.achieved - self.target,
                "pressure_kpa": self.pressure_kpa, "input_volume_ml": self.input_volume_ml,
                "parameter": self.parameter, "parameter_field": field_,
                "value": current_value(self.spec, self.parameter),
                "sensitivity": {"per": unit, "value": self.sensitivity,
                                "mesh_mm": self.sensitivity_mesh_mm},
                "sensitivity_per_deg_theta": self.dphi_dtheta,
                "free": list(self.free), "theta": self.spec.theta, "h_f": self.spec.h_f,
                "h_c": self.spec.h_c, "mesh_mm": self.mesh_mm,
                "coarse_mesh_mm": self.coarse_mesh_mm, "material": self.material,
                "fe_runs": len(self.evaluations),
                "evaluations": [e.to_dict() for e in self.evaluations],
                "as_built": self.envelope, "elapsed_s": self.elapsed_s,
                "notes": list(self.notes), "spec": self.spec.to_dict()}
