"""Photos (and their conditions) in, measurements out: one :class:`Measurement` per photo, the
rows of the CSV ``moldgen calibrate actuator`` reads, the JSON.

Uncertainty of phi (and likewise of the dome height), from the data of each photo:

* **fit**: the rim-face line fits' standard errors (residual scatter, with the correlation
  length of neighbouring outline points), the mean of the two rims: sqrt(sL^2 + sR^2) / 2;
* **marker**: the spread of phi over :data:`MC_DRAWS` homographies from the marker's corners
  moved by their own standard error (marker.refine) -- the pixel size of the marker enters here;
* **perspective**: half the change of phi when the homography's projective terms are dropped
  (an affine map through the same corners): how much the answer leans on the perspective read
  off the small marker and carried over the actuator, which lens distortion also bends;
* **view**: the near-orthographic allowance at the camera distance (:data:`MIN_VIEW_DISTANCE_MM`
  unless the user states it), uniform;
* **rims**: half the disagreement of the two rims, |phi_L - phi_R| / 2 (what the photo's
  systematic errors -- distortion, an imperfect edge-on view, a rim not quite straight --
  do differently to the two sides);

combined in quadrature into a standard uncertainty u, and stated as the 95 % interval
+-k u with k = :data:`COVERAGE_K`.
"""

from __future__ import annotations

import csv
import io
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from moldgen.measure import MeasureError

#: Monte Carlo draws of the marker's corners.
MC_DRAWS = 16
#: The nearest camera distance allowed for (the kit's instruction: 40 cm or more, zoomed in).
#: The silhouette is not in the marker's plane: the rim's outline is where the lines of sight
#: graze it, nearer the camera than the axis plane by ~r^2/D, and the two rim corners, at
#: different radii, are magnified differently. On renders this biases phi by about
#: (R/D)^2 sin(2 phi)/2 rad (0.2 deg at R = 35 mm, D = 40 cm, phi = 45 deg; 0.36 deg at 30 cm),
#: which enters the uncertainty as a uniform allowance of that half-width.
MIN_VIEW_DISTANCE_MM = 400.0
#: Coverage factor of the stated interval (normal, 95 %).
COVERAGE_K = 2.0
LOAD_COLUMNS = ("pressure_kpa", "input_volume_ml")


@dataclass(frozen=True)
class Measurement:
    photo: str
    marker_id: int
    marker_px: float
    px_per_mm: float
    corner_sigma_px: float
    convex_face: str
    phi_deg: float
    phi_u_deg: float                   # standard uncertainty
    phi_left_deg: float
    phi_right_deg: float
    phi_parts_deg: dict                # fit, marker, rims (standard)
    dome_height_mm: float
    dome_u_mm: float
    dome_parts_mm: dict
    rim_thickness_mm: float
    profile_r_mm: tuple
    profile_z_mm: tuple                # signed as the dome: +up for the top face
    profile_u_mm: tuple                # per point: half the left-right difference (+ marker)
    chord_rms_mm: float
    condition: dict = field(default_factory=dict)
    outline_px: np.ndarray | None = field(default=None, repr=False, compare=False)
    geometry: object = field(default=None, repr=False, compare=False)
    plane: object = field(default=None, repr=False, compare=False)
    elapsed_s: float = 0.0

    @property
    def phi_interval(self) -> tuple[float, float]:
        return (self.phi_deg - COVERAGE_K * self.phi_u_deg,
                self.phi_deg + COVERAGE_K * self.phi_u_deg)

    def to_dict(self) -> dict:
        k = COVERAGE_K
        return {"photo": self.photo, "condition": self.condition,
                "marker": {"id": self.marker_id, "side_px": self.marker_px,
                           "px_per_mm": self.px_per_mm,
                           "corner_sigma_px": self.corner_sigma_px},
                "convex_face": self.convex_face,
                "phi_deg": self.phi_deg, "phi_u_deg": self.phi_u_deg,
                "phi_95_deg": [self.phi_deg - k * self.phi_u_deg,
                               self.phi_deg + k * self.phi_u_deg],
                "phi_left_deg": self.phi_left_deg, "phi_right_deg": self.phi_right_deg,
                "phi_u_parts_deg": self.phi_parts_deg,
                "dome_height_mm": self.dome_height_mm, "dome_u_mm": self.dome_u_mm,
                "dome_face": self.convex_face, "dome_u_parts_mm": self.dome_parts_mm,
                "rim_thickness_mm": self.rim_thickness_mm,
                "profile": {"r_mm": list(self.profile_r_mm), "z_mm": list(self.profile_z_mm),
                            "u_mm": list(self.profile_u_mm)},
                "chord_rms_mm": self.chord_rms_mm, "elapsed_s": self.elapsed_s}


