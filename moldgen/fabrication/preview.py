"""Pictures of a design as hand-made SVG (per design, and the catalogue page's summary plots).

No plotting library: each picture is a few hundred bytes of SVG text, so the catalogue page
stays light and opens from disk in any browser.

* :func:`layout_svg` — top view of the spiral channel layout (disk or annulus).
* :func:`profile_svg` — the predicted dome profile u_z(r), mirrored to a cross-section.
* :func:`line_plot_svg` — a small x-y line chart (the catalogue's summary plots).
* :func:`write_previews` — both pictures of one design, for ``moldgen build --preview`` and for
  every catalogue design.
"""

from __future__ import annotations

import html
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence


#: Centre-line samples per spiral turn in the SVG top view (moldgen.fabrication.preview): a 3.75 deg chord on
#: a 38 mm radius deviates 0.02 mm from the arc, far below one pixel (~0.5 mm) of a thumbnail.
PREVIEW_SAMPLES_PER_TURN = 96

#: File names of the two pictures in a design's output folder.
LAYOUT_SVG = "preview_layout.svg"
PROFILE_SVG = "preview_profile.svg"

_PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b",
            "#e377c2", "#7f7f7f", "#bcbd22")
_FONT = "font-family='DejaVu Sans, Arial, sans-serif'"


def _f(x: float) -> str:
    """Compact coordinate text (SVG files stay small)."""
    s = f"{x:.2f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _esc(s: Any) -> str:
    return html.escape(str(s), quote=True)


def _points(xs: Iterable[float], ys: Iterable[float]) -> str:
    return " ".join(f"{_f(x)},{_f(y)}" for x, y in zip(xs, ys))


# ============================================================================================
# Channel layout (top view)
# ============================================================================================

def _layout_paths(spec, lay=None) -> list[tuple[list[tuple[float, float]], float]]:
    """Channel centre-lines as ``[(polyline_mm, width_mm), ...]`` from the spec's layout (or
    ``lay``, the one the build made): the spiral at the channel width, then the straight run
    on into the port (to its mouth on the tab) at the port's diameter."""
    import numpy as np

    if lay is None:
        from moldgen.geometry.layout import layout_from_spec

        lay = layout_from_spec(spec)
    n = max(32, int(lay.phi_end / (2 * math.pi) * PREVIEW_SAMPLES_PER_TURN))
    spiral = lay.spiral_point(np.linspace(0.0, lay.phi_end, n + 1))
    # the channel runs on straight into the port (riser, then the round port to its mouth)
    p = lay.port
    inlet = np.array([p.point(0.0), p.point(p.s_mouth_axis)])
    return [(spiral.tolist(), float(lay.width)), (inlet.tolist(), float(p.diameter))]


def layout_svg(spec, paths: Sequence[tuple[Sequence[Sequence[float]], float]] | None = None,
               size_px: int = 160) -> str:
    """Top view: the silicone disk (or annulus) and the spiral channel with its inlet, to scale.

    ``paths``: ``[(centre-line points (x, y) mm, width mm), ...]``; default: the spec's
    :func:`moldgen.geometry.layout.layout_from_spec`.
    """
    if paths is None:
        paths = _layout_paths(spec)
    R = float(spec.R)
    pad = 0.06 * R
    ext = R + pad
    body = [f"<circle cx='0' cy='0' r='{_f(R)}' fill='#f3e3b5' stroke='#8a6d1f' "
            f"stroke-width='{_f(R / 80)}'/>"]
    if spec.R_in > 0:
        body.append(f"<circle cx='0' cy='0' r='{_f(spec.R_in)}' fill='#ffffff' "
                    f"stroke='#8a6d1f' stroke-width='{_f(R / 80)}'/>")
    for line, width_mm in paths:
        if len(line) < 2:
            continue
        xs = [p[0] for p in line]
        ys = [-p[1] for p in line]  # SVG y points down
        body.append(f"<polyline class='channel' points='{_points(xs, ys)}' fill='none' "
                    f"stroke='#2b6cb0' stroke-opacity='0.85' stroke-width='{_f(width_mm)}' "
                    "stroke-linecap='butt' stroke-linejoin='round'/>")
    title = f"{spec.name}: channel layout (top view), R = {R:g} mm"
    return (f"<svg xmlns='http://www.w3.org/2000/svg' width='{size_px}' height='{size_px}' "
            f"viewBox='{_f(-ext)} {_f(-ext)} {_f(2 * ext)} {_f(2 * ext)}'>"
            f"<title>{_esc(title)}</title>{''.join(body)}</svg>\n")


# ============================================================================================
# Dome profile
# ============================================================================================

