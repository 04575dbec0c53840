"""One-plate layout (moldgen.fabrication.plate): synthetic footprints, no meshes."""

from __future__ import annotations

import itertools
import random

import pytest

from moldgen import constants as C
from moldgen.errors import MoldgenError
from moldgen.fabrication.plate import (PLATE_EDGE_X_MM, PLATE_EDGE_Y_MM, PLATE_SPACING_MM, PlateError, arrange,
                           arrange_bounds)

BED = C.ULTIMAKER2P_BUILD_MM[:2]


def _check_layout(layout, footprints):
    assert {p.name for p in layout.placements} == set(footprints)
    ux0, uy0, ux1, uy1 = layout.usable
    for p in layout.placements:
        w, d = footprints[p.name]
        assert sorted((p.width, p.depth)) == pytest.approx(sorted((w, d)))
        assert (p.width, p.depth) == pytest.approx((d, w) if p.rotated else (w, d))
        x0, y0, x1, y1 = p.box
        assert ux0 - 1e-9 <= x0 and x1 <= ux1 + 1e-9, p
        assert uy0 - 1e-9 <= y0 and y1 <= uy1 + 1e-9, p
        assert 0 <= x0 and x1 <= BED[0] and 0 <= y0 and y1 <= BED[1]
    for a, b in itertools.combinations(layout.placements, 2):
        ax0, ay0, ax1, ay1 = a.box
        bx0, by0, bx1, by1 = b.box
        gap = max(bx0 - ax1, ax0 - bx1, by0 - ay1, ay0 - by1)
        assert gap >= layout.spacing - 1e-9, (a, b, gap)


def test_gripper_like_parts_fit_with_spacing():
    fp = {"top_mould": (81.0, 81.0), "bottom_mould": (81.0, 81.0),
          "assistor_1": (20.0, 52.0), "assistor_2": (20.0, 52.0), "assistor_3": (20.0, 52.0)}
    layout = arrange(fp)
    _check_layout(layout, fp)
    assert layout.spacing == PLATE_SPACING_MM
    # centred on the bed
    x0, y0, x1, y1 = layout.extent
    assert (x0 + x1) / 2 == pytest.approx(BED[0] / 2)
    assert (y0 + y1) / 2 == pytest.approx(BED[1] / 2)


def test_rotation_is_used_where_it_helps():
    # 30 x 190 strips are deeper than the 187 mm usable depth: they only fit lying along x
    fp = {f"s{i}": (30.0, 190.0) for i in range(4)}
    layout = arrange(fp)
    _check_layout(layout, fp)
    assert all(p.rotated for p in layout.placements)
    with pytest.raises(PlateError):
        arrange(fp, rotate=False)


@pytest.mark.parametrize("seed", range(20))
def test_random_footprints_never_overlap(seed):
    rng = random.Random(seed)
    fp = {f"p{i}": (rng.uniform(5, 70), rng.uniform(5, 70)) for i in range(rng.randint(1, 6))}
    try:
        layout = arrange(fp)
    except PlateError:
        # only acceptable when the parts' areas (with spacing) plainly exceed the usable area
        area = sum((w + PLATE_SPACING_MM) * (d + PLATE_SPACING_MM) for w, d in fp.values())
        assert area > 0.5 * (BED[0] - 2 * PLATE_EDGE_X_MM) * (BED[1] - 2 * PLATE_EDGE_Y_MM)
        return
    _check_layout(layout, fp)


def test_too_many_parts_error_names_parts_and_overflow():
    fp = {"top_mould": (150.0, 150.0), "bottom_mould": (150.0, 150.0)}
    with pytest.raises(MoldgenError) as exc:
        arrange(fp)
    msg = str(exc.value)
    assert "do not fit" in msg and "mm more" in msg
    assert "'bottom_mould'" in msg or "'top_mould'" in msg


def test_single_part_too_large_says_by_how_much():
    with pytest.raises(PlateError, match=r"part 'huge' \(250\.0 x 10\.0 mm\).*by 45\.0 mm"):
        arrange({"huge": (250.0, 10.0)})


def test_empty_and_degenerate_inputs():
    with pytest.raises(PlateError):
        arrange({})
    with pytest.raises(PlateError, match="empty footprint"):
        arrange({"flat": (0.0, 10.0)})


def _apply(m, p):
    x, y, z = p
    return tuple(m[i][0] * x + m[i][1] * y + m[i][2] * z + m[i][3] for i in range(3))


def _check_transforms(bounds, layout, tf):
    for name, ((x0, y0, z0), (x1, y1, z1)) in bounds.items():
        corners = [_apply(tf[name], c) for c in itertools.product((x0, x1), (y0, y1), (z0, z1))]
        p = layout[name]
        assert min(c[0] for c in corners) == pytest.approx(p.x)
        assert max(c[0] for c in corners) == pytest.approx(p.x + p.width)
        assert min(c[1] for c in corners) == pytest.approx(p.y)
        assert max(c[1] for c in corners) == pytest.approx(p.y + p.depth)
        assert min(c[2] for c in corners) == pytest.approx(0.0)
        m = tf[name]  # a proper rotation about z (det +1), never a mirror
        assert m[0][0] * m[1][1] - m[0][1] * m[1][0] == pytest.approx(1.0)


def test_transforms_put_bounds_on_the_placement():
    bounds = {"a": ((-40.0, -40.0, -3.0), (40.0, 40.0, 12.0)),
              "b": ((5.0, 10.0, 2.0), (185.0, 50.0, 8.0))}
    layout, tf = arrange_bounds(bounds)
    _check_transforms(bounds, layout, tf)
    # 40 x 190 is deeper than the usable depth: it must be turned, and the transform follows
    bounds = {"c": ((-20.0, 3.0, 1.0), (20.0, 193.0, 5.0))}
    layout, tf = arrange_bounds(bounds)
    assert layout["c"].rotated
    _check_transforms(bounds, layout, tf)


def test_part_taller_than_the_printer():
    with pytest.raises(PlateError, match="tall"):
        arrange_bounds({"tower": ((0, 0, 0), (10, 10, 300))})
