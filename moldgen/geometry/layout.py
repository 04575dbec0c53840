"""The spiral channel: centreline and validation (its cross-sections and analytic volume are
:mod:`moldgen.geometry.channel_volume`, the swept rib :mod:`moldgen.geometry.sweep`).

numpy only (no CAD kernel): ``moldgen predict``-like callers and the tests can use it cheaply.

Geometry (all mm; the cast's bonded face is z = 0, the channel rises to z = h):

* **Centreline.** Archimedean spiral ``r(phi) = r_start + b phi`` (counter-clockwise, ``b =
  pitch / 2 pi``, pitch ``p ~ channel_width + channel_wall``), from ``r_start = R_in +
  margin_in + w/2`` at phi = 0 to ``r_end = R - margin_out - w/2`` -- the spiral ends at a
  *fractional* turn exactly at the outer margin, so both margins hold as given and no area is
  wasted; the number of turns is ``(r_end - r_start) / p`` and must be >= 1. The pitch is
  raised slightly above ``w + wall`` where needed so that the wall measured along the normal
  (not radially) is never below ``channel_wall`` (see :func:`_pitch_for_wall`).
  The channel then runs straight on along the spiral's end tangent into the **port riser**
  and the sealed round tube port (:mod:`moldgen.geometry.port`).
* **Band.** The channel footprint is the centreline offset by ``u`` in ``[-w/2, w/2]`` along the
  true normal; ends are cut perpendicular. With ``(s, u) -> c(s) + u n(s)`` the area element is
  ``(1 + u kappa) du ds``, so the band's area is exactly ``w L`` and its volume is
  ``integral (A + kappa M_u) ds`` with A and M_u the area and first moment (in u) of the
  cross-section -- ``w integral h ds`` plus a curvature term ``kappa M_u`` that vanishes for
  theta = 0 and is bounded by ``|tan theta| w^3 kappa_max / 12`` per unit length.
* **Height.** ``h(r) = h_c - tan(theta) (r - r_mid)`` with ``r_mid = (r_start + r_end) / 2``:
  **h_c is measured at the mid-span radius of the spiral's centreline**, so the channel volume
  stays comparable across theta. theta < 0: taller toward the rim.
* **Draft.** With a draft angle the rib (the channel's negative) narrows upward: the channel is
  ``w`` wide on the bonded face and ``w - 2 h tan(draft)`` at its roof. The rib's inner end
  face leans by the draft too.

Tessellation: the centreline is sampled so that the outer offset's chord sagitta is within the
chord tolerance, and every cross-section is scaled about the local centre of curvature by the
area-equal factor ``sqrt(a / sin a)`` (a = turning angle per segment), so the swept polygon has
the band's exact area (see :mod:`moldgen.geometry.tessellation`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from moldgen import constants as C
from moldgen.errors import SpecError
from moldgen.geometry.channel_volume import _spiral_volume, _start_wedge
from moldgen.geometry.port import PortLayout

#: Smallest cut-out radius of an annulus, mm: its core is a printed post, and a post under 2 mm
#: across (five 0.4 mm lines) neither prints solid nor survives demoulding.
MIN_CORE_RADIUS_MM = 1.0
#: Smallest fill-level ledge in the bottom mould (between the bottom layer and the nest): half
#: a line still prints as a visible step in the wall.
FILL_STEP_MIN_MM = 0.2
#: Least poured thickness of the bottom layer (h_f less the bond film): thinner Ecoflex pours
#: do not level out over the floor's layer lines before they gel.
MIN_BOTTOM_POUR_MM = 0.5
#: Layer heights offered for the top mould, coarsest first (Cura's Ultimaker 2+ profiles).
LAYER_HEIGHTS_MM = (0.2, 0.15, 0.1, 0.06)
#: The rib tops' rise (the theta gradient) should span at least this many layers; with fewer
#: the printed staircase is the gradient (a 0.34 mm rise at 0.2 mm is two steps).
MIN_GRADIENT_LAYERS = 5
#: The rib (spiral, bend, port) is sampled no coarser than this fraction of the spiral's inner
#: edge radius. The swept band's volume error is ~0.16 (tol / r_inner)^2 (measured, see
#: tests/test_layout.py); on a small disk (inner edge ~1.5 mm) a 0.17 mm tolerance gave 0.23 %,
#: over the 0.2 % the report promises; with 1/16 that case measures 0.14 %. Typical designs
#: (inner edge >= 3 mm) are unaffected at the default 0.05 mm.
RIB_TOL_PER_INNER_RADIUS = 1.0 / 16.0



@dataclass(frozen=True)
class Spiral:
    """The spiral channel's centreline and height law (no derived or validated values)."""

    R: float
    R_in: float
    h_s: float
    width: float
    wall: float
    pitch: float
    r_start: float
    r_end: float
    h_c: float
    tan_theta: float
    tan_draft: float
    tol: float
    turns: float
    phi_end: float

    # --- basic curves ---
    @property
    def b(self) -> float:
        return self.pitch / (2.0 * math.pi)

    @property
    def r_mid(self) -> float:
        return 0.5 * (self.r_start + self.r_end)

    def height(self, r):
        """Channel height h(r), mm (scalar or array)."""
        return self.h_c - self.tan_theta * (np.asarray(r, dtype=float) - self.r_mid)

    @property
    def height_start(self) -> float:
        return float(self.height(self.r_start))

    @property
    def height_end(self) -> float:
        return float(self.height(self.r_end))

    # --- centreline samples -------------------------------------------------------------
    def spiral_point(self, phi):
        phi = np.asarray(phi, dtype=float)
        r = self.r_start + self.b * phi
        return np.stack([r * np.cos(phi), r * np.sin(phi)], axis=-1)

    def spiral_frame(self, phi):
        """(point, unit tangent, outward unit normal, signed curvature) at phi."""
        phi = np.asarray(phi, dtype=float)
        b = self.b
        r = self.r_start + b * phi
        c, s = np.cos(phi), np.sin(phi)
        p = np.stack([r * c, r * s], axis=-1)
        d = np.stack([b * c - r * s, b * s + r * c], axis=-1)
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        n = np.stack([d[..., 1], -d[..., 0]], axis=-1)  # right normal = outward
        kappa = (r * r + 2 * b * b) / (r * r + b * b) ** 1.5
        return p, d, n, kappa

    def end_frame(self):
        p, t, n, _ = self.spiral_frame(self.phi_end)
        return p, t, n



