"""The measured profile against the design's prediction, the overlay picture, two views.

Prediction: the section FE of the design as built (moldgen.simulate, through its cache) at the
photo's condition; the face that the photo shows (the convex one) is read off the deformed
outline of the FE's mesh (``Step.outline``: the same boundary nodes as the unloaded outline
``Simulation.outline``, whose top face is at the largest z and bottom face at the smallest).
Its profile is the face's height above its own rim corner against the deformed radius, as the
photo's (moldgen.measure.fit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from moldgen.measure import MeasureError

#: Two views differ (the actuator has left the axisymmetric dome) when phi or the dome height
#: differ by more than this many standard uncertainties of their difference (95 %).
VIEWS_K = 2.0


@dataclass(frozen=True)
class Prediction:
    condition: dict
    face: str
    r_mm: np.ndarray
    z_mm: np.ndarray
    phi_deg: float
    dome_height_mm: float
    rms_mm: float            # against the measured profile, over the radii both cover
    points: int
    #: the FE section's edge-on silhouette measured as a photo is (``silhouette``): phi and
    #: the visible face's rise as the photo defines them -- the like-for-like comparison
    phi_silhouette_deg: float = math.nan
    rise_silhouette_mm: float = math.nan

    def to_dict(self) -> dict:
        return {"condition": self.condition, "face": self.face, "phi_deg": self.phi_deg,
                "phi_silhouette_deg": self.phi_silhouette_deg,
                "dome_height_mm": self.dome_height_mm,
                "visible_face_rise_mm": self.rise_silhouette_mm,
                "profile_rms_mm": self.rms_mm,
                "compared_points": self.points,
                "profile": {"r_mm": [float(v) for v in self.r_mm],
                            "z_mm": [float(v) for v in self.z_mm]}}


def face_profile(sim, step, face: str) -> tuple[np.ndarray, np.ndarray]:
    """(r, z - z_rim) of the design's top or bottom face at ``step`` (deformed, mm)."""
    r0, z0 = (np.asarray(v) for v in sim.outline[0])
    r1, z1 = (np.asarray(v) for v in step.outline[0])
    zf = z0.max() if face == "top" else z0.min()
    sel = np.nonzero(np.isclose(z0, zf, atol=1e-9))[0]
    order = sel[np.argsort(r0[sel])]
    r, z = r1[order], z1[order]
    return r, z - z[-1]


def predict(spec, measurement, *, material=None, h: float = 1.5) -> Prediction:
    """The FE's profile of the photo's convex face at its condition, and the RMS distance."""
    from moldgen.simulate.cache import simulate

    cond = measurement.condition
    if not cond:
        raise MeasureError(f"{measurement.photo}: --design needs the photo's condition "
                           "(--conditions photos.csv with pressure_kpa or input_volume_ml)")
    (key, value), = cond.items()
    kw = {"pressures": [value]} if key == "pressure_kpa" else {"volumes": [value]}
    sim = simulate(spec, material=material, h=h, **kw)
    if not sim.steps:
        raise MeasureError(f"{measurement.photo}: the design's FE does not reach {key} "
                           f"{value:g} ({sim.stopped})")
    st = sim.steps[-1]
    if abs(getattr(st, key) - value) > 1e-6 * max(1.0, abs(value)):
        raise MeasureError(f"{measurement.photo}: the design's FE stops before {key} "
                           f"{value:g} ({sim.stopped})")
    r, z = face_profile(sim, st, measurement.convex_face)
    try:
        sil = silhouette_geometry(st.outline[0])
        phi_sil, rise_sil = sil.phi_deg, sil.dome_height_mm
    except MeasureError:
        phi_sil = rise_sil = math.nan
    rm, zm = np.asarray(measurement.profile_r_mm), np.asarray(measurement.profile_z_mm)
    rmax = min(rm[-1], r[-1])
    sel = rm <= rmax + 1e-9
    zp = np.interp(rm[sel], r, z)
    rms = float(np.sqrt(np.mean((zp - zm[sel]) ** 2))) if sel.any() else math.nan
    return Prediction(condition=dict(cond), face=measurement.convex_face, r_mm=r, z_mm=z,
                      phi_deg=float(st.phi_deg), dome_height_mm=float(st.dome_height_mm),
                      rms_mm=rms, points=int(sel.sum()), phi_silhouette_deg=phi_sil,
                      rise_silhouette_mm=rise_sil)


