"""What a section run reports: :class:`Step` (one converged state: pressure, input volume, rim
angle, dome, surface strains, the deformed outline) and :class:`Simulation` (the run), and
measuring them from a solution (:func:`measure`; the isothermal syringe's input volume,
:func:`input_volume`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from moldgen import constants as C
from moldgen.simulate.material import Material
from moldgen.simulate.section import Section, SectionMesh


@dataclass(frozen=True)
class Step:
    pressure_kpa: float
    input_volume_ml: float
    phi_deg: float
    dome_height_mm: float
    cavity_volume_ml: float
    channel_volume_ml: float
    max_stretch: float
    strain_top: tuple[tuple[float, ...], tuple[float, ...]]
    strain_bottom: tuple[tuple[float, ...], tuple[float, ...]]
    #: The deformed section's boundary, for pictures (not in to_dict): one closed polyline
    #: per loop (outer contour, then the channels), each ((r...), (z...)) in mm.
    outline: tuple = field(default=(), repr=False, compare=False)
    #: The deformed bottom face as the dome profile (not in to_dict): ((r...), (u_z...)) in mm,
    #: inner edge to rim, u_z above the rim's bottom corner (the dome height's definition).
    bottom_profile: tuple = field(default=(), repr=False, compare=False)

    def to_dict(self) -> dict:
        return {"pressure_kpa": self.pressure_kpa, "input_volume_ml": self.input_volume_ml,
                "phi_deg": self.phi_deg, "dome_height_mm": self.dome_height_mm,
                "cavity_volume_ml": self.cavity_volume_ml,
                "channel_volume_ml": self.channel_volume_ml, "max_stretch": self.max_stretch,
                "strain_top": {"r_over_R": list(self.strain_top[0]),
                               "eps_rr": list(self.strain_top[1])},
                "strain_bottom": {"r_over_R": list(self.strain_bottom[0]),
                                  "eps_rr": list(self.strain_bottom[1])}}


@dataclass(frozen=True)
class Simulation:
    spec: object
    section: Section
    material: Material
    mesh: dict
    control: str
    steps: tuple[Step, ...]
    stopped: str | None
    limit_point: dict | None = None
    #: snap-throughs passed under volume control (see arclength._through_fold); empty if none
    snaps: tuple = ()
    elapsed_s: float = 0.0
    notes: tuple[str, ...] = field(default=())
    #: The unloaded section's boundary, as :attr:`Step.outline` (for pictures; not in to_dict).
    outline: tuple = field(default=(), repr=False, compare=False)
    #: non-axisymmetric stability along the run (moldgen.simulate.bifurcation.scan): the first
    #: critical point of each harmonic n (None: none within the run), or None if not checked
    stability: dict | None = None

    def to_dict(self) -> dict:
        return {"spec": self.spec.to_dict() if hasattr(self.spec, "to_dict") else None,
                "material": self.material.to_dict(), "section": self.section.to_dict(),
                "mesh": self.mesh, "control": self.control, "stopped": self.stopped,
                "limit_point": self.limit_point, "snaps": list(self.snaps),
                "stability": self.stability,
                "elapsed_s": self.elapsed_s,
                "notes": list(self.notes), "steps": [s.to_dict() for s in self.steps]}

    def step_at(self, *, pressure_kpa=None, input_volume_ml=None) -> Step | None:
        for s in self.steps:
            if pressure_kpa is not None and abs(s.pressure_kpa - pressure_kpa) < 1e-9:
                return s
            if input_volume_ml is not None and abs(s.input_volume_ml - input_volume_ml) < 1e-9:
                return s
        return None


def _surface_strain(X: np.ndarray, x: np.ndarray, nodes: np.ndarray, R: float):
    dX = np.diff(X[:, nodes], axis=1)
    dx = np.diff(x[:, nodes], axis=1)
    eps = np.linalg.norm(dx, axis=0) / np.linalg.norm(dX, axis=0) - 1.0
    rm = 0.5 * (X[0, nodes[:-1]] + X[0, nodes[1:]]) / R
    return tuple(float(v) for v in rm), tuple(float(v) for v in eps)


def boundary_loops(t: np.ndarray) -> list[np.ndarray]:
    """The node loops of a triangle mesh's boundary (edges in one triangle only), each in
    the triangles' orientation, the longest (the outer contour) first."""
    e = np.hstack([t[[0, 1]], t[[1, 2]], t[[2, 0]]]).T          # directed edges
    key = np.sort(e, axis=1)
    _, inv, count = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    nxt = {int(a): int(b) for a, b in e[count[inv.ravel()] == 1]}
    loops = []
    while nxt:
        start, loop = next(iter(nxt)), []
        node = start
        while node in nxt:
            loop.append(node)
            node = nxt.pop(node)
        loops.append(np.array(loop))
    return sorted(loops, key=len, reverse=True)


def outline(xd: np.ndarray, loops: Sequence[np.ndarray]) -> tuple:
    """((r...), (z...)) of every loop at the node positions ``xd`` (2, n)."""
    return tuple((tuple(float(v) for v in xd[0, lp]), tuple(float(v) for v in xd[1, lp]))
                 for lp in loops)


def measure(model, msh: SectionMesh, sec: Section, x: np.ndarray, pressure: float,
            v_in_mm3: float, vch_mm3: float, loops: Sequence[np.ndarray] | None = None) -> Step:
    u = x[: model.nu]
    X = model.mesh.p
    xd = X + model.nodal_displacement(u)
    rim = msh.rim_nodes
    d = xd[:, rim[-1]] - xd[:, rim[0]]
    phi = math.degrees(math.atan2(d[0], d[1]))
    b = msh.bottom_nodes
    zb = xd[1, b]
    rb = xd[0, b]
    dome = float(zb[0] - zb[-1])
    cav = float(np.sum(math.pi * np.diff(rb ** 2) * (0.5 * (zb[1:] + zb[:-1]) - zb[-1])))
    return Step(pressure_kpa=float(pressure), input_volume_ml=float(v_in_mm3) / 1000.0,
                phi_deg=phi, dome_height_mm=dome, cavity_volume_ml=cav / 1000.0,
                channel_volume_ml=float(vch_mm3) / 1000.0,
                max_stretch=model.max_stretch(x),
                strain_top=_surface_strain(X, xd, msh.top_nodes, sec.R),
                strain_bottom=_surface_strain(X, xd, msh.bottom_nodes, sec.R),
                outline=outline(xd, boundary_loops(msh.t) if loops is None else loops),
                bottom_profile=(tuple(float(v) for v in rb),
                                tuple(float(v - zb[-1]) for v in zb)))


def input_volume(P: float, vch: float, vch0: float) -> float:
    """Air (at atmospheric pressure) pushed in to hold the channel at gauge pressure P."""
    return (C.ATMOSPHERE_KPA + P) / C.ATMOSPHERE_KPA * vch - vch0