@dataclass(frozen=True)
class ChannelLayout(Spiral):
    """The validated channel of one spec: the spiral, its derived values and the port."""

    wall_min: float
    h_min: float
    h_max: float
    spiral_length: float
    spiral_volume: float
    spiral_volume_simple: float
    port: PortLayout | None  # None only for a spiral-only layout (check_inlet_clearance=False)

    @property
    def inlet_volume(self) -> float:
        return self.port.volume if self.port is not None else 0.0

    @property
    def volume(self) -> float:
        """Channel volume inside the cavity (spiral + riser + port), mm^3."""
        return self.spiral_volume + self.inlet_volume

    @property
    def inlet_angle_deg(self) -> float:
        """Polar angle of the port's mouth on the rim (where the tube leaves the actuator)."""
        return self.port.mouth_angle_deg()

    @property
    def rib_top_rise(self) -> float:
        """How far the rib tops rise over the spiral: the theta gradient the printer must draw."""
        return self.h_max - self.h_min

    def layer_height(self) -> tuple[float, float]:
        """(recommended layer height, layers the rib-top rise spans at it): the coarsest of
        LAYER_HEIGHTS_MM giving >= MIN_GRADIENT_LAYERS, else the finest."""
        rise = self.rib_top_rise
        if rise <= 1e-9:
            return LAYER_HEIGHTS_MM[0], 0.0
        for lh in LAYER_HEIGHTS_MM:
            if rise / lh >= MIN_GRADIENT_LAYERS:
                return lh, rise / lh
        lh = LAYER_HEIGHTS_MM[-1]
        return lh, rise / lh

    @property
    def warnings(self) -> list[str]:
        lh, n = self.layer_height()
        if self.rib_top_rise > 1e-9 and n < MIN_GRADIENT_LAYERS:
            return [f"top_mould: the rib tops rise only {self.rib_top_rise:.2f} mm over the "
                    f"spiral ({n:.1f} layers even at {lh:g} mm): the printed staircase, not the "
                    f"theta gradient, sets the channel heights; raise |--theta| or --R, or "
                    f"print the ribs with a finer nozzle/adaptive layers"]
        return []

    def to_dict(self) -> dict:
        """The report's ``channel`` section."""
        lh, layers = self.layer_height()
        return {
            "r_start_mm": self.r_start,
            "r_end_mm": self.r_end,
            "r_mid_mm": self.r_mid,
            "pitch_mm": self.pitch,
            "width_mm": self.width,
            "wall_min_mm": self.wall_min,
            "turns": self.turns,
            "length_mm": self.spiral_length,
            "height_start_mm": self.height_start,
            "height_end_mm": self.height_end,
            "height_mid_mm": self.h_c,
            "height_min_mm": self.h_min,
            "height_max_mm": self.h_max,
            "roof_min_mm": self.h_s - max(self.h_max, self.port.riser_height),
            "draft_deg": math.degrees(math.atan(self.tan_draft)),
            "port_width_mm": self.port.diameter,
            "port_height_mm": self.port.diameter,
            "inlet_angle_deg": self.inlet_angle_deg,
            "rib_top_rise_mm": self.rib_top_rise,
            "layer_height_mm": lh,
            "rib_top_layers": layers,
            "volume_ml": self.volume / 1000.0,
            "spiral_volume_ml": self.spiral_volume / 1000.0,
            "inlet_volume_ml": self.inlet_volume / 1000.0,
            "curvature_term_ml": (self.spiral_volume - self.spiral_volume_simple) / 1000.0,
        }


