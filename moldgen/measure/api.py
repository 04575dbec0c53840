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
* **elevation**: the camera's height over the rim's plane, read off the chord's curvature
  (the rim circle's ellipse), leans the rim's silhouette out by ~tan(phi) e^2 / 2: a uniform
  allowance of twice that (the renders' worst case);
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
#: The chord's middle half may bow off a line by this RMS, px (edge noise is ~0.05 px; a
#: camera 1 deg above the rim's plane bows it by ~0.1 px at these scales): more, and the
#: outline is not an axisymmetric actuator seen edge-on.
CHORD_MAX_BOW_PX = 1.0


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
    chord_bow_px: float                # the chord's middle half off a line, RMS px
    elevation_deg: float               # the camera over the rim's plane (from the chord)
    condition: dict = field(default_factory=dict)
    outline_px: np.ndarray | None = field(default=None, repr=False, compare=False)
    geometry: object = field(default=None, repr=False, compare=False)
    plane: object = field(default=None, repr=False, compare=False)
    elapsed_s: float = 0.0

    @property
    def chord_straight(self) -> bool:
        """An axisymmetric actuator seen edge-on has a straight chord (the rim's circle)."""
        return self.chord_bow_px <= CHORD_MAX_BOW_PX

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
                "chord_rms_mm": self.chord_rms_mm, "chord_bow_px": self.chord_bow_px,
                "chord_straight": self.chord_straight,
                "camera_elevation_deg": self.elevation_deg, "elapsed_s": self.elapsed_s}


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
             "view": _view_allowance_deg(geo, distance_mm),
             "elevation": _elevation_allowance_deg(geo)}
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
        chord_rms_mm=geo.chord_rms_mm, chord_bow_px=geo.chord_bow_mm * plane.px_per_mm,
        elevation_deg=geo.elevation_deg,
        outline_px=out.px, geometry=geo, plane=plane,
        elapsed_s=time.perf_counter() - t0)


def _view_allowance_deg(geo, distance_mm: float) -> float:
    R = 0.5 * abs(geo.right.face_corner[0] - geo.left.face_corner[0])
    half = (R / distance_mm) ** 2 * abs(math.sin(2 * math.radians(geo.phi_deg))) / 2
    return math.degrees(half) / math.sqrt(3.0)


# --- several photos -------------------------------------------------------------------------
def read_conditions(path: str | Path) -> tuple[str, dict[str, float]]:
    """``photo,pressure_kpa`` or ``photo,input_volume_ml``: (column, photo -> value)."""
    label = f"conditions {path}"
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = [r for r in csv.reader(fh) if any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError) as exc:
        raise MeasureError(f"{label}: not a readable CSV file ({exc})") from None
    if not rows:
        raise MeasureError(f"{label}: empty (a header photo,pressure_kpa or "
                           "photo,input_volume_ml, then one row per photo)")
    head = [h.strip().lower() for h in rows[0]]
    if len(head) != 2 or head[0] != "photo" or head[1] not in LOAD_COLUMNS:
        raise MeasureError(f"{label}: header {','.join(head)!r}; expected photo,pressure_kpa "
                           "or photo,input_volume_ml")
    out: dict[str, float] = {}
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != 2:
            raise MeasureError(f"{label} line {i}: {len(row)} values, expected 2")
        try:
            v = float(row[1])
        except ValueError:
            raise MeasureError(f"{label} line {i}: {row[1].strip()!r} is not a number") from None
        if not (math.isfinite(v) and v >= 0):
            raise MeasureError(f"{label} line {i}: {head[1]} {v:g} must be finite and >= 0")
        out[row[0].strip()] = v
    return head[1], out


def condition_of(photo: str, table: dict[str, float]) -> float | None:
    """The photo's value: by the path as given, else by its file name."""
    if photo in table:
        return table[photo]
    name = Path(photo).name
    hits = [v for k, v in table.items() if Path(k).name == name]
    return hits[0] if len(hits) == 1 else None


@dataclass(frozen=True)
class Result:
    measurements: tuple[Measurement, ...]
    column: str | None                     # the load column (None: no conditions)
    rows: tuple[dict, ...]                 # one per condition (views averaged)
    views: tuple = ()                      # compare.ViewCheck per pair (--views 2)
    predictions: tuple = ()                # compare.Prediction per photo (--design)
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        return {"photos": [m.to_dict() for m in self.measurements], "rows": list(self.rows),
                "load_column": self.column, "views": [v.to_dict() for v in self.views],
                "predictions": [p.to_dict() for p in self.predictions],
                "notes": list(self.notes)}

    def csv_text(self) -> str:
        """The rows in the CSV ``moldgen calibrate actuator`` reads."""
        if self.column is None:
            raise MeasureError("--out needs the photos' conditions (--conditions photos.csv): "
                               "moldgen calibrate actuator reads phi against pressure_kpa or "
                               "input_volume_ml")
        cols = [self.column, "phi_deg"]
        if all("dome_height_mm" in r for r in self.rows):
            cols.append("dome_height_mm")
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        for r in sorted(self.rows, key=lambda r: r[self.column]):
            w.writerow([repr(float(r[c])) for c in cols])
        return buf.getvalue()