#: Sampling of the FE's silhouette, mm.
SILHOUETTE_STEP_MM = 0.02


def silhouette_outline(loop, step: float = SILHOUETTE_STEP_MM) -> np.ndarray:
    """The orthographic edge-on silhouette of the solid of revolution of an FE outline loop
    ((r...), (z...)): at each x, from the lowest to the highest z of the section at r >= |x|.
    A closed polygon (x, z), counter-clockwise."""
    r, z = (np.asarray(v, dtype=float) for v in loop)
    # densify the loop so the envelopes see every edge
    pr, pz = [], []
    for i in range(len(r)):
        j = (i + 1) % len(r)
        n = max(1, int(math.ceil(math.hypot(r[j] - r[i], z[j] - z[i]) / (step / 2))))
        t = np.arange(n) / n
        pr.append(r[i] + t * (r[j] - r[i]))
        pz.append(z[i] + t * (z[j] - z[i]))
    pr, pz = np.concatenate(pr), np.concatenate(pz)
    o = np.argsort(-pr)
    rs, up, lo = pr[o], np.maximum.accumulate(pz[o]), np.minimum.accumulate(pz[o])
    xs = np.arange(0.0, rs[0], step)
    k = np.searchsorted(-rs, -xs, side="right") - 1       # last point with r >= x
    zu, zl = up[k], lo[k]
    lower = np.r_[np.c_[-xs[::-1], zl[::-1]], np.c_[xs[1:], zl[1:]]]
    upper = np.r_[np.c_[xs[::-1], zu[::-1]], np.c_[-xs[1:], zu[1:]]]
    return np.r_[lower, [[rs[0], zl[-1]]], [[rs[0], zu[-1]]], upper,
                 [[-rs[0], zu[-1]]], [[-rs[0], zl[-1]]]]


def silhouette_geometry(loop):
    """moldgen.measure.fit on the FE's own silhouette (what a perfect photo would show)."""
    from moldgen.measure.fit import fit_outline

    poly = silhouette_outline(loop)
    # the photo's contour runs clockwise in the plane (image y down, plane y up): match it
    return fit_outline(poly[::-1], 1.0 / SILHOUETTE_STEP_MM, "the design's FE silhouette")


@dataclass(frozen=True)
class ViewCheck:
    photos: tuple[str, str]
    d_phi_deg: float
    u_phi_deg: float
    d_dome_mm: float
    u_dome_mm: float
    faces: tuple[str, str]
    axisymmetric: bool
    reason: str
    profile_u: float | None = None     # RMS profile difference / its uncertainty

    def to_dict(self) -> dict:
        return {"photos": list(self.photos), "phi_difference_deg": self.d_phi_deg,
                "phi_difference_u_deg": self.u_phi_deg, "dome_difference_mm": self.d_dome_mm,
                "dome_difference_u_mm": self.u_dome_mm, "convex_faces": list(self.faces),
                "profile_difference_u": self.profile_u,
                "axisymmetric": self.axisymmetric, "verdict": self.reason}


def compare_views(a, b) -> ViewCheck:
    """Two views 90 deg apart at one condition: the same dome, or not axisymmetric (phi, the
    dome height or the profile differ by more than VIEWS_K standard uncertainties of their
    difference, the convex faces differ, or a chord is not straight)."""
    dphi, uphi = a.phi_deg - b.phi_deg, math.hypot(a.phi_u_deg, b.phi_u_deg)
    dh, uh = a.dome_height_mm - b.dome_height_mm, math.hypot(a.dome_u_mm, b.dome_u_mm)
    why = []
    for m in (a, b):
        if not m.chord_straight:
            why.append(f"the chord of {m.photo} bows {m.chord_bow_px:.1f} px RMS off a line")
    if a.convex_face != b.convex_face:
        why.append(f"the convex face differs ({a.convex_face} in one view, {b.convex_face} in "
                   "the other)")
    if abs(dphi) > VIEWS_K * uphi:
        why.append(f"phi differs by {dphi:+.2f} deg (95 % +-{VIEWS_K * uphi:.2f})")
    if abs(dh) > VIEWS_K * uh:
        why.append(f"the dome height differs by {dh:+.2f} mm (95 % +-{VIEWS_K * uh:.2f})")
    prof = profile_difference(a, b)
    if prof is not None and prof > VIEWS_K:
        why.append(f"the profiles differ by {prof:.1f} standard uncertainties (RMS over r)")
    sym = not why
    reason = ("axisymmetric: the two views agree within their uncertainties" if sym else
              "non-axisymmetric: " + "; ".join(why) + " -- the actuator has left the "
              "axisymmetric dome (a cylindrical 'taco' fold?)")
    return ViewCheck(photos=(a.photo, b.photo), d_phi_deg=dphi, u_phi_deg=uphi, d_dome_mm=dh,
                     u_dome_mm=uh, faces=(a.convex_face, b.convex_face), axisymmetric=sym,
                     reason=reason, profile_u=prof)


