"""The spiral channel layout (numpy only): validation naming the parameter, exact volumes."""

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from moldgen import constants as C
from moldgen.errors import SpecError
from moldgen.geometry import layout as L
from moldgen.geometry import sweep as S
from moldgen.geometry.layout import LAYER_HEIGHTS_MM, MIN_GRADIENT_LAYERS
from moldgen.geometry.port import PORT_RUN_MIN_MM, PORT_WALL_MIN_MM, TUBE_PORT_INTERFERENCE_MM
from moldgen.geometry.tessellation import polygon_area
from moldgen.spec.designspec import DesignSpec
from mould_helpers import TEMPLATES, template_spec, valid_specs


def footprint_area(lay):
    sec = S.rib_sections(lay, embed=0.0)
    return abs(polygon_area(np.concatenate([sec[:, 0, :2], sec[::-1, 1, :2]])))


def analytic_footprint_area(lay):
    """w L: the spiral band (the riser and the port are separate solids)."""
    return lay.width * lay.spiral_length


@pytest.mark.parametrize("name", TEMPLATES)
def test_template_layouts(name):
    spec = template_spec(name)
    lay = L.layout_from_spec(spec)
    w = spec.channel_width
    assert lay.r_start == pytest.approx(spec.R_in + spec.margin_in + w / 2)
    assert lay.r_end == pytest.approx(spec.R - spec.margin_out - w / 2)
    assert lay.turns >= 1
    # the pitch only grows (never below w + wall) and keeps the wall along the normal
    assert lay.pitch >= w + spec.channel_wall
    assert lay.pitch <= (w + spec.channel_wall) * 1.05
    assert lay.wall_min >= spec.channel_wall - 1e-6
    # h_c is the height at mid-span of the centreline
    assert float(lay.height(lay.r_mid)) == pytest.approx(spec.h_c)
    d = lay.to_dict()
    for key in ("r_start_mm", "r_end_mm", "pitch_mm", "width_mm", "height_start_mm",
                "height_end_mm", "volume_ml", "turns"):
        assert key in d
    assert d["volume_ml"] > 0


def test_theta_sign_convention():
    neg = L.layout_from_spec(DesignSpec(theta=-1.5))
    pos = L.layout_from_spec(DesignSpec(theta=3.0))
    assert neg.height_end > neg.height_start  # taller toward the rim
    assert pos.height_end < pos.height_start  # taller toward the centre


def test_spiral_volume_is_w_integral_h():
    lay = L.layout_from_spec(DesignSpec(theta=0.0, draft=0.0))
    assert lay.spiral_volume == pytest.approx(lay.width * lay.h_c * lay.spiral_length, rel=1e-12)
    assert lay.spiral_volume_simple == pytest.approx(lay.spiral_volume, rel=1e-12)


@pytest.mark.parametrize("theta", [-6.0, -1.5, 1.5, 3.0, 6.0])
def test_curvature_term_is_bounded(theta):
    """The exact band volume differs from w * integral h ds by a curvature term that is bounded
    by |tan theta| w^3 kappa_max L / 12 (kappa_max at the inner end)."""
    lay = L.layout_from_spec(DesignSpec(theta=theta))
    _, _, _, k0 = lay.spiral_frame(0.0)
    bound = abs(lay.tan_theta) * lay.width ** 3 * float(k0) * lay.spiral_length / 12
    term = abs(lay.spiral_volume - lay.spiral_volume_simple)
    assert term <= bound
    assert term / lay.spiral_volume < 1e-3


def test_length_closed_form_matches_quadrature():
    lay = L.layout_from_spec(DesignSpec())
    phi = np.linspace(0, lay.phi_end, 200001)
    p = lay.spiral_point(phi)
    assert np.linalg.norm(np.diff(p, axis=0), axis=1).sum() == pytest.approx(lay.spiral_length,
                                                                            rel=1e-8)


@pytest.mark.parametrize("tol", [0.1, 0.05, 0.01])
def test_footprint_has_the_band_area(tol):
    lay = L.layout_from_spec(DesignSpec(theta=-1.5, tolerance=tol))
    assert footprint_area(lay) == pytest.approx(analytic_footprint_area(lay), rel=5e-5)


def test_sampling_respects_tolerance():
    """Chord sagitta of the outer offset <= tol (area-equal vertices sit <= 2/3 tol outside)."""
    tol = 0.05
    lay = L.layout_from_spec(DesignSpec(tolerance=tol))
    phi = S._spiral_params(lay)
    _, _, _, k = lay.spiral_frame(phi)
    rho = 1 / k + lay.width / 2
    turn = np.diff(phi) * np.minimum(k[1:], k[:-1]) * np.sqrt(
        (lay.r_start + lay.b * phi[1:]) ** 2 + lay.b ** 2)
    sagitta = rho[1:] * (1 - np.cos(turn / 2))
    assert sagitta.max() <= tol * 1.05


