"""``design --by simulate`` (moldgen.design.simdesign): a target taken from a simulated design is met
from another start, as judged by an independent run of the FE; unreachable targets name the
closest design and the limit; the CLI's one JSON object and its input checks.

Small disk (R = 20 mm) on coarse meshes (fine 1.5 mm, coarse 2.5 mm) so the tests take seconds;
the swimmer acceptance run of issue 17 is the slow test at the end."""

from __future__ import annotations

import dataclasses
import json

import pytest
from click.testing import CliRunner

from moldgen.cli import main
from moldgen.design.inverse import UnreachableTarget
from moldgen.design.simdesign import find_design_by_simulation
from moldgen.design.simparams import SIM_THETA_RANGE_DEG, parse_free
from moldgen.design.simsearch import FINE_TOL_DEG
from moldgen.simulate import run
from moldgen.spec.designspec import DesignSpec, load_template

FINE, COARSE, V = 1.5, 2.5, 0.5


def _phi(spec, h=FINE, **load):
    sim = run.simulate(spec, h=h, **(load or {"volumes": [V]}))
    assert sim.stopped is None
    return sim.steps[-1].phi_deg


@pytest.fixture()
def fresh_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MOLDGEN_CACHE_DIR", str(tmp_path / "cache"))


def test_target_from_a_simulated_design_is_met_from_another_start(fresh_cache):
    # the paper's construction, where theta moves phi by ~2 deg over its range: the search's
    # numerics (with the default sheet, phi at a small volume hardly depends on theta: the
    # sensitivity is ~0.004 deg/deg here, below what a finite difference of the FE resolves)
    base = DesignSpec(R=20.0, theta=-1.5, strain_limiter="none")
    target = _phi(dataclasses.replace(base, theta=1.0, name=""))
    res = find_design_by_simulation(base, target=target, at_volume=V, h=FINE, coarse_h=COARSE,
                                    envelope=False)
    assert res.parameter == "theta"
    assert SIM_THETA_RANGE_DEG[0] <= res.spec.theta <= SIM_THETA_RANGE_DEG[1]
    assert abs(res.achieved - target) <= FINE_TOL_DEG
    # an independent run of the FE (no cache, no search) of the reported design agrees
    assert _phi(res.spec) == pytest.approx(res.achieved, abs=1e-9)
    # every fine-mesh evaluation is at the requested mesh, the coarse ones at the coarse mesh
    assert {e.h for e in res.evaluations} == {FINE, COARSE}
    # the reported sensitivity against a central difference of the FE at +-0.75 deg
    t = res.spec.theta
    fd = (_phi(dataclasses.replace(res.spec, theta=t + 0.75, name=""))
          - _phi(dataclasses.replace(res.spec, theta=t - 0.75, name=""))) / 1.5
    assert res.dphi_dtheta == pytest.approx(fd, rel=0.35)
    d = res.to_dict()
    assert d["by"] == "simulate" and d["at"] == {"kind": "volume", "value": V, "unit": "mL"}
    assert d["spec"]["theta"] == res.spec.theta and d["fe_runs"] == len(res.evaluations)


def test_unreachable_names_the_closest_design_and_the_limit(fresh_cache):
    base = DesignSpec(R=20.0, theta=-1.5)
    with pytest.raises(UnreachableTarget) as ei:
        find_design_by_simulation(base, target=5.0, at_volume=V, h=FINE, coarse_h=COARSE,
                                  envelope=False)
    msg = str(ei.value)
    assert "not reachable" in msg and "theta in [-4.5, 4.5]" in msg
    assert "end of the theta range" in msg and "--free" in msg
    # closest: the largest phi in the range, at the range end where phi is largest (phi
    # falls with theta on this design: checked independently at the two ends)
    lo, hi = SIM_THETA_RANGE_DEG
    end = lo if _phi(dataclasses.replace(base, theta=lo, name=""), h=COARSE) > \
        _phi(dataclasses.replace(base, theta=hi, name=""), h=COARSE) else hi
    assert ei.value.closest_spec.theta == end


def test_at_pressure(fresh_cache):
    base = DesignSpec(R=20.0, theta=-1.5)
    target = _phi(dataclasses.replace(base, theta=0.5, name=""), pressures=[1.0])
    res = find_design_by_simulation(base, target=target, at_pressure=1.0, h=FINE,
                                    coarse_h=COARSE, envelope=False)
    assert abs(res.achieved - target) <= FINE_TOL_DEG and res.pressure_kpa == 1.0


def test_parse_free():
    assert parse_free("") == ("theta",)
    assert parse_free("hf, sheet,channel-width,wall") == ("theta", "hf", "sheet",
                                                         "channel_width", "channel_wall")
    from moldgen.errors import SpecError
    with pytest.raises(SpecError, match="--free"):
        parse_free("rin")


