"""Pure geometry builders for the moulds, assistors and fins (no file I/O).

Modules, in dependency order:

* :mod:`~moldgen.geometry.tessellation` -- segment counts and polygons from a chord tolerance
  (math/numpy only).
* :mod:`~moldgen.geometry.port` -- the sealed round tube port, its riser and tab: placement,
  validation and volume (numpy only).
* :mod:`~moldgen.geometry.layout` -- the spiral channel: centreline and validation;
  :mod:`~moldgen.geometry.channel_volume` -- the rib's cross-sections and the analytic channel
  volume; :mod:`~moldgen.geometry.sweep` -- the rib's swept mesh;
  :mod:`~moldgen.geometry.volumes` -- the cast layers' analytic silicone volumes (numpy only).
* :mod:`~moldgen.geometry.mould_common` -- what both moulds share: the part record, the layer's
  plan outline, its drafted cavity, the pry notches.
* :mod:`~moldgen.geometry.kernel` -- thin manifold3d helpers (explicit polygons, mesh import,
  status checked after every step).
* :mod:`~moldgen.geometry.moulds` (top mould), :mod:`~moldgen.geometry.nest` (bottom mould
  and bonding nest), :mod:`~moldgen.geometry.inserts` (the port pin),
  :mod:`~moldgen.geometry.assistor`, :mod:`~moldgen.geometry.fins` -- the parts, returned as
  ``manifold3d.Manifold``.

This ``__init__`` imports nothing, so ``layout`` can be used without the CAD kernel.

Coordinates: millimetres, z up, every part standing on z = 0 (the print bed) and centred on
the z axis. The top mould's cavity floor is at z = mould_floor, its fill level at
mould_floor + h_s, its brim HEADROOM_MM higher.

Layer: over :mod:`moldgen.files` (the mesh checks) and :mod:`moldgen.spec`; it imports no plate
model, no FE and no prediction (pyproject.toml, ``[tool.importlinter]``).
"""