def measure_photo(path: str | Path, marker_mm: float, *, seed: int = 0,
                  distance_mm: float = MIN_VIEW_DISTANCE_MM) -> Measurement:
    from moldgen.measure.fit import fit_outline
    from moldgen.measure.image import read_grey, smoothed
    from moldgen.measure.marker import find_plane
    from moldgen.measure.outline import find_outline

    t0 = time.perf_counter()
    src = str(path)
    if not (marker_mm > 0 and math.isfinite(marker_mm)):
        raise MeasureError(f"--marker-mm {marker_mm!r}: the marker's printed side in mm (> 0)")
    grey = read_grey(path)
    grey_s = smoothed(grey, 1.0)
    plane = find_plane(grey, grey_s, marker_mm, src)
    out = find_outline(grey_s, plane, src)
    pts = plane.to_plane(out.px)
    geo = fit_outline(pts, plane.px_per_mm, src)
    # the marker's share: the same outline through homographies of jittered corners
    rng = np.random.default_rng(seed)
    phis, domes, profs = [], [], []
    for H in plane.perturbed(rng, MC_DRAWS):
        try:
            g = fit_outline(plane.to_plane(out.px, H), plane.px_per_mm, src)
        except MeasureError:
            continue
        phis.append(g.phi_deg)
        domes.append(g.dome_height_mm)
        profs.append(0.5 * (g.profile_left_mm + g.profile_right_mm))
    # the plane's perspective, extrapolated from the marker over the actuator: lens distortion
    # bends the marker's edges, which a homography reads as perspective; half the change of
    # phi when the projective terms are dropped (an affine map through the same corners)
    try:
        g_aff = fit_outline(plane.to_plane(out.px, plane.affine()), plane.px_per_mm, src)
        persp_phi = 0.5 * abs(g_aff.phi_deg - geo.phi_deg)
        persp_dome = 0.5 * abs(g_aff.dome_height_mm - geo.dome_height_mm)
    except MeasureError:
        persp_phi = persp_dome = 0.0
    sd_phi_m = float(np.std(phis, ddof=1)) if len(phis) > 2 else 0.0
    sd_dome_m = float(np.std(domes, ddof=1)) if len(domes) > 2 else 0.0
    sd_prof_m = np.std(profs, axis=0, ddof=1) if len(profs) > 2 else 0.0
    L, R = geo.left, geo.right
    phi_l, phi_r = geo.sign * L.phi_lean_deg, geo.sign * R.phi_lean_deg
    parts = {"fit": 0.5 * math.hypot(L.sigma_deg, R.sigma_deg), "marker": sd_phi_m,
             "rims": 0.5 * abs(phi_l - phi_r), "perspective": persp_phi,
             "view": _view_allowance_deg(geo, distance_mm)}
    dparts = {"fit": geo.rise_sigma_mm, "marker": sd_dome_m,
              "rims": 0.5 * abs(geo.rise_left_mm - geo.rise_right_mm),
              "perspective": persp_dome,
              # the edge locator's own systematic (pixel phase, JPEG blocks) at each corner
              # and at the apex: the chord's residual, at least a quarter pixel
              "edge": max(2.0 * geo.chord_rms_mm, 0.25 / plane.px_per_mm)}
    prof = geo.sign * 0.5 * (geo.profile_left_mm + geo.profile_right_mm)
    prof_u = np.sqrt((0.5 * (geo.profile_left_mm - geo.profile_right_mm)) ** 2
                     + np.square(sd_prof_m))
    thick = 0.5 * sum(math.dist(r.chord_corner, r.face_corner) for r in (L, R))
    return Measurement(
        photo=src, marker_id=plane.marker_id, marker_px=plane.side_px,
        px_per_mm=plane.px_per_mm, corner_sigma_px=plane.corner_sigma_px,
        convex_face=geo.convex_face, phi_deg=geo.phi_deg,
        phi_u_deg=math.sqrt(sum(v * v for v in parts.values())), phi_left_deg=phi_l,
        phi_right_deg=phi_r, phi_parts_deg=parts, dome_height_mm=geo.dome_height_mm,
        dome_u_mm=math.sqrt(sum(v * v for v in dparts.values())), dome_parts_mm=dparts,
        rim_thickness_mm=thick, profile_r_mm=tuple(float(v) for v in geo.profile_r_mm),
        profile_z_mm=tuple(float(v) for v in prof), profile_u_mm=tuple(float(v) for v in prof_u),
        chord_rms_mm=geo.chord_rms_mm, outline_px=out.px, geometry=geo, plane=plane,
        elapsed_s=time.perf_counter() - t0)


def _view_allowance_deg(geo, distance_mm: float) -> float:
    R = 0.5 * abs(geo.right.face_corner[0] - geo.left.face_corner[0])
    half = (R / distance_mm) ** 2 * abs(math.sin(2 * math.radians(geo.phi_deg))) / 2
    return math.degrees(half) / math.sqrt(3.0)