def measure_all(photos, marker_mm: float, *, conditions: str | Path | None = None,
                views: int = 1, design=None, material=None, h: float = 1.5,
                distance_mm: float = MIN_VIEW_DISTANCE_MM, log=None) -> Result:
    """Measure every photo (conditions checked first, so a missing one costs nothing)."""
    from moldgen.measure.compare import compare_views, predict

    photos = [str(p) for p in photos]
    if not photos:
        raise MeasureError("no photo given")
    if views not in (1, 2):
        raise MeasureError(f"--views {views}: 1 or 2")
    if views == 2 and len(photos) % 2:
        raise MeasureError(f"--views 2 takes the photos in pairs (view A, view B a quarter "
                           f"turn later, at one condition): {len(photos)} photos given")
    column, table = (None, {})
    if conditions is not None:
        column, table = read_conditions(conditions)
        for p in photos:
            if condition_of(p, table) is None:
                raise MeasureError(f"photo {p}: no condition for it in {conditions} (a row "
                                   f"'{Path(p).name},<{column}>')")
    ms, notes = [], []
    for i, p in enumerate(photos):
        m = measure_photo(p, marker_mm, seed=i, distance_mm=distance_mm)
        if column is not None:
            m = _with_condition(m, {column: condition_of(p, table)})
        if not m.chord_straight:
            notes.append(f"{p}: the chord bows {m.chord_bow_px:.1f} px RMS off a line (more "
                         f"than {CHORD_MAX_BOW_PX:g}): not an axisymmetric actuator seen "
                         "edge-on (tilted camera, or a non-axisymmetric shape)")
        if log:
            log(f"{p}: phi {m.phi_deg:+.2f} +- {COVERAGE_K * m.phi_u_deg:.2f} deg (95 %), "
                f"{m.convex_face} face convex, dome {m.dome_height_mm:+.2f} mm "
                f"({m.elapsed_s:.1f} s)")
        ms.append(m)
    groups = [ms[i:i + views] for i in range(0, len(ms), views)]
    checks = tuple(compare_views(*g) for g in groups) if views == 2 else ()
    if views == 2 and column is not None:
        for g in groups:
            if g[0].condition != g[1].condition:
                raise MeasureError(f"--views 2: {g[0].photo} and {g[1].photo} are a pair but "
                                   f"their conditions differ ({g[0].condition} and "
                                   f"{g[1].condition})")
    rows = []
    for g in groups:
        row = {"photos": [m.photo for m in g],
               "phi_deg": float(np.mean([m.phi_deg for m in g])),
               "phi_u_deg": float(np.sqrt(np.mean([m.phi_u_deg ** 2 for m in g]))),
               "convex_face": g[0].convex_face,
               "dome_height_mm_visible_face": float(np.mean([m.dome_height_mm for m in g]))}
        if column is not None:
            row[column] = g[0].condition[column]
        # the FE's dome height is the bottom face's: the photo shows it when it is convex
        if all(m.convex_face == "bottom" for m in g):
            row["dome_height_mm"] = row["dome_height_mm_visible_face"]
        rows.append(row)
    if column is not None and len({r[column] for r in rows}) != len(rows):
        raise MeasureError(f"two photos (or pairs) share a {column}: one row per condition "
                           "(--views 2 for two views of one condition)")
    if any("dome_height_mm" not in r for r in rows):
        notes.append("dome_height_mm is not written: with the top face convex the photo shows "
                     "the top face's rise, while moldgen's dome height is the bottom face's, "
                     "hidden behind the rim (the JSON has the visible face's rise)")
    preds = ()
    if design is not None:
        preds = tuple(predict(design, m, material=material, h=h) for m in ms)
    return Result(measurements=tuple(ms), column=column, rows=tuple(rows), views=checks,
                  predictions=preds, notes=tuple(notes))


def _with_condition(m: Measurement, cond: dict) -> Measurement:
    import dataclasses

    return dataclasses.replace(m, condition=cond)


def _elevation_allowance_deg(geo) -> float:
    """Seen from an elevation e over the rim's plane, the rim face's silhouette leans out by
    ~tan(phi) e^2 / 2 (the cone's grazing generator, second order in e); on renders up to twice
    that: a uniform allowance of half-width tan|phi| e^2, e from the chord's curvature."""
    e = math.radians(geo.elevation_deg)
    half = abs(math.tan(math.radians(min(abs(geo.phi_deg), 85.0)))) * e * e
    return math.degrees(half) / math.sqrt(3.0)