def profile_svg(r_mm: Sequence[float], u_z_mm: Sequence[float], R: float, R_in: float = 0.0,
                label: str = "", width_px: int = 220, height_px: int = 130) -> str:
    """The predicted dome cross-section: u_z(r) mirrored to -R..R, with the height scale.

    The vertical axis is scaled to the dome (not equal to the horizontal) so shallow domes stay
    readable; the axis labels give both scales.
    """
    r = [float(x) for x in r_mm]
    u = [float(x) for x in u_z_mm]
    pairs = sorted((a, b) for a, b in zip(r, u) if math.isfinite(a) and math.isfinite(b))
    ml, mr, mt, mb = 34.0, 8.0, 18.0, 22.0
    pw, ph = width_px - ml - mr, height_px - mt - mb
    out = [f"<svg xmlns='http://www.w3.org/2000/svg' width='{width_px}' height='{height_px}' "
           f"viewBox='0 0 {width_px} {height_px}' {_FONT} font-size='9'>",
           f"<title>{_esc(label or 'dome profile')}: predicted u_z(r)</title>",
           f"<rect x='0' y='0' width='{width_px}' height='{height_px}' fill='#ffffff'/>"]
    if not pairs:
        out.append(f"<text x='{width_px / 2}' y='{height_px / 2}' text-anchor='middle'>"
                   "no profile</text></svg>\n")
        return "".join(out)
    lo = min(0.0, min(b for _, b in pairs))
    hi = max(0.0, max(b for _, b in pairs))
    if hi - lo < 1e-9:
        hi = lo + 1.0
    Rx = max(float(R), max(abs(a) for a, _ in pairs))

    def X(x: float) -> float:
        return ml + (x + Rx) / (2 * Rx) * pw

    def Y(y: float) -> float:
        return mt + (hi - y) / (hi - lo) * ph

    # mirror: left branch (-r) and right branch (+r); an annulus leaves the hole open.
    right = [(a, b) for a, b in pairs]
    left = [(-a, b) for a, b in reversed(pairs)]
    grid = []
    for t in _ticks(lo, hi, 3):
        grid.append(f"<line x1='{_f(ml)}' x2='{_f(ml + pw)}' y1='{_f(Y(t))}' y2='{_f(Y(t))}' "
                    "stroke='#e5e5e5' stroke-width='0.6'/>"
                    f"<text x='{_f(ml - 3)}' y='{_f(Y(t) + 3)}' text-anchor='end'>{t:g}</text>")
    out += grid
    out.append(f"<line x1='{_f(X(0))}' x2='{_f(X(0))}' y1='{_f(mt)}' y2='{_f(mt + ph)}' "
               "stroke='#cccccc' stroke-dasharray='2,2' stroke-width='0.6'/>")
    for branch in (left, right):
        out.append(f"<polyline class='dome' points='{_points([X(a) for a, _ in branch], [Y(b) for _, b in branch])}' "
                   "fill='none' stroke='#c0392b' stroke-width='1.8' stroke-linejoin='round'/>")
    out.append(f"<text x='{_f(ml + pw / 2)}' y='{height_px - 6}' text-anchor='middle'>"
               f"r, mm (R = {R:g}{', R_in = %g' % R_in if R_in > 0 else ''})</text>")
    out.append(f"<text x='{_f(ml)}' y='11' font-weight='bold'>u_z(r), mm"
               f"{' — ' + _esc(label) if label else ''}</text>")
    out.append("</svg>\n")
    return "".join(out)


# ============================================================================================
# Line chart
# ============================================================================================

def _ticks(lo: float, hi: float, n: int = 5) -> list[float]:
    """About ``n`` round tick values covering [lo, hi]."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return [lo] if math.isfinite(lo) else []
    raw = (hi - lo) / max(n, 1)
    mag = 10 ** math.floor(math.log10(raw))
    step = min((m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw), default=10 * mag)
    start = math.ceil(lo / step - 1e-9) * step
    out = []
    t = start
    while t <= hi + 1e-9 * step:
        out.append(float(f"{t:.10g}") + 0.0)
        t += step
    return out


def _finite(s: Iterable[tuple[float, float]]) -> list[tuple[float, float]]:
    """The points of a series with both coordinates present and finite."""
    return [(x, y) for x, y in s
            if x is not None and y is not None and math.isfinite(x) and math.isfinite(y)]


@dataclass(frozen=True)
class _Frame:
    """The plot area (left, top, width, height in px) and the data ranges it shows."""

    ml: float
    mt: float
    pw: float
    ph: float
    x0: float
    x1: float
    y0: float
    y1: float

    def X(self, x: float) -> float:
        return self.ml + (x - self.x0) / (self.x1 - self.x0) * self.pw

    def Y(self, y: float) -> float:
        return self.mt + (self.y1 - y) / (self.y1 - self.y0) * self.ph


def _data_range(pts: Sequence[tuple[float, float]]) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) covering ``pts`` with a margin (a unit either side of a flat range)."""
    x0, x1 = min(p[0] for p in pts), max(p[0] for p in pts)
    y0, y1 = min(p[1] for p in pts), max(p[1] for p in pts)
    if x1 - x0 < 1e-12:
        x0, x1 = x0 - 1, x1 + 1
    if y1 - y0 < 1e-12:
        y0, y1 = y0 - 1, y1 + 1
    padx, pady = 0.04 * (x1 - x0), 0.08 * (y1 - y0)
    return x0 - padx, x1 + padx, y0 - pady, y1 + pady


