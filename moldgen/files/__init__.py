"""File formats and what reads them: binary STL (:mod:`.stl`), 3MF (:mod:`.threemf`), the one
writer of every file (:mod:`.export`, atomic), part and format names (:mod:`.parts`), the mesh
checks (:mod:`.checks`), sniffing a file's format (:mod:`.fileformat`), ``moldgen check``
(:mod:`.filecheck`), the G-code scan (:mod:`.gcode`) and CuraEngine (:mod:`.slicer`).

Below the geometry (which runs the mesh checks on every CSG result): it imports only
:mod:`moldgen.constants` and :mod:`moldgen.errors` (pyproject.toml, ``[tool.importlinter]``).
"""
