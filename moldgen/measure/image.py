"""Reading a photo: the one place that imports cv2 for the measure package's readers."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from moldgen.measure import MeasureError


def cv2():
    """The cv2 module, or one line saying how to install it."""
    try:
        import cv2 as _cv2
    except ImportError:
        raise MeasureError("moldgen measure needs OpenCV: pip install 'moldgen-doming[measure]' "
                           "(opencv-python-headless)") from None
    if not hasattr(_cv2, "aruco") or not hasattr(_cv2.aruco, "ArucoDetector"):
        raise MeasureError(f"OpenCV {_cv2.__version__} has no cv2.aruco.ArucoDetector: "
                           "opencv-python-headless >= 4.7 is needed")
    return _cv2


def read_grey(path: str | Path) -> np.ndarray:
    """The photo as a float32 grey image (0-255); MeasureError if it is not a readable image."""
    p = Path(path)
    if not p.is_file():
        raise MeasureError(f"photo {path}: no such file")
    cv = cv2()
    data = np.fromfile(str(p), dtype=np.uint8)
    img = cv.imdecode(data, cv.IMREAD_GRAYSCALE) if data.size else None
    if img is None:
        raise MeasureError(f"photo {path}: not a readable image (JPEG, PNG, TIFF, ...)")
    if img.ndim != 2 or min(img.shape) < 64:
        raise MeasureError(f"photo {path}: {img.shape[1]}x{img.shape[0]} px is too small to "
                           "measure (at least 64 px a side)")
    return img.astype(np.float32)


def smoothed(img: np.ndarray, sigma: float = 1.0) -> np.ndarray:
    """A Gaussian-smoothed copy (noise and JPEG blocks off the edge profiles)."""
    from scipy.ndimage import gaussian_filter

    return gaussian_filter(img, sigma)


def subpixel_edges(img: np.ndarray, pts: np.ndarray, normals: np.ndarray, half: float = 6.0,
                   step: float = 0.25, level: float | None = None) -> np.ndarray:
    """Signed offsets along ``normals`` (unit, (n, 2) in x, y) from ``pts`` (n, 2) to the grey
    level half-way between the two sides of an edge, by linear interpolation of the profile
    sampled every ``step`` px over +-``half`` px (the level of each profile from its own ends,
    so a slow illumination gradient does not bias it, unless ``level`` is given: near a
    shallow corner a profile's far end reaches the other edge). NaN where the profile does
    not cross its level near the middle."""
    from scipy.ndimage import map_coordinates

    s = np.arange(-half, half + step / 2, step)
    X = pts[:, None, 0] + s[None, :] * normals[:, None, 0]
    Y = pts[:, None, 1] + s[None, :] * normals[:, None, 1]
    v = map_coordinates(img, [Y.ravel(), X.ravel()], order=1, mode="nearest").reshape(X.shape)
    k = max(2, int(round(1.0 / step)))
    lo, hi = v[:, :k].mean(axis=1), v[:, -k:].mean(axis=1)
    lev = 0.5 * (lo + hi) if level is None else np.full(len(pts), float(level))
    d = v - lev[:, None]
    sgn = np.sign(d)
    cross = (sgn[:, :-1] * sgn[:, 1:]) <= 0
    cross &= (sgn[:, :-1] != 0) | (sgn[:, 1:] != 0)
    out = np.full(len(pts), np.nan)
    contrast = np.abs(hi - lo)
    centre = len(s) // 2
    dist = np.where(cross, np.abs(np.arange(len(s) - 1) + 0.5 - centre), np.inf)
    j = np.argmin(dist, axis=1)
    ok = np.isfinite(dist[np.arange(len(pts)), j]) & (contrast > 8.0)
    rows = np.nonzero(ok)[0]
    j = j[rows]
    d0, d1 = d[rows, j], d[rows, j + 1]
    den = np.where(d1 == d0, 1.0, d0 - d1)
    f = np.where(d1 == d0, 0.5, d0 / den)
    out[rows] = s[j] + f * step
    return out


def line_fit(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Total least squares line through points (n, 2): centroid, unit direction, residuals
    (signed distances)."""
    c = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - c, full_matrices=False)
    d = vt[0]
    n = np.array([-d[1], d[0]])
    return c, d, (p - c) @ n


def correlation_length(res: np.ndarray) -> float:
    """The integrated autocorrelation length (in samples, >= 1) of a residual sequence: the
    factor by which neighbouring, correlated points (the blur, the JPEG blocks) shrink the
    effective number of independent samples."""
    r = np.asarray(res, dtype=float) - np.mean(res)
    n = len(r)
    if n < 8 or not np.any(r):
        return 1.0
    var = float(r @ r) / n
    tau = 1.0
    for k in range(1, min(n // 4, 60)):
        rho = float(r[:-k] @ r[k:]) / ((n - k) * var)
        if rho < 0.05:
            break
        tau += 2.0 * rho
    return max(1.0, tau)
