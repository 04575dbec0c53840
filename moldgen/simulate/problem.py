"""One run's problem and its path: :class:`_Problem` (the section, mesh, FE model, control mode
and Newton solver; a load step's solve and the syringe's volume constraint) and :class:`_Path`
(the continuation's state: solution, load, history, pressure peak and limit point, the
converged states for the stability scan).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from moldgen import constants as C
from moldgen.simulate.section import Section, SectionMesh
from moldgen.simulate.state import Step, input_volume, measure
from moldgen.simulate.stops import _leading_face, _limit_point


#: Newton convergence: residual below this fraction of the load's norm (and of the first
#: residual); 1e-8 is far below the 1e-3 accuracy the outputs are reported to.
SIM_NEWTON_RTOL = 1e-8


SIM_NEWTON_MAX_ITER = 25


@dataclass(frozen=True)
class _Problem:
    """What every load step needs: the section, its mesh and FE model, the control mode, the
    unloaded channel volume (mm^3) and the Newton solver."""

    sec: Section
    msh: SectionMesh
    model: object
    control: str
    vch0: float
    newton: Callable
    #: the mesh's boundary loops (for Step.outline), found once per run
    loops: tuple = ()

    def channel_volume(self, x: np.ndarray) -> float:
        return self.model.channel_volume(x[: self.model.nu])

    def step(self, x: np.ndarray, P: float, vch: float | None = None) -> Step:
        """The reported quantities at the state (x, P)."""
        vch = self.channel_volume(x) if vch is None else vch
        return measure(self.model, self.msh, self.sec, x, P, input_volume(P, vch, self.vch0),
                       vch, self.loops or None)

    def volume_constraint(self, vtarget_ml: float):
        """The isothermal syringe's constraint at the input volume ``vtarget_ml`` for newton:
        g(x, P, f) -> (value, d/du, d/dP), scaled by the target (f: the pressure load vector,
        dV_ch/du)."""
        vt = vtarget_ml * 1000.0
        model, vch0 = self.model, self.vch0

        def g(xx, PP, f):
            vch = model.channel_volume(xx[: model.nu])
            val = input_volume(PP, vch, vch0) - vt
            gu = np.concatenate([(C.ATMOSPHERE_KPA + PP) / C.ATMOSPHERE_KPA * f,
                                 np.zeros(model.np_)])
            return val / max(vt, 1.0), gu / max(vt, 1.0), vch / C.ATMOSPHERE_KPA / max(vt, 1.0)
        return g

    def solve(self, x: np.ndarray, P: float, load: float):
        """Newton from (x, P) to the load parameter ``load``: (x, P, iterations), or None if
        it does not converge to a finite state."""
        try:
            if self.control == "pressure":
                xn, Pn, it = self.newton(self.model, x, load, rtol=SIM_NEWTON_RTOL,
                                         max_iter=SIM_NEWTON_MAX_ITER)
            else:
                xn, Pn, it = self.newton(self.model, x, P, rtol=SIM_NEWTON_RTOL,
                                         max_iter=SIM_NEWTON_MAX_ITER,
                                         volume_target=self.volume_constraint(load))
            ok = np.all(np.isfinite(xn))
        except (RuntimeError, FloatingPointError, ValueError, np.linalg.LinAlgError):
            ok = False
        return (xn, Pn, it) if ok else None


@dataclass
class _Path:
    """The continuation's state as it advances: the solution (x, P), the load parameter lam
    (pressure in kPa or input volume in mL), the (P, V_ch) history, the pressure peak so far,
    and what is reported (steps, why it stopped, the limit point)."""

    x: np.ndarray
    vch0: float
    P: float = 0.0
    lam: float = 0.0
    steps: list = field(default_factory=list)
    stopped: str | None = None
    limit: dict | None = None
    peak: dict = field(default_factory=lambda: {"P": 0.0, "V": 0.0})
    hist: list = field(default_factory=list)
    prev: tuple | None = None   # the previous converged (x, P, lam), for the predictor
    snaps: list = field(default_factory=list)   # the snap-throughs passed (volume control)
    #: every converged state (bifurcation.PathState), for the stability scan
    states: list = field(default_factory=list)

    def predict(self, load: float) -> tuple[np.ndarray, float]:
        """Secant predictor along the path: (x, P) extrapolated linearly in the load
        parameter from the last two converged states (the last one alone at the start)."""
        if self.prev is None or self.lam <= self.prev[2]:
            return self.x, self.P
        xp, Pp, lp = self.prev
        a = (load - self.lam) / (self.lam - lp)
        return self.x + a * (self.x - xp), self.P + a * (self.P - Pp)

    def accept(self, prob: _Problem, xn: np.ndarray, Pn: float, load: float,
               step: Step | None = None) -> float:
        """Move to a converged state; record the history and the pressure peak (and, under
        volume control, the limit point once the pressure falls, and the pressure's minimum
        after it). Returns V_ch (mm^3)."""
        self.prev = (self.x, self.P, self.lam)
        self.x, self.P, self.lam = xn, Pn, load
        P = self.P
        vch = prob.channel_volume(self.x)
        self.hist.append((P, vch))
        V = input_volume(P, vch, self.vch0) / 1000.0
        step = prob.step(self.x, P, vch) if step is None else step
        from moldgen.simulate.bifurcation import PathState

        self.states.append(PathState(self.x, P, load, prob.control, V, step.phi_deg,
                                     step.dome_height_mm, step.cavity_volume_ml))
        if self.limit is None and P > self.peak["P"]:
            self.peak = {"P": P, "V": V, "face": _leading_face(step)}
        elif prob.control == "volume" and self.limit is None and P < self.peak["P"] * (1 - 1e-6):
            self.limit = _limit_point(self.hist, self.vch0, self.peak)
        if self.limit is not None:
            lp = self.limit
            if lp["minimum"] is None or P < lp["minimum"]["pressure_kpa"]:
                lp["minimum"] = {"pressure_kpa": P, "input_volume_ml": V}
                lp["rises_again"] = None
            elif P > lp["minimum"]["pressure_kpa"] * (1 + 1e-3) and lp["rises_again"] is None:
                lp["rises_again"] = {"from_pressure_kpa": lp["minimum"]["pressure_kpa"],
                                     "from_input_volume_ml": lp["minimum"]["input_volume_ml"],
                                     "note": "the pressure rises again past this minimum (the "
                                             "ballooning skin stiffens)"}
        return vch