def _axes_svg(fr: _Frame, xlabel: str, ylabel: str, height_px: int) -> list[str]:
    """Grid lines with tick labels, the plot frame and the two axis labels."""
    ml, mt, pw, ph, X, Y = fr.ml, fr.mt, fr.pw, fr.ph, fr.X, fr.Y
    out = []
    for t in _ticks(fr.x0, fr.x1, 6):
        out.append(f"<line x1='{_f(X(t))}' x2='{_f(X(t))}' y1='{_f(mt)}' y2='{_f(mt + ph)}' "
                   "stroke='#eeeeee'/>"
                   f"<text x='{_f(X(t))}' y='{_f(mt + ph + 14)}' text-anchor='middle'>{t:g}</text>")
    for t in _ticks(fr.y0, fr.y1, 5):
        out.append(f"<line x1='{_f(ml)}' x2='{_f(ml + pw)}' y1='{_f(Y(t))}' y2='{_f(Y(t))}' "
                   "stroke='#eeeeee'/>"
                   f"<text x='{_f(ml - 4)}' y='{_f(Y(t) + 4)}' text-anchor='end'>{t:g}</text>")
    out.append(f"<rect x='{_f(ml)}' y='{_f(mt)}' width='{_f(pw)}' height='{_f(ph)}' "
               "fill='none' stroke='#888888'/>")
    out.append(f"<text x='{_f(ml + pw / 2)}' y='{height_px - 8}' text-anchor='middle'>"
               f"{_esc(xlabel)}</text>")
    out.append(f"<text transform='translate(14 {_f(mt + ph / 2)}) rotate(-90)' "
               f"text-anchor='middle'>{_esc(ylabel)}</text>")
    return out


def _series_svg(fr: _Frame, series: Mapping[str, Sequence[tuple[float, float]]],
                dashed: set[str]) -> tuple[list[str], dict[str, str]]:
    """Each series' line and markers; and the colour given to each base label (legend order)."""
    X, Y = fr.X, fr.Y
    out: list[str] = []
    colours: dict[str, str] = {}
    for label, s in series.items():
        base = label.split(" (")[0]
        colour = colours.setdefault(base, _PALETTE[len(colours) % len(_PALETTE)])
        good = sorted(_finite(s))
        dash = " stroke-dasharray='5,3'" if label in dashed else ""
        if len(good) > 1:
            out.append(f"<polyline points='{_points([X(x) for x, _ in good], [Y(y) for _, y in good])}' "
                       f"fill='none' stroke='{colour}' stroke-width='1.6'{dash}/>")
        for x, y in good:
            out.append(f"<circle cx='{_f(X(x))}' cy='{_f(Y(y))}' r='2.6' fill='{colour}'/>")
    return out, colours


def _legend_svg(fr: _Frame, legend: Sequence[str], colours: Mapping[str, str]) -> list[str]:
    """One legend entry (a line in the colour, then the label) per base label, right of the plot."""
    out = []
    for i, base in enumerate(legend):
        ly = fr.mt + 8 + 15 * i
        lx = fr.ml + fr.pw + 10
        out.append(f"<line x1='{_f(lx)}' x2='{_f(lx + 16)}' y1='{_f(ly)}' y2='{_f(ly)}' "
                   f"stroke='{colours[base]}' stroke-width='2'/>"
                   f"<text x='{_f(lx + 20)}' y='{_f(ly + 4)}' font-size='10'>{_esc(base)}</text>")
    return out