# --------------------------------------------------------------------------------------------
def layout_from_spec(spec, *, check_inlet_clearance: bool = True,
                     with_port: bool = True) -> ChannelLayout:
    """Compute and validate the channel of a :class:`~moldgen.spec.designspec.DesignSpec`.

    Raises :class:`~moldgen.errors.SpecError` naming the parameter to change when the spiral
    has fewer than one turn, overlaps itself or folds, when a channel height, roof, wall or the
    tube port leaves its limits. ``check_inlet_clearance=False`` validates the spiral alone
    (for models of the axisymmetric section): the port, the nest and the pour are not checked,
    and ``port`` is None when the port would not fit. ``with_port=False`` (with
    ``check_inlet_clearance=False``: the axisymmetric section, which has no port) does not lay
    the port out at all (``port`` None).
    """
    fab = check_inlet_clearance
    w = spec.channel_width
    R, R_in = spec.R, spec.R_in
    if spec.is_annulus and R_in < MIN_CORE_RADIUS_MM:
        raise SpecError("--rin", spec.rin,
                        f"0 (a disk) or a cut-out radius R_in >= {MIN_CORE_RADIUS_MM:g} mm "
                        f"(here R_in = {R_in:.3g} mm): the core is a printed post",
                        f"use --rin 0 or >= {MIN_CORE_RADIUS_MM / R:.3g}")
    if fab and spec.bond_margin > C.NEST_CLEARANCE_MM - FILL_STEP_MIN_MM + 1e-12:
        raise SpecError("--bond-margin", spec.bond_margin,
                        f"<= {C.NEST_CLEARANCE_MM - FILL_STEP_MIN_MM:g} mm (the bottom layer is "
                        f"cast inside the bonding nest, {C.NEST_CLEARANCE_MM:g} mm wider than the "
                        f"top layer, below a {FILL_STEP_MIN_MM:g} mm fill-level step)")
    if fab and spec.h_f - C.BOND_FILM_MM < MIN_BOTTOM_POUR_MM - 1e-12:
        raise SpecError("--hf", spec.h_f,
                        f">= {MIN_BOTTOM_POUR_MM + C.BOND_FILM_MM:g} mm for a cast layer (the "
                        f"bottom layer is poured {C.BOND_FILM_MM:g} mm thinner than h_f for the "
                        f"bond film, and pours under {MIN_BOTTOM_POUR_MM:g} mm do not level)")
    r_start = R_in + spec.margin_in + w / 2.0
    r_end = R - spec.margin_out - w / 2.0
    pitch = _pitch_for_wall(r_start, r_end, w, spec.channel_wall)
    turns = (r_end - r_start) / pitch
    size_param = "--rin" if spec.is_annulus else "--R"
    if turns < 1.0:
        span = f"{R_in:g}..{R:g} mm" if spec.is_annulus else f"0..{R:g} mm"
        raise SpecError(
            size_param, spec.rin if spec.is_annulus else R,
            f"a design whose spiral makes >= 1 turn (this one fits {max(turns, 0):.2f} turns of "
            f"pitch {pitch:g} mm in {span} after margins)",
            ("lower --rin" if spec.is_annulus else "raise --R")
            + ", or narrow --channel-width/--channel-wall/--margin-in/--margin-out")

    tan_theta = math.tan(math.radians(spec.theta))
    tan_draft = math.tan(math.radians(spec.draft))
    spiral = Spiral(
        R=R, R_in=R_in, h_s=spec.h_s, width=w, wall=spec.channel_wall, pitch=pitch,
        r_start=r_start, r_end=r_end, h_c=spec.h_c, tan_theta=tan_theta, tan_draft=tan_draft,
        tol=min(spec.tolerance, RIB_TOL_PER_INNER_RADIUS * (r_start - w / 2.0)),
        turns=turns, phi_end=2.0 * math.pi * turns)

    # --- folding offsets (curvature radius < w/2), worst at the inner end ---
    _, _, _, k0 = spiral.spiral_frame(0.0)
    if 1.0 / float(k0) <= w / 2.0:
        raise SpecError("--channel-width", w,
                        f"< {2.0 / float(k0):.3g} mm (twice the spiral's curvature radius at its "
                        "inner end; wider channels fold)", "raise --margin-in or narrow the channel")

    # --- wall between turns, measured along the normal (worst on the innermost turn) ---
    wall_min = _min_turn_gap(spiral) - w
    if wall_min < C.MIN_SILICONE_WALL_MM:
        raise SpecError("--channel-wall", spec.channel_wall,
                        f"a pitch that leaves >= {C.MIN_SILICONE_WALL_MM:g} mm of silicone between "
                        f"turns (the innermost turn leaves {wall_min:.2f} mm: the spiral's normal "
                        "spacing is less than its pitch near the centre)",
                        "raise --channel-wall or --margin-in")

    # --- heights, over the whole footprint (edges included) ---
    r_lo, r_hi = r_start - w / 2.0, r_end + w / 2.0
    hs = spiral.height(np.array([r_lo, r_hi]))
    h_min, h_max = float(hs.min()), float(hs.max())
    h_param = "--theta" if spec.theta != 0.0 else "--hc"
    h_value = spec.theta if spec.theta != 0.0 else spec.h_c
    if h_min < C.MIN_CHANNEL_MM:
        raise SpecError(h_param, h_value,
                        f"a channel >= {C.MIN_CHANNEL_MM:g} mm high everywhere (it falls to "
                        f"{h_min:.2f} mm at r = {r_lo if hs[0] < hs[1] else r_hi:.1f} mm)",
                        "reduce |--theta| or raise --hc")
    if spec.h_s - h_max < C.MIN_SILICONE_ROOF_MM:
        raise SpecError(h_param, h_value,
                        f"a roof >= {C.MIN_SILICONE_ROOF_MM:g} mm over the channel (h_s - h_max = "
                        f"{spec.h_s - h_max:.2f} mm; h_max = {h_max:.2f} mm)",
                        "reduce |--theta|, lower --hc or raise --hs")
    top_w = w - 2.0 * h_max * tan_draft
    if top_w < C.MIN_CHANNEL_MM:
        raise SpecError("--draft", spec.draft,
                        f"a rib still >= {C.MIN_CHANNEL_MM:g} mm wide at its top ({top_w:.2f} mm)",
                        "reduce --draft or widen the channel")

    from moldgen.geometry.port import port_layout

    port = None
    if fab or with_port:
        try:
            port = port_layout(spec, spiral)
        except SpecError:
            if fab:
                raise
    vol, simple = _spiral_volume(spiral)
    return ChannelLayout(
        **{f.name: getattr(spiral, f.name) for f in fields(Spiral)},
        wall_min=wall_min, h_min=h_min, h_max=h_max, spiral_length=spiral_length(spiral),
        spiral_volume=vol - _start_wedge(spiral), spiral_volume_simple=simple, port=port)


