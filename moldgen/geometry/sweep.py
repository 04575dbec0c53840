"""The spiral rib as a swept, closed triangle mesh (numpy only).

The centreline is sampled so that the outer offset's chord sagitta is within the chord
tolerance, and every cross-section is scaled about the local centre of curvature by the
area-equal factor ``sqrt(a / sin a)`` (a = turning angle per segment), so the swept polygon has
the band's exact area (see :mod:`moldgen.geometry.tessellation` and
:mod:`moldgen.geometry.layout` for the band and its cross-sections).
"""

from __future__ import annotations

import math

import numpy as np

from moldgen import constants as C


def _spiral_params(lay) -> np.ndarray:
    """Sample angles: outer offset's chord sagitta <= tol; no short last step."""
    fine = np.linspace(0.0, lay.phi_end, max(2000, int(lay.phi_end * 200)))
    _, _, _, kappa = lay.spiral_frame(fine)
    r = lay.r_start + lay.b * fine
    ds_dphi = np.sqrt(r * r + lay.b * lay.b)
    dturn_dphi = kappa * ds_dphi
    x = 1.0 - lay.tol / (1.0 / kappa + lay.width / 2.0)  # turn_step(), vectorised
    step = np.minimum(math.pi / 2, 2.0 * np.arccos(np.clip(x, -1.0, 1.0)))
    density = dturn_dphi / step  # segments per radian of phi
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(fine))])
    n = max(4, math.ceil(cum[-1]))
    return np.interp(np.linspace(0.0, cum[-1], n + 1), cum, fine)


def rib_sections(lay, embed: float = C.CSG_OVERLAP_MM):
    """Cross-sections of the swept rib: array (N, 4, 3) of [bottom-in, bottom-out, top-out,
    top-in] per section, z = 0 on the cavity floor, bottoms at z = -embed.

    Each section is scaled about its local centre of curvature by the area-equal factor of its
    neighbouring segments (see the module doc), so the swept footprint has the band's area.
    """
    phi = _spiral_params(lay)
    pts, tan, nrm, kap = lay.spiral_frame(phi)
    width = np.full(len(pts), lay.width)

    # per-segment area-equal scale k and centreline shift (k - 1)/kappa, averaged to vertices
    seg_len = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    seg_k = 0.5 * (kap[1:] + kap[:-1])
    turn = np.abs(seg_k) * seg_len
    fac = np.sqrt(np.where(turn > 1e-6, turn / np.sin(np.maximum(turn, 1e-6)), 1.0)) \
        + np.where(turn > 1e-6, 0.0, turn * turn / 12.0)  # area_equal_factor(), vectorised
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(np.abs(seg_k) > 1e-12, (fac - 1.0) / np.where(seg_k == 0, 1, seg_k), 0.0)
    vk = np.empty(len(pts))
    vs = np.empty(len(pts))
    vk[0], vs[0] = fac[0], shift[0]
    vk[-1], vs[-1] = fac[-1], shift[-1]
    vk[1:-1] = 0.5 * (fac[1:] + fac[:-1])
    vs[1:-1] = 0.5 * (shift[1:] + shift[:-1])

    from moldgen.geometry.channel_volume import _section_edges

    u_in, u_out, h_in, h_out = _section_edges(lay, pts, nrm, width)
    half_b = width / 2.0 + embed * lay.tan_draft

    def place(u):
        return pts + ((vk * u + vs)[:, None]) * nrm

    bi, bo = place(-half_b), place(half_b)
    to, ti = place(u_out), place(u_in)
    # the inner end face leans by the draft about its floor line (see _start_wedge)
    td = lay.tan_draft
    bi[0] -= tan[0] * embed * td
    bo[0] -= tan[0] * embed * td
    to[0] += tan[0] * h_out[0] * td
    ti[0] += tan[0] * h_in[0] * td
    # Heights stay those of the *true* edge points (from _section_edges), not of the placed
    # ones: along the true offset curve r is constant, so a chord between two vertices of
    # height h(r) integrates to exactly A h(r); re-evaluating h at the area-equal (outward
    # shifted) vertices would bias the volume by tan(theta) * (2/3) tol.
    z_b = np.full(len(pts), -embed)
    sec = np.stack([
        np.column_stack([bi, z_b]), np.column_stack([bo, z_b]),
        np.column_stack([to, h_out]), np.column_stack([ti, h_in]),
    ], axis=1)
    return sec


def sweep_mesh(sections: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closed, outward-oriented triangle mesh (vertices (4N, 3), faces) of swept quads."""
    n = len(sections)
    verts = sections.reshape(-1, 3)
    idx = np.arange(4 * n).reshape(n, 4)
    faces = []
    # Quads whose corners twist (height and width change along the inlet bend) are not planar;
    # splitting every one along the same diagonal biases the enclosed volume at first order in
    # the step, alternating the diagonal segment by segment cancels that bias.
    odd = (np.arange(n - 1) % 2).astype(bool)[:, None]
    for j in range(4):
        a = idx[:-1, j]
        b_ = idx[1:, j]
        c = idx[1:, (j + 1) % 4]
        d = idx[:-1, (j + 1) % 4]
        t1 = np.where(odd, np.column_stack([a, b_, d]), np.column_stack([a, b_, c]))
        t2 = np.where(odd, np.column_stack([b_, c, d]), np.column_stack([a, c, d]))
        faces.append(t1)
        faces.append(t2)
    s, e = idx[0], idx[-1]
    faces.append(np.array([[s[0], s[1], s[2]], [s[0], s[2], s[3]]]))
    faces.append(np.array([[e[0], e[2], e[1]], [e[0], e[3], e[2]]]))
    faces = np.concatenate(faces).astype(np.int64)
    # orient outward (the formula above is outward for this frame; assert by signed volume)
    v0, v1, v2 = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    vol = np.einsum("ij,ij->i", v0, np.cross(v1, v2)).sum() / 6.0
    if vol < 0:
        faces = faces[:, ::-1]
    return verts, faces
