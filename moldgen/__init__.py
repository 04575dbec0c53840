"""moldgen: parametric moulds and analytic predictions for pneumatic soft doming actuators.

The science is Tang & Yin, *Design of Multifunctional Soft Doming Actuator for Soft Machines*.
Importing this package is cheap: numpy and the CAD kernel are imported only by the modules
that need them (``moldgen.model`` imports numpy; ``moldgen.geometry`` imports manifold3d).
"""

__version__ = "0.1.0"

from moldgen.errors import MoldgenError  # noqa: E402  (re-export)

__all__ = ["MoldgenError", "__version__"]
