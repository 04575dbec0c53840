"""Stress suite: hypothesis-drawn designs over the whole valid box, invalid designs, the model at
its extremes.

Marked ``slow`` (deselected by the default run, see pyproject ``addopts``); a small slice of each
part runs by default (~5 s). Full run (~5 minutes with 2 worker processes on 2 cores)::

    python -m pytest -m slow tests/test_stress.py

1. **Valid designs** (1050 distinct moulds, >= 1000 must build): R 10-100 mm, R_in/R 0-0.8, theta -5..5 deg, every thickness,
   width, margin, draft, wall and count across its spec range, chord tolerance 0.2-0.005 mm
   (log-uniform). The strategy draws each parameter inside bounds derived from the layout
   rules (see :func:`feasible_kwargs`) and fits the port's riser, tab and bed footprint by the
   validator's own functions (:func:`fit_rules`), so nearly every draw is buildable; a design the spec or
   the layout still rejects must be rejected with a SpecError naming a known parameter, and is
   counted separately. Every built design goes through :func:`moldgen.build.build_design` --
   which runs every check of the mould issue on every part (kernel status after each CSG step,
   one body, genus, positive volume, build volume, no zero-area triangles, watertight and
   consistently wound in memory and after writing and re-reading the binary STL, 3MF round
   trip) -- and then, here: each STL re-checked from disk, the cast volume of each mould within
   ``VOLUME_RTOL`` of pi (R^2 - R_in^2) depth - channel, and the channel volume measured by CSG
   within ``VOLUME_RTOL`` of the analytic one. The full run builds in a process pool
   (``MOLDGEN_STRESS_JOBS``, default min(cores, 4)); specs are drawn by hypothesis with a fixed
   seed, so the run is reproducible and a failure prints the exact spec.
2. **Invalid designs**: one parameter out of its range (below, above, on an open bound, NaN,
   inf, wrong type) -> SpecError naming exactly that parameter; and designs that break exactly one
   layout rule (fewer than one turn, channel height, roof, tube port, draft, inlet bend, build
   volume) -> SpecError naming the parameter to change, with nothing written.
3. **Model at its extremes**: R_in/R -> 0 and -> 1, nu -> 0.5, R from 1 to 1000 mm, thin and
   thick layers, extreme moduli, steep profiles (calibrated peak clamped onto an edge, near-step
   CSV tables): finite, no floating-point or Python warnings, continuous (small input steps give
   small output steps; limits are approached), and the vectorised closed form agrees.

The counts (drawn, built, rejected, failures) and the slowest case are printed at the end of the
module (and, after a full run, written to ``out/stress-summary.md``).
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
import time
import traceback
import warnings
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, seed, settings
from hypothesis import strategies as st

from moldgen import constants as C
from moldgen.build import VOLUME_RTOL
from moldgen.errors import SpecError
from moldgen.geometry.layout import FILL_STEP_MIN_MM, MIN_BOTTOM_POUR_MM, MIN_CORE_RADIUS_MM
from moldgen.geometry.port import PORT_SOCKET_WALL_MM, PORT_WALL_MIN_MM, TUBE_PORT_INTERFERENCE_MM
from moldgen.spec.designspec import LINEAR_MODEL_NAMES, DesignSpec

REPO = Path(__file__).resolve().parents[1]
SEED = 20261213
#: Valid designs drawn by the full run; at least N_VALID_MIN of them must build.
N_VALID = 1050
N_VALID_MIN = 1000
#: Largest share of valid-box draws the layout may still reject (the strategy is feasible by
#: construction up to a few approximations, e.g. the pitch allowance near a small centre).
MAX_REJECTED_FRACTION = 0.05

#: Every parameter name a SpecError may carry: the CLI label of each spec field, and the build's
#: own options.
KNOWN_PARAMS = {f.metadata.get("cli") or f.name for f in fields(DesignSpec)} | {
    "--profile", "--model", "--parts", "--format", "--config", "--template", "--name"}

#: Statistics of the module, printed at the end (see the ``_summary`` fixture).
STATS: dict[str, dict] = {}

# --- layout rules the strategy respects (moldgen.geometry.layout) ------------------------------
MIN_W = C.MIN_CHANNEL_MM
MIN_WALL = C.MIN_SILICONE_WALL_MM
MIN_MARGIN = C.MIN_SILICONE_MARGIN_MM
MIN_ROOF = C.MIN_SILICONE_ROOF_MM
#: The pitch is raised above w + wall where the spiral's normal spacing is less than its pitch
#: (small radii); allow 30 % for it when budgeting the radial span.
PITCH_ALLOWANCE = 1.3
#: The port's riser (port + two socket walls, wider at the floor by its draft) must fit between
#: the previous turn and the rim, each MIN_WALL / MIN_MARGIN away: a window of
#: ``margin_out + pitch - MIN_WALL - MIN_MARGIN`` (pitch >= w + wall); 0.6 mm of slack for the
#: draft's widening and the riser's lean off the tangent.
RISER_EXTRA = 2.0 * PORT_SOCKET_WALL_MM + 0.6
#: The port is enclosed (PORT_WALL_MIN all round) under its riser's socket wall and roof.
PORT_H_EXTRA = C.MIN_SILICONE_ROOF_MM + PORT_SOCKET_WALL_MM + 2.0 * PORT_WALL_MIN_MM
#: The layout measures the silicone between the inlet and the previous turn, and between the
#: innermost turns, to within a few hundredths of a mm of the nominal --channel-wall, so a wall
#: within 0.1 mm of the minimum is legitimately rejected (naming --channel-wall) by either
#: check; the strategy starts 0.1 mm above the minimum (test_minimum_wall covers the band).
WALL_SLACK = 0.1
#: Half the Ultimaker 2+ bed: a mould's outer radius (R + bond margin + wall) must fit in it.
HALF_BED = min(C.ULTIMAKER2P_BUILD_MM[:2]) / 2.0


def _u(draw, lo: float, hi: float) -> float:
    """Uniform in [lo, hi] (hypothesis also tries the ends); lo if the interval is empty."""
    if not hi > lo:
        return lo
    return draw(st.floats(lo, hi, allow_nan=False, allow_infinity=False))


def _logu(draw, lo: float, hi: float) -> float:
    if not hi > lo:
        return lo
    x = draw(st.floats(math.log(lo), math.log(hi), allow_nan=False, allow_infinity=False))
    return min(hi, max(lo, math.exp(x)))


def _s_min() -> float:
    """Smallest radial span (R - R_in) that fits one turn of the narrowest channel."""
    w, port = MIN_W, MIN_W
    m_out = max(MIN_MARGIN, port + RISER_EXTRA + MIN_WALL + MIN_MARGIN - (w + MIN_WALL))
    return MIN_MARGIN + m_out + w + PITCH_ALLOWANCE * (w + MIN_WALL)


@st.composite
def feasible_kwargs(draw, tol_range=(0.005, 0.2), R_range=(10.0, 100.0), typical=False):
    """Keyword arguments of a DesignSpec inside the valid box, drawn in an order that keeps the
    layout rules satisfiable: size, cut-out, channel width, tube port, outer margin, wall,
    inner margin, then tilt, thicknesses and draft from the radial span that is left.

    ``typical`` narrows the box to everyday designs (channel 2-5 mm, tube port at most 1.5 mm
    wider than the channel, a disk or R_in >= MIN_CORE_RADIUS_MM, h_s <= 30 mm, h_f <= 10 mm): the default
    run's slice, which must stay green while the full run reports the extremes.
    """
    R = _u(draw, *R_range)
    rin_hi = min(0.8, 1.0 - (_s_min() + 0.5) / R)
    rin_lo = MIN_CORE_RADIUS_MM / R  # smaller cut-outs are rejected (the core is a printed post)
    while R * rin_lo < MIN_CORE_RADIUS_MM:  # as the validator computes R_in (R * rin)
        rin_lo = math.nextafter(rin_lo, 1.0)
    rin = draw(st.one_of(st.just(0.0), st.floats(rin_lo, max(rin_lo, rin_hi), allow_nan=False)))
    S0 = R * (1.0 - rin)
    A = PITCH_ALLOWANCE

    def budget(w, wall, m_out):  # inner margin left for a design with these choices
        return S0 - m_out - w - A * (w + wall)

    # channel width: one turn with minimal margins and wall must fit
    def m_out_min(w, port):
        return max(MIN_MARGIN, port + RISER_EXTRA + MIN_WALL + MIN_MARGIN - (w + MIN_WALL))

    w_hi = MIN_W
    for _ in range(60):  # largest w with budget(w, MIN_WALL, m_out_min(w, w)) >= MIN_MARGIN
        trial = w_hi * 1.05 + 0.01
        if trial > 30.0 or budget(trial, MIN_WALL, m_out_min(trial, trial)) < MIN_MARGIN:
            break
        w_hi = trial
    w = _u(draw, min(2.0, w_hi) if typical else MIN_W, min(5.0 if typical else 30.0, w_hi))
    # tube port (round, tube_od - interference): the riser it needs must fit the outer margin
    port_hi = MIN_W
    for _ in range(80):
        trial = port_hi * 1.05 + 0.01
        if trial > 20.0 - TUBE_PORT_INTERFERENCE_MM or \
                budget(w, MIN_WALL, m_out_min(w, trial)) < MIN_MARGIN:
            break
        port_hi = trial
    port = _u(draw, MIN_W, min(port_hi, w + 1.5) if typical else port_hi)
    tube_od = min(20.0, port + TUBE_PORT_INTERFERENCE_MM)
    port = tube_od - TUBE_PORT_INTERFERENCE_MM
    lo = m_out_min(w, port)
    m_out = _u(draw, lo, min(100.0, S0 - MIN_MARGIN - w - A * (w + MIN_WALL)))
    wall = _u(draw, MIN_WALL + WALL_SLACK, min(30.0, (S0 - MIN_MARGIN - m_out - w) / A - w))
    m_in = _u(draw, MIN_MARGIN, min(100.0, budget(w, wall, m_out)))
    half_span = 0.5 * (S0 - m_in - m_out)  # half the radial extent of the channel footprint

    theta = _u(draw, -5.0, 5.0)
    t = abs(math.tan(math.radians(theta)))
    rise = t * half_span
    h_s = _logu(draw, max(port + PORT_H_EXTRA, MIN_W + MIN_ROOF + 2.0 * rise) + 0.02,
                30.0 if typical else 100.0)
    h_c = _u(draw, MIN_W + rise + 0.005, h_s - MIN_ROOF - rise - 0.005)
    h_max = h_c + rise
    tan_hi = min((w - MIN_W) / (2.0 * max(h_max, port)), (port - MIN_W) / (2.0 * port))
    draft_hi = min(10.0, math.degrees(math.atan(max(tan_hi, 0.0))) * 0.999)
    draft_hi = min(draft_hi, 2.0)  # the riser widens by its draft: the margin above allows ~2 deg
    draft = draw(st.one_of(st.just(0.0), st.floats(0.0, max(draft_hi, 0.0), allow_nan=False)))
    # the bottom layer is cast inside the bonding nest: at most the nest clearance less its step
    bond_margin = draw(st.one_of(st.just(0.0), st.floats(
        0.0, C.NEST_CLEARANCE_MM - FILL_STEP_MIN_MM)))
    mould_wall = _u(draw, C.MIN_MOULD_WALL_MM, min(20.0, HALF_BED - R - bond_margin - 0.01))
    h_f = _logu(draw, MIN_BOTTOM_POUR_MM + C.BOND_FILM_MM, 10.0 if typical else 100.0)
    clearance = _u(draw, 0.0, 2.0)
    # the assistor (clip + finger) must fit the bed: longest finger that does, from its extent
    from types import SimpleNamespace

    from moldgen.geometry.assistor import extent

    clip = max(extent(SimpleNamespace(h_s=h_s, h_f=h_f, clearance=clearance,
                                      finger_length=0.0))[:2])
    finger_hi = min(150.0, 2.0 * HALF_BED - clip - 0.5)
    kw = dict(
        R=R, rin=rin, theta=theta, h_s=h_s, h_c=h_c, h_f=h_f,
        channel_width=w, channel_wall=wall, margin_in=m_in, margin_out=m_out, tube_od=tube_od,
        draft=draft, bond_margin=bond_margin, mould_wall=mould_wall,
        mould_floor=_u(draw, C.MIN_MOULD_WALL_MM, 20.0),
        clearance=clearance, finger_length=_u(draw, 5.0, max(5.0, finger_hi)),
        n_assistors=draw(st.integers(-1, 12)), n_fins=draw(st.integers(0, 24)),
        tolerance=_logu(draw, *tol_range),
        nu=_u(draw, 0.0, 0.5), strain=_u(draw, 0.01, 1.0),
        E_f=_logu(draw, 1.0, 1e5), E_s=_logu(draw, 1.0, 1e5),
        profile=draw(st.sampled_from(["calibrated", "uniform"])),
        # the linear models only: the on-request tiers have their own stress test
        # (tests/test_model_large.py), so this draw stream -- and N_VALID_MIN -- stay as they were
        model=draw(st.sampled_from(list(LINEAR_MODEL_NAMES))), name="stress",
    )
    return kw


#: Step by which :func:`fit_rules` moves inner margin to the outer one per --margin-out rejection.
MARGIN_STEP_MM = 0.5


def fit_rules(kw: dict) -> dict:
    """Fit a drawn design to the port rules the closed-form budget above only approximates,
    asking the validator itself (one source of truth: ``layout_from_spec`` for the riser and
    port clearances, ``moulds.mould_extent`` -- what ``printprep.preflight`` checks -- for the
    bed):

    * the riser or the port crowds the rim or the previous turn (--margin-out): move inner
      margin to the outer one, MARGIN_STEP_MM at a time, the radial span unchanged;
    * the port's tab makes a mould's footprint longer one way than 2 (R + wall) and overhangs
      the bed: thin the wall to what fits, then (at the minimum wall) shrink R by half the
      overhang, keeping R_in and taking the same off the inner margin.

    A design that then still breaks a rule is rejected naming its parameter, and counted."""
    from moldgen.geometry.layout import layout_from_spec
    from moldgen.geometry.moulds import mould_extent

    kw = dict(kw)
    bed = min(C.ULTIMAKER2P_BUILD_MM[:2])
    for _ in range(12):
        try:
            spec = DesignSpec(**kw)
            lay = layout_from_spec(spec)
        except SpecError as exc:
            room = kw["margin_in"] - MIN_MARGIN
            if exc.param != "--margin-out" or room <= 0.0:
                return kw
            step = min(MARGIN_STEP_MM, room)
            kw["margin_out"] += step
            kw["margin_in"] -= step
            continue
        over = max(max(e[:2]) for e in mould_extent(spec, lay).values()) - bed + 0.01
        if over <= 0:
            return kw
        if kw["mould_wall"] > C.MIN_MOULD_WALL_MM:
            kw["mould_wall"] = max(C.MIN_MOULD_WALL_MM, kw["mould_wall"] - over)
            continue
        shrink = over / 2.0
        if kw["margin_in"] - shrink < MIN_MARGIN:
            return kw
        R_in = kw["R"] * kw["rin"]
        kw["R"] -= shrink
        kw["rin"] = R_in / kw["R"]
        while 0.0 < kw["R"] * kw["rin"] < MIN_CORE_RADIUS_MM:
            kw["rin"] = math.nextafter(kw["rin"], 1.0)
        kw["margin_in"] -= shrink
    return kw


# --- one design through the pipeline (runs in a worker process in the full run) ----------------
def check_design(kw: dict) -> dict:
    """Build one design and run every check; never raises: returns a result record.

    status: "built" (all checks passed), "rejected" (SpecError naming a known parameter), or
    "failed" (anything else: a failed check, an exception, a rejection without a parameter).
    """
    t0 = time.perf_counter()
    rec: dict = {"kw": kw}
    try:
        from moldgen.files import checks
        from moldgen.build import build_design
        from moldgen.geometry.layout import layout_from_spec
        from moldgen.files.parts import default_parts

        try:
            spec = DesignSpec(**kw)
            lay = layout_from_spec(spec)
            with tempfile.TemporaryDirectory(prefix="moldgen-stress-") as tmp:
                out = Path(tmp) / "design"
                # every part, the coupon's mould too (it comes with the plate by default)
                rep = build_design(spec, out, force=True, verify=False,
                                   parts=default_parts(spec, plate=True)).to_dict()
                for key, part in rep["parts"].items():
                    path = out / part["file"]
                    if path.suffix == ".stl":
                        checks.check_stl_roundtrip(str(path), key,
                                                   expected_genus=part.get("genus", 0))
        except SpecError as exc:
            rec.update(status="rejected", param=exc.param, message=str(exc))
            if exc.param not in KNOWN_PARAMS or exc.param not in str(exc):
                rec.update(status="failed", error=f"rejection names no known parameter: {exc}")
            return rec
        problems = []
        for key in ("top_mould", "bottom_mould", "coupon_mould"):
            err = rep["parts"][key]["cast_volume_rel_err"]
            if not abs(err) < VOLUME_RTOL:
                problems.append(f"{key} cast volume rel err {err:.3g}")
        # the sheet's cutting outline (default construction): both files, and the sheet inside
        # its locators with the film over it
        sheet = rep["parts"]["bottom_mould"]["cavity"].get("sheet")
        if (spec.strain_limiter != "none") != bool(sheet):
            problems.append(f"sheet plan {sheet!r} for strain limiter {spec.strain_limiter}")
        if sheet:
            names = rep["parts"]["bottom_mould"].get("sheet_outline") or {}
            if sorted(names) != ["dxf", "svg"] or not all(n in rep["files"]
                                                         for n in names.values()):
                problems.append(f"sheet outline files missing: {names}")
            if not (sheet["hole_radius_mm"] < sheet["radius_mm"] <= spec.R
                    and sheet["z1_mm"] <= rep["parts"]["bottom_mould"]["cavity"]["seat_z_mm"]
                    - 0.1 + 1e-9):
                problems.append(f"sheet does not fit: {sheet}")
        from mould_helpers import measured_channel_volume

        measured = measured_channel_volume(spec, lay)
        ch_err = measured / lay.volume - 1.0
        if not abs(ch_err) < VOLUME_RTOL:
            problems.append(f"channel volume rel err {ch_err:.3g}")
        pred = rep["prediction"]
        heads = [pred[k] for k in ("phi_deg", "dome_height_mm", "cavity_volume_ml")]
        plate = [pred["plate"][k] for k in ("phi_deg", "dome_height_mm", "cavity_volume_ml")]
        if rep["as_built"].get("skipped"):   # --no-verify: no headline, the plate block only
            heads = [0.0 if v is None else v for v in heads]
        if not all(v is not None and math.isfinite(v) for v in (*heads, *plate)):
            problems.append(f"non-finite prediction {pred}")
        rec.update(triangles={k: v["triangles"] for k, v in rep["parts"].items()},
                   channel_rel_err=ch_err,
                   cast_rel_err=max(abs(rep["parts"][k]["cast_volume_rel_err"])
                                    for k in ("top_mould", "bottom_mould")))
        if problems:
            rec.update(status="failed", error="; ".join(problems))
        else:
            rec.update(status="built")
    except Exception as exc:  # noqa: BLE001 -- every other outcome is a failure to report
        rec.update(status="failed", error=f"{type(exc).__name__}: {exc}",
                   traceback=traceback.format_exc(limit=8))
    finally:
        rec["seconds"] = time.perf_counter() - t0
    return rec


def failure_kind(rec: dict) -> str:
    """The error of a failed record without its numbers (groups failures by cause)."""
    import re

    err = rec.get("error", "")
    err = re.sub(r"-?\d+(\.\d+)?(e[-+]?\d+)?", "#", err)
    return err[:120]


def _record(group: str, recs: list[dict]) -> None:
    s = STATS.setdefault(group, {"drawn": 0, "built": 0, "rejected": 0, "failed": 0,
                                 "params": {}, "slowest": None, "seconds": 0.0, "max_cast": 0.0,
                                 "max_channel": 0.0, "failures": []})
    for r in recs:
        s["drawn"] += 1
        s[r["status"]] += 1
        s["seconds"] += r["seconds"]
        if r["status"] == "rejected":
            s["params"][r["param"]] = s["params"].get(r["param"], 0) + 1
        if r["status"] == "failed":
            s["failures"].append(r)
        if r["status"] == "built":
            s["max_cast"] = max(s["max_cast"], r["cast_rel_err"])
            s["max_channel"] = max(s["max_channel"], abs(r["channel_rel_err"]))
            if s["slowest"] is None or r["seconds"] > s["slowest"]["seconds"]:
                s["slowest"] = r


def _fail_text(recs: list[dict]) -> str:
    """Failures grouped by kind: count and the first spec of each (reproducible as written)."""
    kinds: dict[str, list[dict]] = {}
    for r in recs:
        kinds.setdefault(failure_kind(r), []).append(r)
    lines = []
    for kind, rs in kinds.items():
        r = rs[0]
        lines.append(f"[{len(rs)}x] {r.get('error')}\n  spec: DesignSpec(**{r['kw']!r})\n"
                     f"{r.get('traceback', '')}")
    return f"{len(recs)} design(s) failed, {len(kinds)} kind(s):\n" + "\n".join(lines)


def geometry_key(kw: dict) -> tuple:
    """What makes two drawn designs different moulds (hypothesis re-uses values a lot)."""
    return tuple(round(float(kw[k]), 9) for k in ("R", "rin", "channel_width", "tube_od",
                                                  "theta", "tolerance"))


def draw_specs(n: int, rng_seed: int, max_draws: int = 6000, **strategy_kw) -> list[dict]:
    """n keyword dicts drawn by hypothesis from :func:`feasible_kwargs` (generate phase only,
    fixed seed: the same list every run), each a different mould (:func:`geometry_key`):
    hypothesis deliberately draws near-copies of earlier examples, so it is asked for up to
    ``max_draws`` and the first n distinct ones are kept."""
    drawn: list[dict] = []
    seen: set[tuple] = set()

    @seed(rng_seed)
    @settings(max_examples=max_draws, deadline=None, database=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(feasible_kwargs(**strategy_kw))
    def collect(kw):
        if len(drawn) >= n:
            return
        kw = fit_rules(kw)
        if geometry_key(kw) not in seen:
            seen.add(geometry_key(kw))
            drawn.append(kw)

    collect()
    return drawn


# --- 1. valid designs ---------------------------------------------------------------------------
@given(kw=feasible_kwargs(tol_range=(0.02, 0.2), R_range=(10.0, 60.0), typical=True))
@settings(max_examples=10, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
def test_valid_designs_slice(kw):
    """Default-run slice: 10 drawn everyday designs (R <= 60 mm, tolerance >= 0.02 mm, see
    ``typical``), fitted by :func:`fit_rules`, built in-process."""
    rec = check_design(fit_rules(kw))
    _record("valid designs (default slice)", [rec])
    assert rec["status"] != "failed", _fail_text([rec])


@pytest.mark.slow
def test_valid_designs_full():
    """>= 1000 distinct drawn designs over the whole valid box, built in a process pool."""
    specs = draw_specs(N_VALID, SEED)
    assert len(specs) == N_VALID, f"hypothesis drew only {len(specs)} distinct designs"
    jobs = int(os.environ.get("MOLDGEN_STRESS_JOBS", min(os.cpu_count() or 1, 4)))
    t0 = time.perf_counter()
    if jobs > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(jobs, mp_context=mp.get_context("spawn")) as ex:
            recs = list(ex.map(check_design, specs, chunksize=4))
    else:
        recs = [check_design(kw) for kw in specs]
    _record("valid designs (full)", recs)
    STATS["valid designs (full)"]["wall"] = time.perf_counter() - t0
    STATS["valid designs (full)"]["jobs"] = jobs
    failed = [r for r in recs if r["status"] == "failed"]
    assert not failed, _fail_text(failed)
    built = sum(r["status"] == "built" for r in recs)
    rejected = len(recs) - built
    assert built >= N_VALID_MIN, f"only {built} of {len(recs)} drawn designs built"
    assert rejected <= MAX_REJECTED_FRACTION * len(recs), (
        f"{rejected} of {len(recs)} draws rejected: the strategy should stay feasible")


# --- 2. invalid designs -------------------------------------------------------------------------
def _label(f) -> str:
    return f.metadata.get("cli") or f.name


NUMERIC = [f for f in fields(DesignSpec) if f.metadata.get("range") is not None]


@st.composite
def out_of_range(draw):
    """(kwargs, parameter) with exactly one field outside its range."""
    f = draw(st.sampled_from(NUMERIC))
    rng = f.metadata["range"]
    span = max(rng.hi - rng.lo, 1.0)
    bad = [float("nan"), float("inf"), -float("inf"), "3", None, True,
           rng.lo - draw(st.floats(1e-6 * span, span)), rng.hi + draw(st.floats(1e-6 * span, span))]
    if rng.lo_open:
        bad.append(rng.lo)
    if rng.hi_open:
        bad.append(rng.hi)
    if f.type in ("int", int):
        bad.append(rng.lo + 0.5)
    value = draw(st.sampled_from(bad))
    kw = {"name": "bad", f.name: value}
    if f.name == "h_c" and isinstance(value, float) and value > 0:
        kw["h_s"] = 100.0  # keep h_c < h_s from masking a range error of h_c
    return kw, _label(f)


def _expect_spec_error(kw: dict, param: str, build: bool = False) -> str:
    from moldgen.build import build_design
    from moldgen.geometry.layout import layout_from_spec

    with pytest.raises(SpecError) as info:
        spec = DesignSpec(**kw)
        layout_from_spec(spec)
        if build:
            with tempfile.TemporaryDirectory() as tmp:
                out = Path(tmp) / "design"
                try:
                    build_design(spec, out, force=True, verify=False)
                finally:
                    assert not out.exists(), "a rejected build left files behind"
    exc = info.value
    assert exc.param == param, f"expected {param}, got {exc.param}: {exc}"
    assert param in str(exc)
    return str(exc)


@given(case=out_of_range())
@settings(max_examples=40, deadline=None, derandomize=True, database=None)
def test_out_of_range_slice(case):
    kw, param = case
    _expect_spec_error(kw, param)
    _record("invalid: out of range (default slice)",
            [{"status": "rejected", "param": param, "seconds": 0.0, "kw": kw}])


@pytest.mark.slow
@given(case=out_of_range())
@settings(max_examples=600, deadline=None, database=None)
@seed(SEED)
def test_out_of_range_full(case):
    kw, param = case
    _expect_spec_error(kw, param)
    _record("invalid: out of range (full)",
            [{"status": "rejected", "param": param, "seconds": 0.0, "kw": kw}])


@st.composite
def broken_layout(draw):
    """(kwargs, parameter, build?) breaking exactly one layout rule of an otherwise valid
    swimmer-like design (R 38, h_s 9, h_c 5, 3 mm channel, 2 mm wall, 3 mm margins, 4 mm tube)."""
    base = dict(name="bad", R=38.0, h_s=9.0, h_c=5.0, theta=0.0, channel_width=3.0,
                channel_wall=2.0, margin_in=3.0, margin_out=3.0, tube_od=4.0)
    rule = draw(st.sampled_from(["turns-disk", "turns-annulus", "low-channel", "thin-roof",
                                 "tilt-low", "tilt-roof", "port-small", "port-roof", "draft",
                                 "bend", "bed"]))
    kw = dict(base)
    if rule == "turns-disk":  # r_end - r_start = R - 9 < pitch (5 mm)
        kw["R"] = draw(st.floats(1.0, 13.9))
        return kw, "--R", False
    if rule == "turns-annulus":
        kw["rin"] = draw(st.floats(1.0 - 13.9 / 38.0, 0.99))
        return kw, "--rin", False
    if rule == "low-channel":
        kw["h_c"] = draw(st.floats(0.01, 0.99))
        return kw, "--hc", False
    if rule == "thin-roof":  # h_s - h_c < 1.5 (and h_c < h_s)
        kw["h_c"] = draw(st.floats(7.51, 8.99))
        return kw, "--hc", False
    half = 0.5 * (38.0 - 3.0 - 3.0)  # half the footprint's radial extent
    if rule == "tilt-low":  # h_c = 2: the channel falls below 1 mm at one end
        kw["h_c"] = 2.0
        lo = math.degrees(math.atan(1.01 / half))
        kw["theta"] = draw(st.floats(lo, 44.0)) * draw(st.sampled_from([-1, 1]))
        return kw, "--theta", False
    if rule == "tilt-roof":  # h_c = 7: h_s - h_max < 1.5 before the channel gets low
        kw["h_c"] = 7.0
        lo = math.degrees(math.atan(0.51 / half))
        hi = math.degrees(math.atan(5.9 / half))
        kw["theta"] = draw(st.floats(lo, hi)) * draw(st.sampled_from([-1, 1]))
        return kw, "--theta", False
    if rule == "port-small":  # port = tube_od - 0.3 < 1 mm
        kw["tube_od"] = draw(st.floats(1.0, 1.29))
        return kw, "--tube-od", False
    if rule == "port-roof":  # h_s - port < 1.5 (with room for its bend)
        kw.update(h_s=9.0, margin_out=12.0)
        kw["tube_od"] = draw(st.floats(7.81, 10.0))
        return kw, "--tube-od", False
    if rule == "draft":  # rib narrower than 1 mm at its top
        kw["channel_width"] = w = draw(st.floats(1.2, 2.0))
        lo = math.degrees(math.atan((w - 1.0) / (2.0 * 5.0))) + 0.1
        kw["draft"] = draw(st.floats(lo, 10.0))
        kw["tube_od"] = 2.3  # port 2 mm: its own draft limit atan(1/4) = 14 deg is not reached
        return kw, "--draft", False
    if rule == "bend":  # the port's riser would not fit between the last turn and the rim
        kw["margin_out"] = 1.5
        kw["tube_od"] = draw(st.floats(4.5, 6.0))
        return kw, "--margin-out", False
    # the mould would not fit the Ultimaker 2+ bed (checked before any CSG)
    kw.update(R=100.0, mould_wall=draw(st.floats(11.6, 20.0)))
    return kw, "--R", True


@given(case=broken_layout())
@settings(max_examples=25, deadline=None, derandomize=True, database=None)
def test_broken_layout_slice(case):
    kw, param, build = case
    _expect_spec_error(kw, param, build)
    _record("invalid: broken layout rule (default slice)",
            [{"status": "rejected", "param": param, "seconds": 0.0, "kw": kw}])


@pytest.mark.slow
@given(case=broken_layout())
@settings(max_examples=400, deadline=None, database=None)
@seed(SEED)
def test_broken_layout_full(case):
    kw, param, build = case
    _expect_spec_error(kw, param, build)
    _record("invalid: broken layout rule (full)",
            [{"status": "rejected", "param": param, "seconds": 0.0, "kw": kw}])


@given(wall=st.floats(MIN_WALL, MIN_WALL + WALL_SLACK), w=st.floats(1.0, 5.0),
       m_in=st.floats(MIN_MARGIN, 5.0), R=st.floats(40.0, 100.0))
@settings(max_examples=40, deadline=None, derandomize=True, database=None)
def test_minimum_wall_band(wall, w, m_in, R):
    """Walls within WALL_SLACK of the minimum: accepted, or rejected naming --channel-wall."""
    from moldgen.geometry.layout import layout_from_spec

    spec = DesignSpec(R=R, channel_wall=wall, channel_width=w, margin_in=m_in,
                      tube_od=max(1.3, w + TUBE_PORT_INTERFERENCE_MM),
                      margin_out=2.0 + w + RISER_EXTRA, draft=0.0, name="w")
    try:
        lay = layout_from_spec(spec)
    except SpecError as exc:
        assert exc.param == "--channel-wall", str(exc)
        status = "rejected"
        param = exc.param
    else:
        assert lay.wall_min >= MIN_WALL - 1e-9
        status, param = "built", None
    _record("invalid: minimum-wall band (layout only)",
            [{"status": status, "param": param, "seconds": 0.0, "kw": spec.to_dict(),
              "cast_rel_err": 0.0, "channel_rel_err": 0.0, "triangles": {}}])


# --- 3. the model at its extremes ---------------------------------------------------------------
@contextlib.contextmanager
def _strict():
    """numpy floating-point errors raise (gradual underflow to 0 is allowed); Python warnings
    are errors."""
    with np.errstate(divide="raise", over="raise", invalid="raise", under="ignore"), \
            warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


@pytest.fixture
def strict_numerics():
    with _strict():
        yield


QUANT = ("phi_deg", "dome_height_mm", "cavity_volume_ml")


def _outputs(spec) -> np.ndarray:
    from moldgen.model import predict

    p = predict(spec)
    vals = [getattr(p, f"{q}_{m}") for q in QUANT for m in LINEAR_MODEL_NAMES]
    arrays = [p.u_z_mm_thin, p.u_z_mm_composite, p.r_mm]
    assert all(math.isfinite(v) for v in vals), f"non-finite prediction for {spec}: {vals}"
    assert all(np.all(np.isfinite(a)) for a in arrays), f"non-finite profile for {spec}"
    return np.array(vals)


@st.composite
def extreme_model_kwargs(draw):
    """Model inputs concentrated on the edges of their ranges."""
    tiny = st.floats(-12.0, -3.0).map(lambda e: 10.0 ** e)
    rin = draw(st.one_of(st.just(0.0), tiny, st.floats(0.0, 0.999),
                         tiny.map(lambda d: 1.0 - d)))
    nu = draw(st.one_of(st.just(0.0), st.just(0.5), tiny.map(lambda d: 0.5 - d),
                        st.floats(0.0, 0.5)))
    R = draw(st.floats(0.0, 3.0).map(lambda e: 10.0 ** e))          # 1 .. 1000 mm
    h_s = draw(st.floats(-3.0, 2.0).map(lambda e: 10.0 ** e))       # 1 um .. 100 mm
    h_f = draw(st.floats(-3.0, 2.0).map(lambda e: 10.0 ** e))
    profile = draw(st.sampled_from(["calibrated", "uniform", "paper-s1", "paper-s3"]))
    if profile == "paper-s1":
        theta = draw(st.sampled_from([-1.5, 0.0, 1.5]))
    elif profile == "paper-s3":
        theta = draw(st.sampled_from([0.0, 1.5, 3.0]))
    else:
        theta = draw(st.one_of(st.floats(-44.999, 44.999), st.sampled_from([-3.0, 4.0])))
    # a sheet needs h_f >= its thickness + the silicone over it (moldgen.spec.construction)
    limiter = draw(st.sampled_from(["paper", "silk", "none"])) if h_f >= 0.2 else "none"
    return dict(R=R, rin=rin, nu=nu, h_s=h_s, h_f=h_f, h_c=h_s / 2.0, theta=theta,
                strain_limiter=limiter,
                strain=draw(st.one_of(st.just(1.0), st.floats(1e-6, 1.0))),
                E_f=draw(st.floats(-3.0, 3.0).map(lambda e: C.ECOFLEX_0050_E_KPA * 10.0 ** e)),
                E_s=C.ECOFLEX_0050_E_KPA, profile=profile,
                model=draw(st.sampled_from(list(LINEAR_MODEL_NAMES))), name="m")


def _step(kw: dict, key: str, rel: float) -> dict | None:
    """kw with ``key`` moved by ``rel`` of its distance to the nearer range bound, up or down,
    whichever stays valid (None if the parameter cannot move: a paper-fit theta, a disk's rin)."""
    x = kw[key]
    if key == "theta" and kw["profile"].startswith("paper"):
        return None
    if key == "rin":
        if x == 0.0:
            return None
        room = min(x, 1.0 - x)
    elif key == "nu":
        room = max(min(x, 0.5 - x), 1e-3)
    elif key == "theta":
        room = 1.0
    else:
        room = x
    for sign in (1.0, -1.0):
        new = dict(kw)
        new[key] = x + sign * rel * room
        if key == "h_s":
            new["h_c"] = new["h_s"] / 2.0
        try:
            DesignSpec(**new)
        except SpecError:
            continue
        return new
    return None


def _model_case(kw: dict) -> None:
    from moldgen.model import predict_many
    from moldgen.model.vectorised import sheet_args

    spec = DesignSpec(**kw)
    base = _outputs(spec)
    # continuity: a 1e-7 relative step changes no output by more than 1e-4 relative
    for key in ("rin", "nu", "R", "h_s", "h_f", "theta", "E_f", "strain"):
        moved = _step(kw, key, 1e-7)
        if moved is None:
            continue
        out = _outputs(DesignSpec(**moved))
        rel = np.abs(out - base) / np.maximum(np.abs(base), 1e-300)
        assert np.all(rel <= 1e-4), f"jump in {key}: {kw} -> {rel.max():.3g}"
    # the vectorised closed form agrees (profiles it supports)
    if kw["profile"] in ("calibrated", "uniform"):
        vk = {k: kw[k] for k in ("R", "rin", "h_s", "h_f", "theta", "strain", "nu", "E_f",
                                 "E_s")}
        many = predict_many(**vk, **sheet_args(spec), profile=kw["profile"])
        got = np.array([float(many.get(q, m)) for q in QUANT for m in LINEAR_MODEL_NAMES])
        np.testing.assert_allclose(got, base, rtol=1e-11, atol=0,
                                   err_msg=f"predict_many differs from predict for {kw}")


@given(kw=extreme_model_kwargs())
@settings(max_examples=25, deadline=None, derandomize=True, database=None)
def test_model_extremes_slice(kw):
    with _strict():
        _model_case(kw)
    _record("model: extreme inputs (default slice)",
            [{"status": "built", "seconds": 0.0, "kw": kw, "cast_rel_err": 0.0,
              "channel_rel_err": 0.0}])


@pytest.mark.slow
@given(kw=extreme_model_kwargs())
@settings(max_examples=2000, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@seed(SEED)
def test_model_extremes_full(kw):
    with _strict():
        _model_case(kw)
    _record("model: extreme inputs (full)",
            [{"status": "built", "seconds": 0.0, "kw": kw, "cast_rel_err": 0.0,
              "channel_rel_err": 0.0}])


def _series(make, xs) -> np.ndarray:
    return np.array([_outputs(make(x)) for x in xs])


@pytest.mark.parametrize("profile", ["calibrated", "uniform"])
def test_model_limits(profile, strict_numerics):
    """The limits are approached: R_in/R -> 0 (disk), nu -> 0.5, theta across the calibrated
    peak's clamping points (-3 and 4 deg), R scaling exactly (phi ~ R, height ~ R^2, V ~ R^4 at
    fixed thickness), R_in/R -> 1 (log-log slopes of phi, height, V against 1 - R_in/R settle
    to 0, 1, 2: a thin ring)."""
    base = dict(profile=profile, theta=0.7, name="m")
    ks = np.arange(2, 13)
    # rin -> 0
    disk = _outputs(DesignSpec(**base))
    ser = _series(lambda e: DesignSpec(**base, rin=e), 10.0 ** -ks)
    rel = np.max(np.abs(ser / disk - 1.0), axis=1)
    assert np.all(rel <= 10.0 * 10.0 ** -ks.astype(float)), rel
    # nu -> 0.5
    top = _outputs(DesignSpec(**base, nu=0.5))
    ser = _series(lambda e: DesignSpec(**base, nu=0.5 - e), 10.0 ** -ks)
    rel = np.max(np.abs(ser / top - 1.0), axis=1)
    assert np.all(rel <= 10.0 * 10.0 ** -ks.astype(float)), rel
    # theta across the clamping points of the calibrated peak (continuous there)
    for th in (-3.0, 4.0):
        at = _outputs(DesignSpec(**{**base, "theta": th}))
        for e in 10.0 ** -ks:
            for sgn in (-1, 1):
                o = _outputs(DesignSpec(**{**base, "theta": th + sgn * e}))
                assert np.max(np.abs(o / at - 1.0)) <= 10.0 * e
    # R from 1 to 1000 mm at fixed thickness: exact power laws
    ref = _outputs(DesignSpec(**base, R=38.0))
    powers = np.repeat([1.0, 2.0, 4.0], 2)  # phi, height, V (thin, composite each)
    for R in np.logspace(0, 3, 13):
        o = _outputs(DesignSpec(**base, R=float(R)))
        np.testing.assert_allclose(o, ref * (R / 38.0) ** powers, rtol=1e-12)
    # rin -> 1: a thin ring
    gaps = 10.0 ** -np.arange(2, 10)
    ser = _series(lambda g: DesignSpec(**base, rin=1.0 - g), gaps)
    assert np.all(ser > 0)
    slopes = np.diff(np.log(ser), axis=0) / np.diff(np.log(gaps))[:, None]
    ring = np.array([0.0, 0.0, 1.0, 1.0, 2.0, 2.0])  # phi ~ 1, height ~ gap, V ~ gap^2
    np.testing.assert_allclose(slopes[-3:], np.tile(ring, (3, 1)), atol=1e-3)


def test_model_near_step_profiles(tmp_path, strict_numerics):
    """A CSV table with a near-vertical step (gap -> 0) converges to the exact step; the
    calibrated triangle with its peak clamped onto an edge (theta = +-44.999) is finite."""
    outs = []
    gaps = 10.0 ** -np.arange(2, 12)
    for gap in gaps:
        path = tmp_path / f"step{gap:.0e}.csv"
        path.write_text(f"r_over_R,strain\n0,0\n0.5,0\n{float(0.5 + gap)!r},0.3\n1,0.3\n")
        outs.append(_outputs(DesignSpec(profile=str(path), name="m")))
    outs = np.array(outs)
    diffs = np.max(np.abs(np.diff(outs, axis=0)) / np.abs(outs[1:]), axis=1)
    assert np.all(diffs <= 10.0 * gaps[:-1]), diffs  # a Cauchy sequence: O(gap) steps
    for th in (-44.999, 44.999):
        for rin in (0.0, 0.5, 1 - 1e-9):
            _outputs(DesignSpec(theta=th, rin=rin, name="m"))


# --- summary --------------------------------------------------------------------------------------
def _summary_text() -> str:
    lines = ["| group | drawn | built/passed | rejected (SpecError) | failed | time |",
             "|:------|------:|-------------:|---------------------:|-------:|-----:|"]
    for g, s in STATS.items():
        t = s.get("wall", s["seconds"])
        shown = f"{t:.1f} s" if t > 0 else "-"
        lines.append(f"| {g} | {s['drawn']} | {s['built']} | {s['rejected']} | {s['failed']} | "
                     f"{shown} |")
    out = ["\n".join(lines)]
    for g, s in STATS.items():
        if s["params"] and "valid designs" in g:
            out.append(f"{g}: rejections by parameter: " + ", ".join(
                f"{k} x{v}" for k, v in sorted(s["params"].items())))
        if s["failures"]:
            kinds: dict[str, list[dict]] = {}
            for r in s["failures"]:
                kinds.setdefault(failure_kind(r), []).append(r)
            for kind, rs in kinds.items():
                out.append(f"{g}: FAILED x{len(rs)}: {rs[0].get('error')}\n  e.g. "
                           f"DesignSpec(**{rs[0]['kw']!r})")
        if s["slowest"] is not None and "valid designs" in g:
            r = s["slowest"]
            kw = r["kw"]
            out.append(
                f"{g}: slowest case {r['seconds']:.2f} s -- R = {kw['R']:.4g} mm, R_in/R = "
                f"{kw['rin']:.4g}, theta = {kw['theta']:.4g} deg, tolerance = "
                f"{kw['tolerance']:.4g} mm, triangles {r['triangles']}; max cast volume rel err "
                f"{s['max_cast']:.2e}, max channel volume rel err {s['max_channel']:.2e}"
                + (f"; {s['jobs']} worker processes" if "jobs" in s else ""))
    return "\n\n".join(out)


@pytest.fixture(scope="module", autouse=True)
def _summary(request):
    yield
    if not STATS:
        return
    text = _summary_text()
    rep = request.config.pluginmanager.getplugin("terminalreporter")
    capman = request.config.pluginmanager.getplugin("capturemanager")
    if rep is not None:
        # past the output capture, like capsys.disabled(): the summary shows on passing runs too
        ctx = capman.global_and_fixture_disabled() if capman is not None else \
            contextlib.nullcontext()
        with ctx:
            rep.write_line("")
            rep.write_sep("-", "stress summary (tests/test_stress.py)")
            rep.write_line(text)
    if "valid designs (full)" in STATS:
        out = REPO / "out"
        out.mkdir(exist_ok=True)
        (out / "stress-summary.md").write_text(
            f"Stress suite (`python -m pytest -m slow tests/test_stress.py`), seed {SEED}:\n\n"
            + text + "\n")
