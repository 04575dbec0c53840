"""The actuator's silhouette: segmented from the card behind it, located to sub-pixel
precision along its normals, and mapped into the axis plane (mm).

Segmentation: the card's grey level is the median of the photo's border; the actuator is on
the side (darker or lighter) with more pixels at least :data:`MIN_CONTRAST` from it, the marker
and its margin masked out, thresholded half-way between the two levels (so a dark actuator on
a light card and a light one on a dark card both work); the largest connected region is the
actuator. The region's pixel contour is then moved, point by point, along its
local normal to the grey level half-way between actuator and card (image.subpixel_edges).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from moldgen.measure import MeasureError
from moldgen.measure.image import cv2, subpixel_edges
from moldgen.measure.marker import Plane

#: The actuator's region must cover at least this fraction of the marker's area (anything
#: smaller is dust, a shadow or the tube, not the actuator).
MIN_AREA_OF_MARKER = 0.1
#: Least grey-level difference between the actuator and the card.
MIN_CONTRAST = 30.0
#: Contour smoothing half-window for the normals, px.
NORMAL_HALF_WINDOW = 4


@dataclass(frozen=True)
class Outline:
    px: np.ndarray        # (n, 2) sub-pixel outline, image px, in contour order (closed)
    mask_area_px: float


def find_outline(grey_s: np.ndarray, plane: Plane, source: str = "photo",
                 blur_hint_px: float = 2.0) -> Outline:
    cv = cv2()
    # the card: the photo's border; the actuator: the side (darker or lighter than the card)
    # with more pixels far from it, the marker and its margin left out
    border = np.concatenate([grey_s[0], grey_s[-1], grey_s[:, 0], grey_s[:, -1]])
    bg = float(np.median(border))
    keep = np.ones(grey_s.shape, np.uint8)
    c = plane.corners_px
    centre = c.mean(axis=0)
    grown = centre + (c - centre) * (1.0 + 2 * 1.5 / 6.0)
    cv.fillConvexPoly(keep, np.round(grown).astype(np.int32), 0)
    vals = grey_s[keep.astype(bool)]
    dark, light = vals[vals < bg - MIN_CONTRAST], vals[vals > bg + MIN_CONTRAST]
    if max(dark.size, light.size) == 0:
        raise MeasureError(f"{source}: no actuator outline found (nothing differs from the card "
                           f"by more than {MIN_CONTRAST:g} grey levels: pigment the silicone or "
                           "change the card)")
    fg = float(np.median(dark if dark.size >= light.size else light))
    level = 0.5 * (bg + fg)
    mask = ((grey_s < level) if fg < bg else (grey_s > level)).astype(np.uint8) * keep
    mask = cv.morphologyEx(mask, cv.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, labels, stats, _ = cv.connectedComponentsWithStats(mask, connectivity=8)
    if n <= 1:
        raise MeasureError(f"{source}: no actuator outline found (nothing contrasts with the "
                           "card beside the marker: pigment the silicone or change the card)")
    areas = stats[1:, cv.CC_STAT_AREA]
    k = int(np.argmax(areas)) + 1
    area = float(areas[k - 1])
    if area < MIN_AREA_OF_MARKER * plane.side_px ** 2:
        raise MeasureError(f"{source}: no actuator outline found (the largest region that "
                           f"contrasts with the card is {area:.0f} px, less than a tenth of the "
                           "marker's area)")
    x, y, w, h = (stats[k, cv.CC_STAT_LEFT], stats[k, cv.CC_STAT_TOP],
                  stats[k, cv.CC_STAT_WIDTH], stats[k, cv.CC_STAT_HEIGHT])
    H, W = mask.shape
    if x <= 1 or y <= 1 or x + w >= W - 1 or y + h >= H - 1:
        raise MeasureError(f"{source}: no complete actuator outline found (the region that "
                           "contrasts with the card runs out of the frame: the card must fill "
                           "the background round the actuator)")
    region = (labels == k).astype(np.uint8)
    contours, _ = cv.findContours(region, cv.RETR_EXTERNAL, cv.CHAIN_APPROX_NONE)
    cont = max(contours, key=len).reshape(-1, 2).astype(float)
    m = NORMAL_HALF_WINDOW
    ext = np.r_[cont[-m:], cont, cont[:m]]
    ker = np.ones(2 * m + 1) / (2 * m + 1)
    sm = np.c_[np.convolve(ext[:, 0], ker, "valid"), np.convolve(ext[:, 1], ker, "valid")]
    tan = np.roll(sm, -2, axis=0) - np.roll(sm, 2, axis=0)
    tan /= np.maximum(np.linalg.norm(tan, axis=1, keepdims=True), 1e-12)
    nor = np.c_[-tan[:, 1], tan[:, 0]]
    half = float(np.clip(3.0 * blur_hint_px + 1.0, 5.0, 8.0))
    off = subpixel_edges(grey_s, sm, nor, half=half, level=level)
    ok = np.isfinite(off) & (np.abs(off) < half - 1.0)
    if ok.sum() < 0.8 * len(off):
        raise MeasureError(f"{source}: no clean actuator outline found (the edge could not be "
                           f"located on {100 * (1 - ok.mean()):.0f} % of its length: out of "
                           "focus, or a background with edges of its own)")
    return Outline(px=sm[ok] + off[ok, None] * nor[ok], mask_area_px=area)
