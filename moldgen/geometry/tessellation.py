"""Segment counts and polygons from a chord tolerance in mm.

Every curved feature in moldgen is tessellated from ``spec.tolerance`` through this module, with
explicit vertex lists; manifold3d's process-global circle defaults are never used.

Area-equal placement: a regular n-gon inscribed in a circle of radius r lacks
``r^2 (pi - n sin(2 pi/n) / 2)`` of area (about ``2/3 * sagitta * perimeter``). Putting the
vertices on the slightly larger radius :func:`area_equal_radius` makes the polygon area exactly
pi r^2, so cast volumes come out right for small R too; the surface then deviates from the
true circle by at most 2/3 of the plain sagitta (vertices r a^2/12 outside, chord midpoints
r a^2/24 inside, for a segment angle a; see :func:`max_deviation`), i.e. within the tolerance.

Math and numpy only.
"""

from __future__ import annotations

import math

import numpy as np

#: Fewest segments of any circle (a triangle would not be "round" in any useful sense).
MIN_SEGMENTS = 8


def circle_segments(radius: float, tol: float) -> int:
    """Segments of a full circle whose chord sagitta stays within ``tol``.

    ``n = ceil(pi / acos(1 - tol / r))``: the sagitta of a chord spanning 2 pi / n is
    ``r (1 - cos(pi / n)) <= tol``.
    """
    if radius <= 0 or tol <= 0:
        raise ValueError(f"radius and tolerance must be positive (r={radius}, tol={tol})")
    x = 1.0 - tol / radius
    if x <= -1.0:
        return MIN_SEGMENTS
    n = math.ceil(math.pi / math.acos(x) - 1e-9)
    return max(MIN_SEGMENTS, n)


def turn_step(radius_of_curvature: float, tol: float) -> float:
    """Largest tangent turning angle (rad) per segment for a curve of this radius and tolerance."""
    x = 1.0 - tol / radius_of_curvature
    if x <= -1.0:
        return math.pi / 2
    return min(math.pi / 2, 2.0 * math.acos(x))


def area_equal_factor(step: float) -> float:
    """Scale that makes chords spanning angle ``step`` enclose the exact sector area.

    A chordal triangle over an arc of angle a has area ``r^2 sin(a) / 2`` against the sector's
    ``r^2 a / 2``, so the radius scales by ``sqrt(a / sin a)`` (1 + a^2/12 + ...).
    """
    if step < 1e-6:
        return 1.0 + step * step / 12.0
    return math.sqrt(step / math.sin(step))


def area_equal_radius(radius: float, n: int) -> float:
    """Radius of a regular n-gon whose area equals pi r^2."""
    return radius * area_equal_factor(2.0 * math.pi / n)


def max_deviation(radius: float, n: int, area_equal: bool = True) -> float:
    """Largest distance between the n-gon's boundary and the true circle, mm."""
    rv = area_equal_radius(radius, n) if area_equal else radius
    inside = radius - rv * math.cos(math.pi / n)
    outside = rv - radius
    return max(inside, outside)


def circle_polygon(radius: float, tol: float, center: tuple[float, float] = (0.0, 0.0),
                   n: int | None = None, phase: float = 0.0) -> np.ndarray:
    """Counter-clockwise area-equal n-gon approximating a circle, shape (n, 2)."""
    n = n or circle_segments(radius, tol)
    rv = area_equal_radius(radius, n)
    a = phase + 2.0 * math.pi * np.arange(n) / n
    return np.column_stack([center[0] + rv * np.cos(a), center[1] + rv * np.sin(a)])


def ellipse_polygon(a: float, b: float, tol: float, center: tuple[float, float] = (0.0, 0.0)
                    ) -> np.ndarray:
    """Counter-clockwise polygon of an ellipse with semi-axes a (x) and b (y).

    The segment count is taken for the largest radius of curvature, max(a, b)^2 / min(a, b),
    so the sagitta is within ``tol`` everywhere (conservative); vertices are placed on the
    ellipse scaled by the area-equal factor, which keeps the area exactly pi a b.
    """
    rho_max = max(a, b) ** 2 / min(a, b)
    n = circle_segments(rho_max, tol)
    k = area_equal_factor(2.0 * math.pi / n)
    t = 2.0 * math.pi * np.arange(n) / n
    return np.column_stack([center[0] + k * a * np.cos(t), center[1] + k * b * np.sin(t)])


def polygon_area(poly: np.ndarray) -> float:
    """Signed shoelace area (positive for counter-clockwise)."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
