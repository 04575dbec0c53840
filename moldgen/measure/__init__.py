"""``moldgen measure``: the doming angle and the dome profile from a photo (issue 26).

An edge-on photo of the actuator with a printed ArUco marker (4x4_50) held in the plane of the
actuator's axis: the marker gives the scale and the homography of that plane; the actuator's
silhouette -- the convex face's meridian over the rim chord -- gives phi (the rim's rotation,
the FE's definition), which face is convex, the dome height and the profile, each with an
uncertainty from the data.

Modules, one role each (cv2 is imported by these only, never by ``moldgen --help``,
``predict`` or ``build``):

* :mod:`~moldgen.measure.image`   -- read a photo (and the cv2 import, with the extra's hint);
* :mod:`~moldgen.measure.marker`  -- find the marker, refine its corners, the plane homography;
* :mod:`~moldgen.measure.outline` -- segment the actuator, its sub-pixel outline in the plane;
* :mod:`~moldgen.measure.fit`     -- chord, rim faces, phi, dome, profile and uncertainties;
* :mod:`~moldgen.measure.compare` -- the design's predicted profile, RMS, overlay, two views;
* :mod:`~moldgen.measure.api`     -- photos + conditions -> results, the calibrate CSV;
* :mod:`~moldgen.measure.kit`     -- the photo kit: sheet (SVG/PDF), stand (STL), instructions.

Layer: beside design and calibrate (independent of both), above the build's fabrication,
the FE, the geometry and the spec (pyproject.toml, ``[tool.importlinter]``).
"""

from __future__ import annotations

from moldgen.errors import MoldgenError


class MeasureError(MoldgenError, ValueError):
    """A photo (or its condition) that cannot be measured: one line naming the problem."""
