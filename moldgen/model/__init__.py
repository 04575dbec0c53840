"""The doming model: axisymmetric linear Kirchhoff bilayer plate with a misfit eigen-moment.

Public API::

    from moldgen.model import predict, Prediction, predict_many
    p = predict(spec)                  # one DesignSpec, both models, closed form
    many = predict_many(R=..., rin=..., theta=...)   # numpy-vectorised over designs

Routes, all on the same plate problem:

- :mod:`moldgen.model.closed_form` -- exact closed form for piecewise-linear strain profiles
  (every profile moldgen knows is one); the route behind ``predict`` and ``predict_many``.
- :mod:`moldgen.model.quadrature` -- adaptive quadrature (scipy) for an arbitrary callable
  eps(r/R), with an error estimate.
- :mod:`moldgen.model.bvp` -- independent verification: the equilibrium boundary-value problem
  in (psi, r M_r, u_z, V) solved numerically (scipy ``solve_bvp``), used by the tests.

This package imports numpy only (scipy is imported by the two numerical routes), never the CAD
kernel.

Layer: beside :mod:`moldgen.simulate` and independent of it -- the plate models run no FE (a
simulated misfit profile is handed in by :mod:`moldgen.prediction`); over the geometry and the
spec, without the CAD kernel (pyproject.toml, ``[tool.importlinter]``).
"""

from moldgen.model.api import VALIDITY, Prediction, predict, predict_profile
from moldgen.model.vectorised import ManyPrediction, predict_many

__all__ = ["ManyPrediction", "Prediction", "VALIDITY", "predict", "predict_many",
           "predict_profile"]