# --- validation helpers ---------------------------------------------------------------------
def _pitch_for_wall(r_start: float, r_end: float, w: float, wall: float) -> float:
    """Pitch whose *normal* spacing between turns is at least ``w + wall`` everywhere.

    The radial spacing of an Archimedean spiral is its pitch p, but the spacing along the
    normal is ``~ p cos(alpha)`` with ``tan(alpha) = p / (2 pi r)``: about 1.5 % less on the
    innermost turn of a disk design. Starting from ``p = w + wall`` the pitch is raised by the
    shortfall until the innermost turn keeps the requested wall (2-3 fixed-point steps), so
    ``--channel-wall`` is the minimum silicone wall, not a nominal one.
    """
    pitch = w + wall
    if r_end - r_start < 2.0 * pitch:  # fewer than ~2 turns: let the turn check decide
        probe_end = r_start + 2.0 * pitch
    else:
        probe_end = r_end
    for _ in range(8):
        turns = (probe_end - r_start) / pitch
        probe = Spiral(R=probe_end, R_in=0.0, h_s=0.0, width=w, wall=wall, pitch=pitch,
                       r_start=r_start, r_end=probe_end, h_c=0.0, tan_theta=0.0, tan_draft=0.0,
                       tol=1.0, turns=turns, phi_end=2.0 * math.pi * turns)
        short = (w + wall) - _min_turn_gap(probe)
        if short <= 1e-9:
            break
        pitch += short + 1e-9
    return pitch