@pytest.mark.parametrize("args, needle", [
    (["--target-angle", "-2", "--by", "plate", "--at-pressure", "12"], "only with --by simulate"),
    (["--target-angle", "-2", "--by", "simulate", "--at-volume", "1", "--at-pressure", "1"],
     "--at-volume/--at-pressure"),
    (["--target-volume", "2", "--by", "simulate", "--at-volume", "1"], "--target-angle"),
    (["--target-angle", "2", "--by", "plate", "--at-volume", "1"], "only with --by simulate"),
    (["--target-angle", "-2", "--by", "simulate", "--at-volume", "-1"], "--at-volume"),
    (["--target-angle", "-2", "--by", "simulate", "--at-volume", "1", "--mesh-size", "0"],
     "--mesh-size"),
    (["--target-angle", "-2", "--by", "simulate", "--at-volume", "1", "--free", "sheet",
      "--strain-limiter", "none"], "--free"),
])
def test_cli_bad_input_one_line(args, needle):
    res = CliRunner().invoke(main, ["design", "--R", "20", *args])
    assert res.exit_code != 0 and needle in res.output
    assert "Traceback" not in res.output and len(res.output.strip().splitlines()) <= 2


def test_cli_json_one_object(fresh_cache):
    target = _phi(DesignSpec(R=20.0, theta=1.0))
    res = CliRunner().invoke(main, ["design", "--R", "20", "--theta", "-1.5", "--target-angle",
                                    repr(target), "--at-volume", str(V), "--by", "simulate",
                                    "--mesh-size", str(FINE), "--coarse-mesh-size",
                                    str(COARSE), "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert abs(d["achieved"] - target) <= FINE_TOL_DEG
    env = d["as_built"]
    assert env["envelope"]["max_pressure_kpa"] > 0 and env["points"][0]["label"] == "4 mL"


@pytest.mark.slow
def test_swimmer_acceptance(fresh_cache):
    """Issue 17: swimmer at theta = +1.5 deg to 4 mL gives the target; the search from the
    template's -1.5 deg meets it within 0.5 deg by a fresh simulation (default mesh)."""
    sw = load_template("swimmer")
    target = _phi(dataclasses.replace(sw, theta=1.5, name=""), h=0.75, volumes=[4.0])
    res = find_design_by_simulation(sw, target=target, at_volume=4.0, envelope=False)
    assert abs(_phi(res.spec, h=0.75, volumes=[4.0]) - target) <= 0.5
    assert abs(res.achieved - target) <= FINE_TOL_DEG


@pytest.mark.slow
def test_design_default_is_as_built_at_a_pressure(fresh_cache):
    """Issue 23: the target is the swimmer's as-built phi at theta = +1.5 deg and 12 kPa (an
    independent pressure-controlled run at the default mesh); ``design --template swimmer
    --target-angle T --at-pressure 12 --json`` returns a spec whose own pressure run to 12 kPa
    gives T within 0.5 deg."""
    from moldgen.simulate.run import simulate

    sw = load_template("swimmer")
    target = simulate(dataclasses.replace(sw, theta=1.5, name=""), pressures=[12.0]
                      ).steps[-1].phi_deg
    res = CliRunner().invoke(main, ["design", "--template", "swimmer", "--target-angle",
                                    repr(target), "--at-pressure", "12", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    from moldgen.spec.designspec import spec_from_mapping

    spec = spec_from_mapping({k: v for k, v in d["spec"].items()
                              if k not in ("R_in", "assistor_count")})
    got = simulate(spec, pressures=[12.0]).steps[-1]
    assert got.pressure_kpa == pytest.approx(12.0)
    assert abs(got.phi_deg - target) <= 0.5


def test_a_design_that_folds_before_the_load_is_no_answer(fresh_cache):
    """Past the first critical point of a harmonic the axisymmetric phi describes a shape the
    actuator does not take (issue 24): the search counts no such design, and the refusal says
    the moulds stop doming there. The R = 20 mm disk with a whole sheet leaves the dome below
    8 kPa over the theta range (checked independently at both range ends, no cache)."""
    base = DesignSpec(R=20.0, theta=-1.5, sheet_petals=0)
    lo, hi = SIM_THETA_RANGE_DEG
    for t in (lo, hi):
        sim = run.simulate(dataclasses.replace(base, theta=t, name=""), h=COARSE,
                           pressures=[8.0])
        first = sim.stability["first"]
        assert sim.stopped is None and first is not None and first["pressure_kpa"] <= 8.0
    with pytest.raises(UnreachableTarget) as ei:
        find_design_by_simulation(base, target=2.5, at_pressure=8.0, h=FINE, coarse_h=COARSE,
                                  envelope=False)
    msg = str(ei.value)
    assert "stop doming before 8 kPa" in msg and "bifurcation (n = " in msg, msg
    assert "no longer a dome" in msg
