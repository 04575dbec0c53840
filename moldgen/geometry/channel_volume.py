"""The channel's cross-sections and its analytic volume (numpy only).

The band's volume is ``integral (A + kappa M_u) ds`` (the layout's docstring,
:mod:`moldgen.geometry.layout`): A and M_u the area and first moment (in u) of the drafted
cross-section, whose top edges :func:`_section_edges` finds (``lay``: a
:class:`moldgen.geometry.layout.Spiral`); the swept rib
(:mod:`moldgen.geometry.sweep`) uses the same edges.
"""

from __future__ import annotations

import numpy as np

#: Gauss-Legendre nodes for the analytic integrals (exact to ~1e-12 on these smooth integrands).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(12)


def _section_edges(lay, p, nn, width):
    """Top-edge offsets (u_in, u_out) and heights (H_in, H_out) of cross-sections.

    The rib side walls go from (+-w/2, 0) on the floor to (u_top, H) at the top, with
    ``|u_top| = w/2 - H tan(draft)`` and H the top height at that point: a fixed point, solved
    by iteration (converges at once, since dH/du tan(draft) << 1).
    """
    half = width / 2.0
    u_in, u_out = -half, half
    for _ in range(4):
        h_in = lay.height(np.linalg.norm(p + u_in[..., None] * nn, axis=-1))
        h_out = lay.height(np.linalg.norm(p + u_out[..., None] * nn, axis=-1))
        u_in = -(half - h_in * lay.tan_draft)
        u_out = half - h_out * lay.tan_draft
    return u_in, u_out, h_in, h_out


def _quad_area_moment(half, u_in, u_out, h_in, h_out):
    """Area and first u-moment of the section (-half,0),(half,0),(u_out,h_out),(u_in,h_in)."""
    xs = np.stack([-half, half, u_out, u_in], axis=-1)
    zs = np.stack([np.zeros_like(half), np.zeros_like(half), h_out, h_in], axis=-1)
    x1, z1 = np.roll(xs, -1, axis=-1), np.roll(zs, -1, axis=-1)
    cross = xs * z1 - x1 * zs
    area = 0.5 * cross.sum(-1)
    mom = (cross * (xs + x1)).sum(-1) / 6.0
    return area, mom


def _gauss(fn, a: float, b: float, pieces: int) -> float:
    edges = np.linspace(a, b, pieces + 1)
    mid = 0.5 * (edges[1:] + edges[:-1])[:, None]
    half = 0.5 * (edges[1:] - edges[:-1])[:, None]
    x = (mid + half * _GL_X[None, :]).ravel()
    wts = (half * _GL_W[None, :]).ravel()
    return float(np.dot(fn(x), wts))


def _spiral_volume(lay) -> tuple[float, float]:
    """Exact band volume and the simple ``integral (w h - h^2 tan(draft)) ds`` (mm^3): the
    latter is ``w integral h ds`` without draft and leaves out the curvature term."""
    b = lay.b

    def integrand(phi, simple=False):
        p, _, nn, kappa = lay.spiral_frame(phi)
        r = lay.r_start + b * phi
        ds = np.sqrt(r * r + b * b)
        if simple:  # w h, less the draft's two triangles h^2 tan(draft); no curvature term
            h = lay.height(r)
            return (lay.width * h - h * h * lay.tan_draft) * ds
        half = np.full_like(phi, lay.width / 2.0)
        u_in, u_out, h_in, h_out = _section_edges(lay, p, nn, 2 * half)
        area, mom = _quad_area_moment(half, u_in, u_out, h_in, h_out)
        return (area + kappa * mom) * ds

    pieces = max(8, int(lay.phi_end / 0.25))
    vol = _gauss(integrand, 0.0, lay.phi_end, pieces)
    simple = _gauss(lambda x: integrand(x, True), 0.0, lay.phi_end, pieces)
    return vol, simple


def _start_wedge(lay) -> float:
    """Volume the drafted inner end face takes off the band: the face leans back by
    ``z tan(draft)`` at height z over the section's width ``w - 2 z tan(draft)`` (its height
    taken at the centreline; the tilt across the 3 mm section changes it by < 1e-3 mm^3)."""
    td, H, w = lay.tan_draft, lay.height_start, lay.width
    return td * (w * H ** 2 / 2.0 - 2.0 * td * H ** 3 / 3.0)
