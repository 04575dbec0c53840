"""From the silhouette in the axis plane (mm) to phi, the convex face, the dome and the profile.

Edge-on, an axisymmetric actuator's silhouette is its convex face's meridian over the rim's
chord: the other face hides behind the rim, whose lowest (or highest) circle projects to a
straight line. So:

1. the outline is split at its two extremes along the marker's X into two chains; the
   straighter one is the **chord** (a line fitted to its straight run), the other the **face**;
   the face on the marker's upper side means the top face is convex;
2. in the chord's frame (u along it, w towards the face) each end of the outline is walked
   from the chord outward, and the tangent's turning over a short window computed: the rim's
   **chord corner** is the first turning peak, its **face corner** the sharpest peak after it;
   between them runs the rim face, straight on a plate, curved (and kinked at the layers) on a
   real actuator's bulging rim;
3. the chord corner is the intersection of the chord line with a line fitted to the rim face's
   first stretch past the corner's blur; the face corner that of a line through its last
   stretch with the face's first millimetres (a parabola in arc length, extrapolated back);
4. **phi** at each rim is the lean of the chord corner -> face corner direction from the
   chord's normal, positive outward -- the FE's definition (simulate/run.py ``measure``: the
   rim's top node minus its bottom node); phi = +lean with the top face convex, -lean with the
   bottom face convex, as moldgen simulate signs it; the **dome height** is the face's apex (a
   parabola through its top) above the line through the two face corners, signed as phi;
5. the **profile** is that rise against the distance from the axis (the mid-point of the face
   corners), left and right halves binned separately and averaged.

The standard errors computed here are the fits' own (residuals, with the correlation length
of neighbouring points); the marker's part and the two rims' disagreement are added by
:mod:`moldgen.measure.api`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from moldgen.measure import MeasureError
from moldgen.measure.image import correlation_length, line_fit

#: A corner turns the outline's tangent by at least this much within the window: a rim face
#: leaning 72 deg meets the chord at 18 deg, which a view a little off edge-on rounds to ~8 deg
#: (the chord's ends curve into the rim circle's ellipse); the edge noise turns it by ~3 deg.
CORNER_TURN_DEG = 6.0
#: The outline is rounded this far (arc length) each side of a corner by the blur: the rim's
#: window lines start beyond it, and run a short stretch (a real rim bulges and is kinked at
#: its layers, so the line through a short stretch next to the corner is the corner's).
CORNER_BLUR_MM = 0.3
CORNER_BLUR_PX = 4.0
#: The largest blur (standard deviation, px) the corner margins allow for: the photo's blur
#: up to 2 px and the 1 px smoothing of the outline locator, in quadrature.
BLUR_MAX_PX = 2.25
#: A rim face whose outline keeps within this of one line (or 4x the fit's residual) is
#: straight: one line through its middle gives both corners.
STRAIGHT_RIM_MM = 0.03
#: Mean of 1 - sqrt(1 - x^2) over the chord run's middle (|x| < 0.7): where the fitted line
#: sits below the ellipse's centre, as a fraction of its semi-minor axis
CHORD_ARC_MEAN = 0.089
#: Profile samples (r / R from 0 to 1).
PROFILE_POINTS = 21


@dataclass(frozen=True)
class Rim:
    phi_lean_deg: float       # the rim face's outward lean from the chord's normal
    sigma_deg: float          # its standard error from the line fit
    chord_corner: tuple[float, float]   # (u, w) mm
    face_corner: tuple[float, float]
    points: int
    straight: bool = True     # one line through the rim face's middle (else two short ones)


@dataclass(frozen=True)
class Geometry:
    convex_face: str          # "top" or "bottom"
    sign: int                 # +1 top convex, -1 bottom convex
    left: Rim
    right: Rim
    rise_left_mm: float       # the face's apex above each face corner
    rise_right_mm: float
    rise_sigma_mm: float
    chord_rms_mm: float
    chord_bow_mm: float       # RMS off a line of the chord's middle half (its straightness)
    elevation_deg: float      # the camera's elevation over the rim's plane, from the chord's
                              # curvature (the rim circle's ellipse), unsigned
    profile_r_mm: np.ndarray  # PROFILE_POINTS radii
    profile_left_mm: np.ndarray
    profile_right_mm: np.ndarray
    origin: np.ndarray        # the frame: plane point of (u, w) = (0, 0)
    u_axis: np.ndarray        # unit vectors in the plane
    w_axis: np.ndarray
    face_uw: np.ndarray       # the face chain in (u, w), between the corners

    @property
    def phi_deg(self) -> float:
        return self.sign * 0.5 * (self.left.phi_lean_deg + self.right.phi_lean_deg)

    @property
    def dome_height_mm(self) -> float:
        return self.sign * 0.5 * (self.rise_left_mm + self.rise_right_mm)

    def to_plane(self, uw: np.ndarray) -> np.ndarray:
        return self.origin + uw[:, :1] * self.u_axis + uw[:, 1:2] * self.w_axis


def _chain(n: int, i: int, j: int) -> np.ndarray:
    return np.arange(i, j + 1) if j >= i else np.r_[np.arange(i, n), np.arange(0, j + 1)]


def fit_outline(pts: np.ndarray, px_per_mm: float, source: str = "photo") -> Geometry:
    n = len(pts)
    if n < 50:
        raise MeasureError(f"{source}: the actuator's outline has only {n} points")
    px = 1.0 / px_per_mm
    i0, i1 = int(np.argmin(pts[:, 0])), int(np.argmax(pts[:, 0]))
    ch = [_chain(n, i0, i1), _chain(n, i1, i0)]
    span = pts[i1, 0] - pts[i0, 0]
    xm = 0.5 * (pts[i1, 0] + pts[i0, 0])
    rms, fits = [], []
    for c in ch:
        q = pts[c]
        mid = q[np.abs(q[:, 0] - xm) < 0.25 * span]
        if len(mid) < 10:
            raise MeasureError(f"{source}: the outline is not an actuator seen edge-on (no "
                               "straight chord across it)")
        cc, dd, res = line_fit(mid)
        rms.append(float(np.sqrt(np.mean(res ** 2))))
        fits.append((cc, dd))
    k = int(np.argmin(rms))
    chord_idx, face_idx = ch[k], ch[1 - k]
    face_up = pts[face_idx, 1].mean() > pts[chord_idx, 1].mean()
    # the chord's straight run: points within tolerance of the central line, contiguous
    cc, dd = fits[k]
    nn = np.array([-dd[1], dd[0]])
    q = pts[chord_idx]
    dist = (q - cc) @ nn
    tol = max(4.0 * rms[k], 1.5 * px)
    close = np.abs(dist) < tol
    centre = int(np.argmin(np.abs(q[:, 0] - xm)))
    lo = centre
    while lo > 0 and close[lo - 1]:
        lo -= 1
    hi = centre
    while hi < len(q) - 1 and close[hi + 1]:
        hi += 1
    trim = max(2, int(0.15 * (hi - lo)))
    run = q[lo + trim: hi - trim + 1]
    if len(run) < 10:
        raise MeasureError(f"{source}: the outline's chord is too short to fit")
    cc, dd, res = line_fit(run)
    chord_rms = float(np.sqrt(np.mean(res ** 2)))
    # the chord's curvature: seen from a height e over the rim's plane, the rim's circle of
    # radius a projects to an ellipse whose lower (or upper) arc is the chord, with
    # w ~ -a sin(e) (1 - u^2 / (2 a^2)): its u^2 coefficient is sin(e) / (2 a)
    tu, tw = (run - cc) @ dd, (run - cc) @ np.array([-dd[1], dd[0]])
    kappa = float(np.polyfit(tu, tw, 2)[0])
    half_chord = 0.5 * float(np.ptp(tu)) / (1 - 2 * 0.15)
    if dd[0] < 0:
        dd = -dd
    nn = np.array([-dd[1], dd[0]])
    if (pts[face_idx].mean(axis=0) - cc) @ nn < 0:
        nn = -nn
    uw = np.c_[(pts - cc) @ dd, (pts - cc) @ nn]
    # the face side's orientation in the frame: u grows to the right if nn is "up"
    sign = 1 if face_up else -1
    # walks: from inside the chord run outward (the chord chain runs in increasing contour
    # order), past the rim's two corners, into the face as far as its middle
    back = max(3, int(2.0 * px_per_mm))
    rims = []
    for end_pos, outward in ((lo, -1), (hi, +1)):
        pos = int(np.clip(end_pos - outward * back, 0, len(chord_idx) - 1))
        to_end = pos if outward < 0 else len(chord_idx) - 1 - pos
        walk = (chord_idx[pos] + outward * np.arange(to_end + len(face_idx) // 2)) % n
        rims.append((walk, _rim(uw, walk, px_per_mm, source)))
    # seen from above or below the rim's plane the chord is the lower (upper) arc of the rim
    # circle's ellipse, whose side points -- the corners -- stand a sin(e) above the line
    # fitted through its middle (at ~a sin(e) (1 - 0.03) below the centre): once e is known
    # from the chord's curvature, the corners are taken at that level
    a0 = 0.5 * abs(rims[1][1].chord_corner[0] - rims[0][1].chord_corner[0]) or half_chord
    level = abs(2 * kappa * a0) * a0 * (1.0 - CHORD_ARC_MEAN)
    rims = [_rim(uw, wk, px_per_mm, source, corner_level=level) if level > 0.05 / px_per_mm
            else r for wk, r in rims]
    left, right = rims
    if left.face_corner[0] > right.face_corner[0]:
        left, right = right, left
    a_chord = 0.5 * abs(right.chord_corner[0] - left.chord_corner[0]) or half_chord
    # dome: apex of the face (a parabola through its top) above the face corners' line
    fl, fr = np.array(left.face_corner), np.array(right.face_corner)
    fu = uw[face_idx]
    inside = (fu[:, 0] > fl[0]) & (fu[:, 0] < fr[0])
    face = fu[inside]
    if len(face) < 20:
        raise MeasureError(f"{source}: the actuator's face between its rims is too short")
    slope = (fr[1] - fl[1]) / (fr[0] - fl[0])
    rise = face[:, 1] - (fl[1] + slope * (face[:, 0] - fl[0]))
    top = rise >= np.max(rise) - 0.1 * max(np.ptp(rise), 4 * px)
    sel = face[top]
    if len(sel) >= 6 and np.ptp(sel[:, 0]) > 4 * px:
        A = np.c_[sel[:, 0] ** 2, sel[:, 0], np.ones(len(sel))]
        coef, *_ = np.linalg.lstsq(A, sel[:, 1], rcond=None)
        if coef[0] < 0:
            ua = -coef[1] / (2 * coef[0])
            ua = float(np.clip(ua, sel[:, 0].min(), sel[:, 0].max()))
        else:
            ua = float(sel[np.argmax(sel[:, 1]), 0])
        wa = float(np.polyval(coef, ua))
        r = sel[:, 1] - A @ coef
        rise_sig = float(np.sqrt(np.mean(r ** 2)) * math.sqrt(correlation_length(r) / len(sel)))
    else:
        ua, wa = float(sel[np.argmax(sel[:, 1]), 0]), float(np.max(sel[:, 1]))
        rise_sig = px
    rise_l, rise_r = wa - fl[1], wa - fr[1]
    # profile: each half binned against r
    axis_u = 0.5 * (fl[0] + fr[0])
    Rf = 0.5 * (fr[0] - fl[0])
    rg = np.linspace(0.0, 1.0, PROFILE_POINTS) * Rf
    z = rise

    blur = max(0.8, 8.0 * px)                # the corners' rounding, mm along u

    def half(mask):
        rr = np.abs(face[mask, 0] - axis_u)
        zz = z[mask]
        keep = rr < Rf - blur
        rr, zz = np.r_[rr[keep], Rf], np.r_[zz[keep], 0.0]     # the corner: on the line
        o = np.argsort(rr)
        return np.interp(rg, rr[o], zz[o])

    pl = half(face[:, 0] <= axis_u)
    pr = half(face[:, 0] >= axis_u)
    return Geometry(convex_face="top" if sign > 0 else "bottom", sign=sign, left=left,
                    right=right, rise_left_mm=float(rise_l), rise_right_mm=float(rise_r),
                    rise_sigma_mm=rise_sig, chord_rms_mm=chord_rms, chord_bow_mm=rms[k],
                    elevation_deg=math.degrees(math.asin(min(1.0, abs(2 * kappa * a_chord)))),
                    profile_r_mm=rg,
                    profile_left_mm=pl, profile_right_mm=pr, origin=cc, u_axis=dd,
                    w_axis=nn, face_uw=face)


def _peaks(y: np.ndarray, height: float, distance: int) -> np.ndarray:
    """Local maxima above ``height``, at least ``distance`` apart (the higher kept), in order."""
    i = np.nonzero((y[1:-1] >= y[:-2]) & (y[1:-1] > y[2:]) & (y[1:-1] >= height))[0] + 1
    keep: list[int] = []
    for j in i[np.argsort(-y[i])]:
        if all(abs(j - k) >= distance for k in keep):
            keep.append(int(j))
    return np.array(sorted(keep), dtype=int)


def _rim(uw, walk, px_per_mm, source, corner_level: float = 0.0):
    p = uw[walk]
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.r_[0.0, np.cumsum(seg)]
    w = max(0.4, 4.0 / px_per_mm)           # tangent window, mm
    ds = 1.0 / px_per_mm
    sg = np.arange(0.0, s[-1], ds)
    if len(sg) < 20:
        raise MeasureError(f"{source}: the outline near a rim is too short to measure")
    gx, gy = np.interp(sg, s, p[:, 0]), np.interp(sg, s, p[:, 1])
    m = max(1, int(round(w / ds)))
    tx = np.roll(gx, -m) - np.roll(gx, m)
    ty = np.roll(gy, -m) - np.roll(gy, m)
    th = np.unwrap(np.arctan2(ty, tx))
    turn = np.full(len(sg), 0.0)
    turn[2 * m:-2 * m] = np.abs(th[3 * m:len(sg) - m] - th[m:len(sg) - 3 * m])
    peaks = _peaks(turn, math.radians(CORNER_TURN_DEG), 2 * m + 1)
    if len(peaks) < 2:
        raise MeasureError(f"{source}: the rim's corners could not be found in the outline "
                           "(is the actuator edge-on, and its rim in focus?)")
    # the chord corner: the first corner; the face corner: the sharpest after it (the rim face
    # between them may be curved -- an FE rim bulges where the channel layer is bonded -- and
    # may carry kinks of its own)
    c1 = sg[peaks[0]]
    later = peaks[1:]
    c2 = sg[later[np.argmax(turn[later])]]
    L = c2 - c1
    mc = max(CORNER_BLUR_MM, CORNER_BLUR_PX / px_per_mm)   # the corners' blur, mm of arc
    Lw = float(np.clip(0.08 * (L - 2 * mc), 0.4, 0.8))
    if L - 2 * mc < 2 * 0.4:
        raise MeasureError(f"{source}: the rim face is too short in the photo to fit "
                           f"({L:.1f} mm between its corners)")
    def normal(dd):
        return np.array([-dd[1], dd[0]])

    def window(lo, hi):
        """Line through the outline between arc lengths lo and hi: centre, direction (w up),
        residual RMS, points, residuals, length."""
        sel = (sg > lo) & (sg < hi)
        q = np.c_[gx[sel], gy[sel]]
        cen, dd, res = line_fit(q)
        if dd[1] < 0:
            dd = -dd
        length = float(np.ptp((q - cen) @ dd))
        return cen, dd, float(np.sqrt(np.mean(res ** 2))), int(sel.sum()), res, length
    cb, db, rms_b, nb, res_b, _ = window(c1 + mc, c1 + mc + Lw)
    ct, dt, rms_t, nt, res_t, _ = window(c2 - mc - Lw, c2 - mc)
    # a straight rim face (a plate's): one line through its middle serves both corners -- it
    # keeps clear of the chord's ends, which a camera above or below the rim's plane bends
    # into the ellipse of the rim's circle
    cm, dm, rms_m, nm, res_m, Lm = window(c1 + mc + 0.2 * (L - 2 * mc),
                                          c2 - mc - 0.2 * (L - 2 * mc))
    # is it straight? judged clear of the corners' blur, which bends the outline as far along
    # each edge as the other edge is within two blur widths: 2 sigma / sin(angle between the
    # edges) -- far, where a rim leaning ~70 deg meets the chord at ~20 deg
    chord_angle = math.radians(max(90.0 - abs(math.degrees(math.atan2(dm[0], dm[1]))), 10.0))
    m1 = max(mc, 2.0 * BLUR_MAX_PX / px_per_mm / math.sin(chord_angle))
    m2 = max(mc, 2.0 * BLUR_MAX_PX / px_per_mm)
    span = (sg > c1 + m1) & (sg < c2 - m2)
    if span.sum() < 8:
        span = (sg > c1 + mc) & (sg < c2 - mc)
    dev = np.abs((np.c_[gx[span], gy[span]] - cm) @ normal(dm))
    straight = bool(np.max(dev) <= max(4.0 * rms_m, STRAIGHT_RIM_MM))
    if straight:
        cb, db, rms_b, nb, res_b = cm, dm, rms_m, nm, res_m
        ct, dt, rms_t, nt, res_t = cm, dm, rms_m, nm, res_m
    # the chord corner: line B against the level of the rim circle's side points -- the chord
    # line itself when the view is edge-on, the chord's ellipse's centre above it otherwise
    tb = (corner_level - cb[1]) / db[1] if abs(db[1]) > 1e-9 else 0.0
    chord_corner = cb + tb * db
    # the face corner: the face's first millimetres past the corner's blur (a parabola in arc
    # length, which a curved face needs), extrapolated back to line T
    fsel = (sg > c2 + mc) & (sg < c2 + mc + 3.0)
    face_corner = np.array([np.interp(c2, sg, gx), np.interp(c2, sg, gy)])
    nt_ = normal(dt)
    if fsel.sum() >= 6:
        ss = sg[fsel] - c2
        q2 = np.c_[gx[fsel], gy[fsel]] - ct
        dist, along = q2 @ nt_, q2 @ dt
        cd = np.polyfit(ss, dist, 2)
        roots = np.roots(cd) if abs(cd[0]) > 1e-12 else np.array([-cd[2] / cd[1]])
        roots = roots[np.isreal(roots)].real
        if roots.size:
            s0 = float(roots[np.argmin(np.abs(roots))])
            if abs(s0) < 2 * mc + 1.0:
                face_corner = ct + float(np.polyval(np.polyfit(ss, along, 2), s0)) * dt
    v = face_corner - chord_corner
    out = 1.0 if chord_corner[0] > 0 else -1.0      # outward: away from the chord's middle
    lean = math.degrees(math.atan2(out * v[0], v[1]))
    # each corner's error: its window line's offset error carried to the corner (the
    # residual, statistically and -- its slow part -- as a tilt over the window), across the
    # angle at which the line meets the other
    def corner_sigma(rms, n, res, lever, sin_angle):
        tau = correlation_length(res)
        stat = rms * math.sqrt(tau / max(n, 1) * (1 + 12 * (lever / Lw) ** 2))
        tilt = 2 * rms * lever / (math.sqrt(3.0) * Lw)
        return math.hypot(stat, tilt, rms) / max(abs(sin_angle), 0.2)
    if straight:        # the direction of one line: its slope's error (+ its residual as a tilt)
        tau = correlation_length(res_m)
        sig = math.hypot(rms_m * math.sqrt(12 * tau / max(nm, 1)) / max(Lm, 1e-9),
                         2 * rms_m / (math.sqrt(3.0) * max(Lm, 1e-9)))
    else:               # line B meets the chord at its slope; the face meets T at ~90 deg
        sb = corner_sigma(rms_b, nb, res_b, mc + Lw / 2, db[1])
        st = corner_sigma(rms_t, nt, res_t, mc + Lw / 2, 1.0)
        sig = math.hypot(sb, st) / max(np.linalg.norm(v), 1e-9)
    return Rim(phi_lean_deg=lean, sigma_deg=math.degrees(sig),
               chord_corner=(float(chord_corner[0]), float(chord_corner[1])),
               face_corner=(float(face_corner[0]), float(face_corner[1])), points=nb + nt,
               straight=straight)
