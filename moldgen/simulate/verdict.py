"""The as-built verdict: which way the moulds as built dome, how far they can be driven, and the
state at the points a user works at -- from the section FE (:func:`moldgen.simulate.run.simulate`)
of the section the moulds and the construction make.

Points: ``"4 mL"`` (the paper's input volume; the calibrated strain profile's reference) and
``"working"`` (the design's working pressure, ``spec.working_pressure``, or the envelope's end
where the section cannot reach it). ``convex_face`` is the
face that bulges at the working point: "top" is the paper's doming (phi > 0).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

from moldgen import constants as C

#: The paper's reference input volume (Fig 2-3 DIC at 4 mL), mL.
REFERENCE_VOLUME_ML = C.SIM_PROFILE_VOLUME_ML
#: The envelope's strain limit: an actuator in use whose roof or floor stretches past 100 %
#: (engineering, on the face over a channel) is a ballooning skin, whatever the material could
#: still bear before it fails (the whole-curve fits run to ~1600 %): the verdict's run stops
#: there (or at the limit point, or the material's own range if that is shorter).
WORKING_SURFACE_STRETCH = C.SIM_MAX_SURFACE_STRETCH
#: The verdict's mesh, mm: the section FE's ladder (docs/benchmarks.md, "Section FE ... mesh
#: ladder", swimmer, the whole-curve material) puts h = 1.5 mm within 0.75 % of the finest
#: mesh on phi at 4 mL, 0.08 % on the channel volume and 4.4 % on the limit pressure, at
#: 0.4-0.7x the time of the default 1.0 mm -- with the whole sheet. With the default petal
#: sheet phi at 4 mL converges more slowly, from below: at 1.5 mm -5.3 % (swimmer), -2.4 %
#: (gripper), -0.4 % (adhesion) against 0.3 mm; 1.0 mm halves that at ~2x the time
#: (benchmarks/verdict_mesh.py, docs/benchmarks.md "Fourth session").
VERDICT_MESH_MM = 1.5
#: The verdict's mesh is coarsened until the section has at most this many elements: the
#: section FE's own bound (``SIM_MAX_ELEMENTS``, its memory; a finer mesh is refused).
VERDICT_MAX_ELEMENTS = C.SIM_MAX_ELEMENTS


def verdict_mesh(spec, h: float = VERDICT_MESH_MM) -> tuple[float, int | None]:
    """(the mesh size the verdict uses, the section's elements at ``h`` if it had to be
    coarsened for VERDICT_MAX_ELEMENTS, else None): coarser until within the bound or at the
    coarsest mesh allowed (``SIM_MESH_SIZE_RANGE_MM``; >= 2 elements across every channel
    keep a floor). Counting alone, no mesh made: ~1 ms for a template."""
    from moldgen.simulate.section import coarsen, section_from_spec

    hh, _, n0 = coarsen(section_from_spec(spec), h, VERDICT_MAX_ELEMENTS)
    return hh, (n0 if hh != h else None)


def _coarsened_note(h: float, used: float, n0: int | None) -> list[str]:
    if n0 is None:
        return []
    return [f"mesh coarsened from {h:g} to {used:.3g} mm: at {h:g} mm the section has {n0} "
            f"elements, past the verdict's bound of {VERDICT_MAX_ELEMENTS} (its memory); phi "
            "and the envelope are less accurate than the 1.5 mm ladder's figures"]


@dataclass(frozen=True)
class VerdictPoint:
    label: str
    input_volume_ml: float
    pressure_kpa: float
    phi_deg: float
    dome_height_mm: float
    cavity_volume_ml: float

    def to_dict(self) -> dict:
        return {"label": self.label, "input_volume_ml": self.input_volume_ml,
                "pressure_kpa": self.pressure_kpa, "phi_deg": self.phi_deg,
                "dome_height_mm": self.dome_height_mm,
                "cavity_volume_ml": self.cavity_volume_ml}

    def condition(self) -> dict:
        """Where the point is: its label, input volume and pressure (a headline's condition)."""
        return {"label": self.label, "input_volume_ml": self.input_volume_ml,
                "pressure_kpa": self.pressure_kpa}


@dataclass(frozen=True)
class Envelope:
    max_pressure_kpa: float
    max_input_volume_ml: float
    limited_by: str

    def to_dict(self) -> dict:
        return {"max_pressure_kpa": self.max_pressure_kpa,
                "max_input_volume_ml": self.max_input_volume_ml, "limited_by": self.limited_by}


@dataclass(frozen=True)
class AsBuilt:
    model: str
    convex_face: str
    envelope: Envelope
    points: tuple[VerdictPoint, ...]
    working_pressure_kpa: float
    material: str
    construction: str
    elapsed_s: float = 0.0
    notes: tuple[str, ...] = field(default=())
    #: the run's non-axisymmetric stability (Simulation.stability; issue 24): the envelope
    #: ends at its first critical point
    stability: dict | None = None
    #: the simulation the points come from (not in the JSON): its 4 mL step feeds the plate
    #: model's simulated misfit (moldgen.prediction), so one FE run serves both
    run: Any = field(default=None, repr=False, compare=False)
    working_reached: bool = True

    @property
    def reference(self) -> VerdictPoint:
        return self.point("4 mL")

    @property
    def working(self) -> VerdictPoint:
        return self.point("working")

    @property
    def bifurcation(self) -> dict | None:
        """The first critical point within the run (None: the dome stays stable to the
        envelope's end)."""
        if not self.envelope.limited_by.startswith("bifurcation"):
            return None
        return (self.stability or {}).get("first")

    @property
    def reference_is_dome(self) -> bool:
        """The 4 mL state is a stable axisymmetric dome (no bifurcation before it)."""
        b = self.bifurcation
        return b is None or b["input_volume_ml"] >= REFERENCE_VOLUME_ML

    def point(self, label: str) -> VerdictPoint:
        return next(p for p in self.points if p.label == label)

    @property
    def domes_as_annotated(self) -> bool:
        """Top face convex with phi > 0 at every point: the paper's doming."""
        return self.convex_face == "top" and all(p.phi_deg > 0 for p in self.points)

    def to_dict(self) -> dict:
        return {"model": self.model, "convex_face": self.convex_face,
                "envelope": self.envelope.to_dict(),
                "points": [p.to_dict() for p in self.points],
                "working_pressure_kpa": self.working_pressure_kpa, "material": self.material,
                "construction": self.construction, "elapsed_s": self.elapsed_s,
                "notes": list(self.notes), "stability": self.stability}


def _point(label: str, step) -> VerdictPoint:
    return VerdictPoint(label=label, input_volume_ml=step.input_volume_ml,
                        pressure_kpa=step.pressure_kpa, phi_deg=step.phi_deg,
                        dome_height_mm=step.dome_height_mm,
                        cavity_volume_ml=step.cavity_volume_ml)


def _limited_by(stopped: str | None) -> str:
    if not stopped:
        return "not limited up to the working pressure"
    return stopped.split(":")[0]


def _working_material(material):
    from moldgen.simulate.material import DEFAULT_MATERIAL, load_material

    full = load_material(DEFAULT_MATERIAL if material is None else material)
    return full, dataclasses.replace(full, max_stretch=min(full.max_stretch,
                                                           WORKING_SURFACE_STRETCH))


def reference_run(spec, *, material=None, h: float = VERDICT_MESH_MM, stability: bool = False):
    """The verdict's 4 mL leg alone (a :class:`moldgen.simulate.state.Simulation`): the same
    mesh, material and volume-controlled continuation as :func:`as_built`'s first leg, so the
    same 4 mL state (bitwise: the leg is deterministic and runs before any stability test),
    without the pressure leg -- ~0.11 s for the swimmer against ~1 s for the verdict.
    ``stability``: with the harmonic scan of its states (the 4 mL state's n = 1-4 tests, and
    the bisection to the first critical point if it is unstable: then the verdict's own, which
    stops there too)."""
    from moldgen.simulate.cache import simulate

    return simulate(spec, volumes=[REFERENCE_VOLUME_ML], material=_working_material(material)[1],
                    h=verdict_mesh(spec, h)[0], stability=stability)


def _reference_state(run):
    """The run's 4 mL state, or where it stopped short of it."""
    return run.step_at(input_volume_ml=REFERENCE_VOLUME_ML) or run.steps[-1]


def reference_point(spec, *, material=None, h: float = VERDICT_MESH_MM) -> VerdictPoint:
    """The 4 mL point of :func:`reference_run`, unchecked: it says nothing of whether that
    state is stable (the casting sheet's h_f sensitivity; :func:`reference_dome` does)."""
    return _point("4 mL", _reference_state(reference_run(spec, material=material, h=h)))


def reference_dome(spec, *, material=None, h: float = VERDICT_MESH_MM):
    """(the 4 mL state, the fold): :func:`reference_run` with its stability scan. The fold is
    the first critical point before 4 mL (``AsBuilt.bifurcation`` where
    ``reference_is_dome`` is False: the headline is then no dome), else None: the state is a
    stable dome, the prediction's headline (serve's, before the whole prediction arrives)."""
    run = reference_run(spec, material=material, h=h, stability=True)
    first = (run.stability or {}).get("first")
    fold = (first if first is not None and first["input_volume_ml"] < REFERENCE_VOLUME_ML
            else None)
    return _reference_state(run), fold


def reference_phi(spec, *, material=None, h: float = VERDICT_MESH_MM) -> float:
    """phi at the 4 mL reference point alone (:func:`reference_point`), deg."""
    return float(reference_point(spec, material=material, h=h).phi_deg)


def as_built(spec, *, material=None, working_pressure_kpa: float | None = None,
             h: float = VERDICT_MESH_MM,
             progress: Callable[[float], None] | None = None,
             stability: bool = True) -> AsBuilt:
    """The verdict of ``spec``'s moulds as built (see the module docstring); ``stability``
    False: no check against the non-axisymmetric harmonics (the envelope then ignores them)."""
    from moldgen.spec.construction import describe
    from moldgen.simulate.cache import simulate  # cached by spec digest + options

    t0 = time.perf_counter()
    if working_pressure_kpa is None:
        working_pressure_kpa = spec.working_pressure
    full, mat = _working_material(material)
    # one continuation: volume control to 4 mL, then pressure control to the working pressure
    h_used, n_fine = verdict_mesh(spec, h)
    run = simulate(spec, volumes=[REFERENCE_VOLUME_ML], then_pressures=[working_pressure_kpa],
                   material=mat, h=h_used, progress=progress, stability=stability,
                   stop_at_bifurcation=stability)
    points = []
    notes = _coarsened_note(h, h_used, n_fine)
    s4 = run.step_at(input_volume_ml=REFERENCE_VOLUME_ML)
    if s4 is None:
        notes.append(f"4 mL not reached: {run.stopped}")
        s4 = run.steps[-1]
    points.append(_point("4 mL", s4))
    last = run.steps[-1]
    if run.stopped:
        notes.append(f"working pressure {working_pressure_kpa:g} kPa not reached: the working "
                     f"point is the envelope's end ({run.stopped})")
    crit = _bifurcation(run, notes)
    points.append(_point("working", last) if crit is None else VerdictPoint(
        label="working", **{k: crit[k] for k in ("input_volume_ml", "pressure_kpa", "phi_deg",
                                                  "dome_height_mm", "cavity_volume_ml")}))
    if crit is not None:
        last = points[-1]
    phi = last.phi_deg if math.isfinite(last.phi_deg) else s4.phi_deg
    convex = "top" if phi > 0 else "bottom"
    if (s4.phi_deg > 0) != (phi > 0):
        notes.append(f"the doming direction changes between 4 mL (phi {s4.phi_deg:+.2f} deg) "
                     f"and the working point (phi {phi:+.2f} deg)")
    env = Envelope(max_pressure_kpa=max(s.pressure_kpa for s in run.steps),
                   max_input_volume_ml=max(s.input_volume_ml for s in run.steps),
                   limited_by=_limited_by(run.stopped))
    if crit is not None:
        env = Envelope(max_pressure_kpa=crit["pressure_kpa"],
                       max_input_volume_ml=crit["input_volume_ml"],
                       limited_by=f"bifurcation (n = {crit['n']})")
    notes.append(f"envelope to a face's {100 * (mat.max_stretch - 1):.0f} % surface strain "
                 "(a ballooning skin), the limit point, or the working pressure")
    if isinstance(material, str) and material.endswith(".toml"):
        notes.append(f"material from the file {material}")
    model = (f"section FE ({run.mesh['element']}, {run.mesh['dofs']} dofs, mesh "
             f"{run.mesh['size_mm']:g} mm), material {full.name}")
    return AsBuilt(model=model, convex_face=convex, envelope=env, points=tuple(points),
                   working_pressure_kpa=float(working_pressure_kpa), material=full.name,
                   construction=describe(spec), elapsed_s=time.perf_counter() - t0,
                   notes=tuple(notes), stability=run.stability, run=run,
                   working_reached=not run.stopped and crit is None)


def _bifurcation(run, notes: list) -> dict | None:
    """The run's first critical point (moldgen.simulate.bifurcation) if it lies within the run,
    else None; says so in ``notes``."""
    first = (run.stability or {}).get("first")
    if not first or first["input_volume_ml"] > run.steps[-1].input_volume_ml + 1e-12:
        return None
    notes.append(f"bifurcation (n = {first['n']}) at P = {first['pressure_kpa']:.3g} kPa, "
                 f"V_in = {first['input_volume_ml']:.3g} mL, phi = {first['phi_deg']:.3g} deg: "
                 "beyond it the axisymmetric (dome) state is unstable -- the envelope and the "
                 "working point end there")
    if first["input_volume_ml"] < REFERENCE_VOLUME_ML:
        notes.append(f"the {REFERENCE_VOLUME_ML:g} mL point lies beyond the bifurcation: its "
                     "axisymmetric state is not the shape the actuator takes")
    return first
