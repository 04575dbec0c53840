"""Channel-resolved hyperelastic FE of the moulded actuator (``moldgen simulate``).

Layer: beside :mod:`moldgen.model` and independent of it; over the geometry (the channel's
layout), the file formats (its output files) and the spec, without the CAD kernel
(pyproject.toml, ``[tool.importlinter]``).
"""