def line_plot_svg(series: Mapping[str, Sequence[tuple[float, float]]], xlabel: str,
                  ylabel: str, title: str = "", width_px: int = 460, height_px: int = 300,
                  dashed: Iterable[str] = ()) -> str:
    """Lines with markers, one per series (label -> [(x, y), ...]), with axes and a legend.

    Series named ``"label (variant)"`` share the colour and legend entry of ``label``; those in
    ``dashed`` are drawn dashed (e.g. the thin model next to the composite one).
    """
    pts = [p for s in series.values() for p in _finite(s)]
    ml, mr, mt, mb = 52.0, 12.0, 26.0, 40.0
    # one legend entry per colour: "label (variant)" series share the colour of "label"
    legend = list(dict.fromkeys(k.split(" (")[0] for k in series))
    legend_w = min(200, 30 + 6 * max(len(k) for k in legend)) if legend else 0
    pw = width_px - ml - mr - legend_w
    ph = height_px - mt - mb
    out = [f"<svg xmlns='http://www.w3.org/2000/svg' class='plot' width='{width_px}' "
           f"height='{height_px}' viewBox='0 0 {width_px} {height_px}' {_FONT} font-size='11'>",
           f"<title>{_esc(title or ylabel + ' vs ' + xlabel)}</title>",
           f"<rect x='0' y='0' width='{width_px}' height='{height_px}' fill='#ffffff'/>"]
    if title:
        out.append(f"<text x='{_f(ml)}' y='16' font-weight='bold' font-size='12'>"
                   f"{_esc(title)}</text>")
    if not pts:
        out.append(f"<text x='{_f(ml + pw / 2)}' y='{_f(mt + ph / 2)}' text-anchor='middle'>"
                   "no data</text></svg>\n")
        return "".join(out)
    fr = _Frame(ml, mt, pw, ph, *_data_range(pts))
    out += _axes_svg(fr, xlabel, ylabel, height_px)
    lines, colours = _series_svg(fr, series, set(dashed))
    out += lines
    out += _legend_svg(fr, legend, colours)
    out.append("</svg>\n")
    return "".join(out)


# ============================================================================================
# One design's pictures
# ============================================================================================

def preview_files(spec, layout: Any = None, prediction: Any = None) -> dict[str, bytes]:
    """``{LAYOUT_SVG: bytes, PROFILE_SVG: bytes}``: the two pictures of one design, from the
    build's channel layout and prediction (each computed from ``spec`` when omitted: the
    profile then from :func:`reference_picture`, the same picture at a tenth of the cost)."""
    if prediction is None:   # the design's one prediction: the moulds as built
        prediction = reference_picture(spec)
    r, u = _profile_arrays(prediction)
    phi = _get(prediction, "phi_deg")
    if phi is None and not _get(prediction, "tiers"):
        phi = _get(prediction, "phi_deg_composite")
    label = f"φ = {phi:.1f}°" if isinstance(phi, (int, float)) and math.isfinite(phi) else ""
    if label and _get(prediction, "label"):
        label = f"{label}, {_get(prediction, 'label')}"
    return {LAYOUT_SVG: layout_svg(spec, _layout_paths(spec, layout)).encode("utf-8"),
            PROFILE_SVG: profile_svg(r, u, spec.R, spec.R_in, label).encode("utf-8")}


def reference_picture(spec) -> dict[str, Any]:
    """What the profile picture draws of ``spec`` (``DesignPrediction.picture_input``): the
    dome profile at the headline's 4 mL point, which the verdict's 4 mL leg and its stability
    scan alone give bitwise (``verdict.reference_dome``; the working point is not drawn) --
    else, where that state is no dome or has no profile, from the whole prediction."""
    from moldgen.simulate.verdict import reference_dome

    step, fold = reference_dome(spec)
    if fold is None and step.bottom_profile:
        r, u = step.bottom_profile
        return {"r_mm": list(r), "u_z_mm": list(u), "phi_deg": step.phi_deg,
                "label": "as built"}
    from moldgen.prediction import predict

    return predict(spec).picture_input()


def write_previews(spec, out_dir: str | os.PathLike, prediction: Any = None
                   ) -> dict[str, Path]:
    """Write :func:`preview_files` into ``out_dir`` (atomically); ``{"layout": path,
    "profile": path}``. ``moldgen build --preview`` makes them inside the build instead."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    from moldgen.files import export

    with export.Staging(out) as st:  # both pictures, atomically
        for name, data in preview_files(spec, prediction=prediction).items():
            st.add(name, data)
        st.commit()
    return {"layout": out / LAYOUT_SVG, "profile": out / PROFILE_SVG}


def _get(obj: Any, name: str) -> Any:
    return obj.get(name) if isinstance(obj, Mapping) else getattr(obj, name, None)


def _profile_arrays(prediction: Any) -> tuple[list[float], list[float]]:
    r = _get(prediction, "r_mm")
    u = _get(prediction, "u_z_mm")
    if r is None or u is None:
        return [], []
    return [float(x) for x in r], [float(x) for x in u]