@pytest.mark.parametrize("kw, param", [
    (dict(theta=20.0), "--theta"),              # channel height <= 0 near the rim
    (dict(theta=-12.0, h_c=6.0), "--theta"),    # roof too thin near the rim
    (dict(h_s=9.0, h_c=8.0), "--hc"),           # theta = 0: roof 1 mm < 1.5 mm
    (dict(rin=0.99), "--rin"),                  # annulus too narrow for one turn
    (dict(R=12.0), "--R"),                      # disk too small for one turn
    (dict(tube_od=12.0), "--tube-od"),          # port leaves no roof
    (dict(tube_od=1.1), "--tube-od"),           # port narrower than a channel
    (dict(draft=10.0, h_c=6.0), "--draft"),              # rib top too narrow
    (dict(margin_out=1.5, tube_od=6.0), "--margin-out"),  # riser does not fit inside the rim
    (dict(tube_od=8.0), "--tube-od"),           # port cannot be enclosed in the 9 mm layer
    (dict(h_s=5.0, h_c=3.0, tube_od=3.0), "--tube-od"),  # ... nor its riser under a roof
    (dict(bond_margin=0.5), "--bond-margin"),   # bottom layer wider than the nest
    (dict(h_f=0.6), "--hf"),                    # bottom pour under the bond film too thin
])
def test_invalid_layouts_name_the_parameter(kw, param):
    with pytest.raises(SpecError) as err:
        L.layout_from_spec(DesignSpec(**kw))
    assert err.value.param == param
    assert param in str(err.value)


@pytest.mark.parametrize("kw, param", [
    (dict(theta=60.0), "--theta"), (dict(R=-3.0), "--R"), (dict(h_s=2.0, h_c=5.0), "--hc"),
])
def test_invalid_specs_name_the_parameter(kw, param):
    with pytest.raises(SpecError) as err:
        DesignSpec(**kw)
    assert err.value.param == param


def test_limits_hold_on_accepted_designs():
    lay = L.layout_from_spec(DesignSpec(theta=-1.5))
    assert lay.h_min >= C.MIN_CHANNEL_MM
    p = lay.port
    assert lay.h_s - max(lay.h_max, p.riser_height) >= C.MIN_SILICONE_ROOF_MM
    assert p.diameter == pytest.approx(4.0 - TUBE_PORT_INTERFERENCE_MM)
    # the port: enclosed all round, off the bond seam, straight for >= PORT_RUN_MIN_MM
    assert p.z - p.diameter / 2 >= PORT_WALL_MIN_MM
    assert lay.h_s - p.z - p.diameter / 2 >= PORT_WALL_MIN_MM
    assert (p.tab_width - p.diameter) / 2 >= PORT_WALL_MIN_MM
    assert p.length >= PORT_RUN_MIN_MM
    # coaxial with the channel's end: the channel runs straight on into it (no bend)
    _, t, _ = lay.end_frame()
    assert np.allclose(p.t, t)


@pytest.mark.parametrize("name, layers", [("swimmer", 5), ("adhesion", 5), ("gripper", 0)])
def test_layer_height_resolves_the_gradient(name, layers):
    """The recommended layer height is the coarsest at which the rib tops' rise spans >= 5
    layers (theta = 0: no gradient, the coarsest height)."""
    lay = L.layout_from_spec(template_spec(name))
    lh, n = lay.layer_height()
    assert lay.rib_top_rise == pytest.approx(abs(lay.tan_theta) * (2 * lay.width / 2 + lay.r_end
                                                                   - lay.r_start))
    assert n == pytest.approx(lay.rib_top_rise / lh) and n >= layers
    coarser = [h for h in LAYER_HEIGHTS_MM if h > lh]
    assert all(lay.rib_top_rise / h < MIN_GRADIENT_LAYERS for h in coarser)
    assert lay.warnings == []


def test_flat_gradient_warns():
    lay = L.layout_from_spec(DesignSpec(theta=0.2))
    assert lay.layer_height()[1] < MIN_GRADIENT_LAYERS
    assert "--theta" in lay.warnings[0]


@given(spec=valid_specs())
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.filter_too_much,
                                                                 HealthCheck.too_slow])
def test_random_layouts(spec):
    lay = L.layout_from_spec(spec)
    assert lay.turns >= 1
    assert lay.wall_min >= min(spec.channel_wall, C.MIN_SILICONE_WALL_MM) - 1e-6
    assert lay.h_min >= C.MIN_CHANNEL_MM
    # The sampled band converges to w L at second order in the chord tolerance (measured:
    # 6.5e-4, 1.8e-4, 5.3e-5, 1.3e-5 at 0.2, 0.1, 0.05, 0.025 mm on an R = 20 disk whose inner
    # edge is at r = 3 mm), hence 0.5 (tol / r_inner)^2, plus 1e-4 of margin.
    r_inner = lay.r_start - lay.width / 2
    rel = 1e-4 + 0.5 * (spec.tolerance / r_inner) ** 2
    assert footprint_area(lay) == pytest.approx(analytic_footprint_area(lay), rel=rel)
    verts, faces = S.sweep_mesh(S.rib_sections(lay))
    from moldgen.files import checks

    er = checks.edge_report(faces)
    assert er["boundary_edges"] == er["nonmanifold_edges"] == er["misoriented_edges"] == 0
    assert checks.signed_volume(verts, faces) > 0


def test_layout_imports_no_cad_kernel():
    code = ("import sys; from moldgen.geometry.layout import layout_from_spec;"
            "from moldgen.geometry.sweep import rib_sections;"
            "from moldgen.spec.designspec import DesignSpec; rib_sections(layout_from_spec(DesignSpec()));"
            "bad = [m for m in ('manifold3d', 'trimesh') if m in sys.modules]; print(bad);"
            "sys.exit(1 if bad else 0)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