def _min_turn_gap(lay: Spiral) -> float:
    """Smallest centreline distance between adjacent turns, along the inner turn's normal.

    For points p on the innermost turn, Newton-solve for t where p + t n lies on the next turn
    (radius ``r_start + b (angle + 2 pi)`` at its polar angle); worst case is near the centre,
    where the normal leans furthest from radial and the spacing is ``~ p cos(alpha) < p``.
    """
    n = 64
    phi = np.linspace(0.0, min(2.0 * math.pi, lay.phi_end - 2.0 * math.pi), n)
    p, _, nn, _ = lay.spiral_frame(phi)

    def f(t):
        q = p + t[:, None] * nn
        ang = np.arctan2(q[:, 1], q[:, 0])
        ang = phi + (np.mod(ang - phi + math.pi, 2.0 * math.pi) - math.pi)
        return np.linalg.norm(q, axis=1) - (lay.r_start + lay.b * (ang + 2.0 * math.pi))

    t = np.full(n, lay.pitch)
    for _ in range(50):
        ft = f(t)
        df = (f(t + 1e-6) - ft) / 1e-6
        step = ft / df
        t = t - step
        if np.max(np.abs(step)) < 1e-10:
            break
    return float(t.min())


def spiral_length(lay: Spiral) -> float:
    """Arc length of the Archimedean centreline, closed form."""
    b = lay.b

    def F(r):
        q = math.hypot(r, b)
        return (r * q + b * b * math.log(r + q)) / (2.0 * b)

    return F(lay.r_end) - F(lay.r_start)
