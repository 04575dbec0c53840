"""The ArUco marker (4x4_50) in the actuator's axis plane: scale and the plane's homography.

The detector (cv2.aruco.ArucoDetector, sub-pixel corner refinement) finds the marker; each of
its four outer edges is then re-located to sub-pixel precision along its whole length (the
black border against the white margin) and fitted with a line; the corners are the lines'
intersections, and each corner's standard error follows from its two lines' fit residuals.
The homography maps image pixels to the plane's millimetres: origin at the marker's centre,
X to the right along its top edge, Y up (from its bottom edge to its top edge).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from moldgen.measure import MeasureError
from moldgen.measure.image import correlation_length, cv2, line_fit, subpixel_edges

#: Smallest marker side trusted, px. A corner found to ~0.25 px (blur, noise, JPEG) on a
#: 100 px side moves the scale by ~0.35 % and the plane's direction by ~0.2 deg over the marker,
#: and the homography carries that error, amplified by the lever arm, over the actuator beside
#: it; below 100 px the marker's own error would approach the 1.5 deg this tool promises.
MIN_MARKER_PX = 100.0
#: Floor on a corner's standard error, px (JPEG blocks and the edge model are not in the fit
#: residuals: 0.05 px is the level at which a straight-edge locator stops improving).
MIN_CORNER_SIGMA_PX = 0.05


@dataclass(frozen=True)
class Plane:
    """The axis plane as seen in one photo."""

    marker_id: int
    marker_mm: float
    corners_px: np.ndarray        # (4, 2): the refined corners, ArUco order (TL, TR, BR, BL)
    corner_sigma_px: float        # a corner's standard error
    H: np.ndarray                 # image px -> plane mm
    side_px: float

    @property
    def px_per_mm(self) -> float:
        return self.side_px / self.marker_mm

    def to_plane(self, pts: np.ndarray, H: np.ndarray | None = None) -> np.ndarray:
        return _apply(self.H if H is None else H, pts)

    def to_image(self, pts: np.ndarray) -> np.ndarray:
        return _apply(np.linalg.inv(self.H), pts)

    def affine(self) -> np.ndarray:
        """The least-squares affine map through the corners (no perspective)."""
        dst = marker_plane_corners(self.marker_mm)
        A = np.c_[self.corners_px, np.ones(4)]
        X, *_ = np.linalg.lstsq(A, dst, rcond=None)
        H = np.eye(3)
        H[:2, :] = X.T
        return H

    def perturbed(self, rng: np.random.Generator, n: int) -> list[np.ndarray]:
        """Homographies from the corners moved by their standard error (Monte Carlo)."""
        dst = marker_plane_corners(self.marker_mm)
        out = []
        for _ in range(n):
            c = self.corners_px + rng.normal(0.0, self.corner_sigma_px, self.corners_px.shape)
            out.append(homography(c, dst))
        return out


def _apply(H: np.ndarray, pts: np.ndarray) -> np.ndarray:
    p = np.c_[pts, np.ones(len(pts))] @ H.T
    return p[:, :2] / p[:, 2:3]


def marker_plane_corners(side_mm: float) -> np.ndarray:
    a = side_mm / 2.0
    return np.array([[-a, a], [a, a], [a, -a], [-a, -a]], dtype=float)


def homography(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """The exact homography of four point pairs (direct linear transform)."""
    A = []
    for (x, y), (u, v) in zip(src, dst):
        A.append([x, y, 1, 0, 0, 0, -u * x, -u * y, -u])
        A.append([0, 0, 0, x, y, 1, -v * x, -v * y, -v])
    _, _, vt = np.linalg.svd(np.asarray(A, dtype=float))
    H = vt[-1].reshape(3, 3)
    return H / H[2, 2]


def detect(grey: np.ndarray, source: str = "photo") -> tuple[int, np.ndarray]:
    """The largest 4x4_50 marker: (id, corners (4, 2) px). MeasureError if there is none."""
    cv = cv2()
    d = cv.aruco.getPredefinedDictionary(cv.aruco.DICT_4X4_50)
    params = cv.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv.aruco.CORNER_REFINE_SUBPIX
    det = cv.aruco.ArucoDetector(d, params)
    img8 = np.clip(grey, 0, 255).astype(np.uint8)
    corners, ids, _ = det.detectMarkers(img8)
    if ids is None or len(ids) == 0:
        raise MeasureError(f"{source}: no ArUco 4x4_50 marker found (print the kit's sheet at "
                           "100 %, keep the whole marker and its white margin in the frame, in "
                           "focus)")
    sides = [_side(c.reshape(4, 2)) for c in corners]
    k = int(np.argmax(sides))
    return int(np.ravel(ids)[k]), np.asarray(corners[k]).reshape(4, 2).astype(float)


def _side(c: np.ndarray) -> float:
    return float(np.mean(np.linalg.norm(c - np.roll(c, -1, axis=0), axis=1)))


def refine(grey_s: np.ndarray, corners: np.ndarray) -> tuple[np.ndarray, float]:
    """Corners from lines fitted to the four outer edges; their standard error, px."""
    lines = []
    sig_edge = []
    cell = _side(corners) / 6.0
    half = float(np.clip(cell * 0.45, 2.0, 8.0))
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        L = float(np.linalg.norm(b - a))
        t = np.linspace(0.12, 0.88, max(8, int(L * 0.76)))
        d = (b - a) / L
        n = np.array([-d[1], d[0]])
        pts = a + t[:, None] * (b - a)
        off = subpixel_edges(grey_s, pts, np.repeat(n[None], len(pts), axis=0), half=half)
        ok = np.isfinite(off)
        if ok.sum() < 8:
            return corners, max(MIN_CORNER_SIGMA_PX, 0.5)
        p = pts[ok] + off[ok, None] * n
        c, dd, res = line_fit(p)
        tau = correlation_length(res)
        s = (p - c) @ dd
        n_eff = max(2.0, ok.sum() / tau)
        sig = float(np.sqrt(np.mean(res ** 2)))
        # the line's offset error at its ends (the corners), per point along the line
        end = max(abs(s.min()), abs(s.max())) / 0.76
        sig_edge.append(sig * np.sqrt(1.0 / n_eff + end ** 2 / (np.sum(s ** 2) / tau)))
        lines.append((c, dd))
    out = np.empty((4, 2))
    for i in range(4):
        (c1, d1), (c0, d0) = lines[i], lines[(i - 1) % 4]   # corner i: edges i-1 and i
        A = np.array([d0, -d1]).T
        try:
            t = np.linalg.solve(A, c1 - c0)
        except np.linalg.LinAlgError:
            return corners, max(MIN_CORNER_SIGMA_PX, 0.5)
        out[i] = c0 + t[0] * d0
    if np.max(np.linalg.norm(out - corners, axis=1)) > 2.0:   # the refinement went astray
        return corners, max(MIN_CORNER_SIGMA_PX, 0.5)
    sigma = float(np.sqrt(np.mean(np.square(sig_edge)) * 2.0))
    return out, max(MIN_CORNER_SIGMA_PX, sigma)


def find_plane(grey: np.ndarray, grey_s: np.ndarray, marker_mm: float,
               source: str = "photo") -> Plane:
    mid, raw = detect(grey, source)
    side = _side(raw)
    if side < MIN_MARKER_PX:
        raise MeasureError(
            f"{source}: the marker (id {mid}) is {side:.0f} px on a side, below "
            f"{MIN_MARKER_PX:.0f} px: its corners (to ~0.25 px) would then move the scale by "
            f"more than {100 * 0.25 * 2 ** 0.5 / side:.2g} % and the angle by "
            f"{np.degrees(0.25 * 2 / side):.2g} deg over the marker alone, amplified across "
            "the actuator; zoom in or move closer")
    corners, sigma = refine(grey_s, raw)
    H = homography(corners, marker_plane_corners(marker_mm))
    return Plane(marker_id=mid, marker_mm=float(marker_mm), corners_px=corners,
                 corner_sigma_px=sigma, H=H, side_px=_side(corners))