def profile_difference(a, b) -> float | None:
    """RMS over r of the two profiles' difference in units of its standard uncertainty (each
    point's own, with the dome heights' as a floor: the whole profile hangs on the corners);
    None where the profiles do not share radii."""
    ra, rb = np.asarray(a.profile_r_mm), np.asarray(b.profile_r_mm)
    rmax = min(ra[-1], rb[-1])
    if rmax <= 0:
        return None
    r = np.linspace(0.0, rmax, len(ra))[:-1]          # the corner itself is 0 in both
    za = np.interp(r, ra, a.profile_z_mm)
    zb = np.interp(r, rb, b.profile_z_mm)
    ua = np.interp(r, ra, a.profile_u_mm)
    ub = np.interp(r, rb, b.profile_u_mm)
    u = np.sqrt(ua ** 2 + ub ** 2 + a.dome_u_mm ** 2 + b.dome_u_mm ** 2)
    return float(np.sqrt(np.mean(((za - zb) / u) ** 2)))


def overlay_png(measurement, prediction: Prediction | None = None) -> bytes:
    """The photo with the measured outline (green), the fitted rim lines and corners (blue)
    and the predicted face (red), as PNG bytes."""
    from moldgen.measure.image import cv2

    cv = cv2()
    img = cv.imdecode(np.fromfile(measurement.photo, dtype=np.uint8), cv.IMREAD_COLOR)
    geo, plane = measurement.geometry, measurement.plane
    lw = max(1, int(round(img.shape[1] / 1500)))
    pts = np.round(measurement.outline_px).astype(np.int32)
    cv.polylines(img, [pts.reshape(-1, 1, 2)], True, (60, 200, 60), lw, cv.LINE_AA)
    for rim in (geo.left, geo.right):
        uw = np.array([rim.chord_corner, rim.face_corner])
        p = plane.to_image(geo.to_plane(uw))
        cv.line(img, tuple(int(v) for v in p[0]), tuple(int(v) for v in p[1]), (220, 120, 0),
                lw, cv.LINE_AA)
        for q in p:
            cv.circle(img, tuple(int(v) for v in q), 3 * lw, (220, 120, 0), lw, cv.LINE_AA)
    if prediction is not None:
        fl, fr = np.array(geo.left.face_corner), np.array(geo.right.face_corner)
        axis = 0.5 * (fl[0] + fr[0])
        slope = (fr[1] - fl[1]) / (fr[0] - fl[0])
        for side in (-1.0, 1.0):
            u = axis + side * prediction.r_mm
            w = fl[1] + slope * (u - fl[0]) + geo.sign * prediction.z_mm
            p = plane.to_image(geo.to_plane(np.c_[u, w]))
            cv.polylines(img, [np.round(p).astype(np.int32).reshape(-1, 1, 2)], False,
                         (40, 40, 230), lw, cv.LINE_AA)
    text = f"phi {measurement.phi_deg:+.2f} +- {2 * measurement.phi_u_deg:.2f} deg (95 %)"
    if prediction is not None:
        text += f"   predicted {prediction.phi_deg:+.2f} deg, profile rms {prediction.rms_mm:.2f} mm"
    scale = img.shape[1] / 2500
    cv.putText(img, text, (int(20 * scale), int(60 * scale)), cv.FONT_HERSHEY_SIMPLEX,
               1.2 * scale, (0, 0, 0), max(1, int(3 * scale)), cv.LINE_AA)
    ok, buf = cv.imencode(".png", img)
    return buf.tobytes()
