"""The section FE's size bound (moldgen.constants.SIM_MAX_ELEMENTS, its memory): a mesh past it is
refused before it is made, in one line naming --mesh-size and the finest size that fits -- the
same line from the API, the CLI, serve and design. The count it checks is the mesh's own."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import pytest

from moldgen import constants as C
from moldgen.errors import SpecError
from moldgen.simulate import section as S
from moldgen.spec.designspec import TEMPLATES, DesignSpec, load_template

LARGE = DesignSpec(R=1000.0)                  # 29 640 elements at 1 mm, 17 388 at 1.5 mm
HUGE = DesignSpec(R=1000.0, h_s=100.0)        # past the bound even at the coarsest size


@pytest.mark.parametrize("name", TEMPLATES)
@pytest.mark.parametrize("kw", [{}, {"rin": 0.3}, {"theta": -3.0}, {"theta": 4.0},
                                {"strain_limiter": "none"}, {"R": 60.0, "h_s": 20.0}])
def test_the_count_is_the_meshs(name, kw):
    sec = S.section_from_spec(dataclasses.replace(load_template(name), **kw))
    for h in (0.37, 1.0, 1.5, 2.2, 5.0):
        assert S.section_elements(sec, h) == S.mesh_section(sec, h).t.shape[1]


@pytest.mark.parametrize("name", TEMPLATES)
def test_every_template_fits_at_every_size(name):
    sec = S.section_from_spec(load_template(name))
    lo = C.SIM_MESH_SIZE_RANGE_MM[0]
    assert S.check_elements(sec, lo) <= C.SIM_MAX_ELEMENTS     # swimmer: 17 380 at 0.2 mm


def test_a_mesh_past_the_bound_is_refused_naming_the_finest_that_fits(monkeypatch):
    sec = S.section_from_spec(LARGE)
    monkeypatch.setattr(S, "mesh_section", lambda *a, **k: pytest.fail("a mesh was made"))
    with pytest.raises(SpecError) as err:
        S.check_elements(sec, 1.0)
    msg = str(err.value)
    assert err.value.param == "--mesh-size" and "\n" not in msg
    finest = float(msg.split("at least ")[1].split(" mm")[0])
    assert S.section_elements(sec, finest) <= C.SIM_MAX_ELEMENTS
    assert S.section_elements(sec, round(finest - 0.01, 2)) > C.SIM_MAX_ELEMENTS
    assert f"{S.section_elements(sec, 1.0)} elements at 1 mm" in msg
    S.check_elements(sec, finest)                               # accepted


def test_a_section_past_the_bound_at_the_coarsest_size_is_refused_naming_the_design():
    sec = S.section_from_spec(HUGE)
    hi = C.SIM_MESH_SIZE_RANGE_MM[1]
    n = S.section_elements(sec, hi)
    assert n > C.SIM_MAX_ELEMENTS                  # the channels' 2-element floor: 30 392
    for h in (1.0, hi):
        with pytest.raises(SpecError) as err:
            S.check_elements(sec, h)
        assert err.value.param == "--R/--hs" and err.value.value == (1000.0, 100.0)
        assert f"this one has {n} at the coarsest size, {hi:g} mm" in str(err.value)


def test_predict_refuses_it_before_the_fe(monkeypatch):
    from moldgen.prediction import predict
    from moldgen.simulate import run

    monkeypatch.setenv("MOLDGEN_CACHE_DIR", "off")
    monkeypatch.setattr(run, "mesh_section", lambda *a, **k: pytest.fail("a mesh was made"))
    with pytest.raises(SpecError, match=r"^--R/--hs = \(1000\.0, 100\.0\) is invalid"):
        predict(HUGE)


def test_simulate_refuses_before_meshing(monkeypatch):
    from moldgen.simulate import run

    monkeypatch.setattr(run, "mesh_section", lambda *a, **k: pytest.fail("a mesh was made"))
    with pytest.raises(SpecError, match=r"^--mesh-size = 1\.0 is invalid: allowed at least 1\.5 mm"):
        run.simulate(LARGE, volumes=[4.0])


def test_the_cli_says_it_in_one_line(tmp_path):
    p = subprocess.run([sys.executable, "-m", "moldgen.cli", "simulate", "--R", "1000", "--volume",
                        "4"], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert p.returncode != 0
    lines = [ln for ln in p.stderr.splitlines() if ln.startswith("Error")]
    assert lines == ["Error: " + _message(LARGE, 1.0)]
    assert "Traceback" not in p.stderr and not list(tmp_path.iterdir())


def test_serve_refuses_the_run_with_the_same_line():
    from moldgen.serve.jobs import Jobs

    with pytest.raises(SpecError) as err:
        Jobs().start("volume", LARGE, [4.0])
    assert str(err.value) == _message(LARGE, 1.0)


def test_design_refuses_before_any_run(monkeypatch):
    from moldgen.design import simdesign

    monkeypatch.setattr(simdesign, "coarse_stage", lambda *a, **k: pytest.fail("a run was made"))
    with pytest.raises(SpecError) as err:
        simdesign.find_design_by_simulation(LARGE, target=10.0, at_volume=4.0)
    assert str(err.value) == _message(LARGE, 1.0)


def _message(spec, h):
    with pytest.raises(SpecError) as err:
        S.check_elements(S.section_from_spec(spec), h)
    return str(err.value)
