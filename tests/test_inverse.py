"""Inverse design: found designs meet the target under both models; unreachable targets are
reported with the closest value; the search is deterministic.

Independent check: every found design is re-evaluated with the scalar ``predict(spec)`` route
(per-design Profile objects, not the broadcast arrays the search uses). Tolerance: theta is
rounded to THETA_ROUND_DEG, so the achieved value may miss the target by at most
|d value / d theta| * THETA_ROUND_DEG / 2 (plus round-off).
"""

from __future__ import annotations

import functools

import json

import pytest
from click.testing import CliRunner

from moldgen.cli import main
from moldgen.design.inverse import THETA_ROUND_DEG, UnreachableTarget, find_design, parse_free
from moldgen.model import predict
from moldgen.spec.profiles import CALIBRATED_THETA_RANGE_DEG
from moldgen.spec.designspec import DesignSpec as _DesignSpec

#: The paper's construction (no sheet): the targets below are the paper's angles, which the
#: plate model reaches for the paper's layers; with a sheet it domes ~3x more (tests of the
#: construction: tests/test_construction.py).
DesignSpec = functools.partial(_DesignSpec, strain_limiter="none")


def _tol(result) -> float:
    return abs(result.sensitivity_per_deg) * THETA_ROUND_DEG / 2 + 1e-9 * result.target


@pytest.mark.parametrize("model", ["composite", "thin"])
@pytest.mark.parametrize("target", [13.0, 13.5, 14.2])
def test_angle_target_met_under_both_models(model, target):
    base = DesignSpec(model=model)
    res = find_design(base, kind="angle", target=target)
    lo, hi = CALIBRATED_THETA_RANGE_DEG
    assert lo <= res.spec.theta <= hi
    check = predict(res.spec)
    assert abs(check.phi_deg - target) <= _tol(res)
    assert res.achieved == pytest.approx(check.phi_deg, rel=1e-12)
    # the other model's value is reported for the same design
    other = check.phi_deg_thin if model == "composite" else check.phi_deg_composite
    assert res.achieved_other_model == pytest.approx(other, rel=1e-12)


@pytest.mark.parametrize("model", ["composite", "thin"])
def test_volume_target_met(model):
    import dataclasses

    base = DesignSpec(R=28.0, h_f=3.0, model=model)
    ends = [predict(dataclasses.replace(base, theta=t)).cavity_volume_ml
            for t in CALIBRATED_THETA_RANGE_DEG]
    target = 0.3 * ends[0] + 0.7 * ends[1]   # inside the range the theta sweep spans
    res = find_design(base, kind="volume", target=target)
    check = predict(res.spec)
    assert abs(check.cavity_volume_ml - target) <= _tol(res)


def test_acceptance_13_5_reachable_under_both_models_at_rin_0():
    for model in ("composite", "thin"):
        res = find_design(DesignSpec(rin=0.0, model=model), kind="angle", target=13.5)
        assert abs(res.achieved - 13.5) < 0.1
        assert abs(predict(res.spec).phi_deg - 13.5) <= _tol(res)


def test_unreachable_target_names_closest_and_remedy():
    with pytest.raises(UnreachableTarget) as info:
        find_design(DesignSpec(), kind="angle", target=85.0)
    err = info.value
    # closest achievable = the maximum over the calibrated theta range, at theta = -1.5 deg
    best = predict(DesignSpec(theta=-1.5)).phi_deg
    assert err.closest == pytest.approx(best, rel=1e-12)
    msg = str(err)
    assert "85" in msg and "not reachable" in msg and "strain" in msg


def test_free_parameters_each_alternative_meets_target():
    res = find_design(DesignSpec(), kind="angle", target=13.5, free=("theta", "hf"))
    assert res.alternatives, "h_f free gives a family of solutions"
    for c in (res.spec, *res.alternatives):
        theta, h_f = (c.theta, c.h_f)
        val = predict(DesignSpec(theta=theta, h_f=h_f)).phi_deg
        assert abs(val - 13.5) < 1e-3


def test_search_is_deterministic():
    a = find_design(DesignSpec(), kind="angle", target=12.0, free=("theta", "hf"))
    b = find_design(DesignSpec(), kind="angle", target=12.0, free=("theta", "hf"))
    assert a.to_dict() == b.to_dict()


def test_parse_free():
    assert parse_free("hf,rin") == ("theta", "hf", "rin")
    assert parse_free("") == ("theta",)
    with pytest.raises(Exception, match="--free"):
        parse_free("R")


def test_cli_design_json_and_errors():
    runner = CliRunner()
    r = runner.invoke(main, ["design", "--by", "plate", "--strain-limiter", "none", "--target-angle", "13.5", "--rin", "0", "--json"])
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert abs(data["achieved"] - 13.5) < 0.1
    r = runner.invoke(main, ["design", "--by", "plate", "--strain-limiter", "none", "--target-angle", "85"])
    assert r.exit_code != 0
    assert "not reachable" in r.output and "Traceback" not in r.output
    r = runner.invoke(main, ["design", "--by", "plate"])
    assert r.exit_code != 0 and "--target-angle" in r.output


def test_design_build_equals_plain_build(tmp_path):
    """--build builds the found design exactly as 'moldgen build' would: same resolved spec,
    byte-identical STLs (3MF carries a random UUID, so it is compared by its object list)."""
    runner = CliRunner()
    a, b = tmp_path / "design", tmp_path / "plain"
    r = runner.invoke(main, ["design", "--by", "plate", "--strain-limiter", "none", "--target-angle", "13.5",
                             "--rin", "0", "--build", "--no-verify", "--out", str(a),
                             "--tolerance", "0.2"])
    assert r.exit_code == 0, r.output
    found = json.loads((a / "report.json").read_text())
    theta = found["spec"]["theta"]
    r = runner.invoke(main, ["build", "--no-verify", "--strain-limiter", "none", "--theta",
                             repr(theta), "--rin", "0", "--out", str(b), "--tolerance", "0.2"])
    assert r.exit_code == 0, r.output
    plain = json.loads((b / "report.json").read_text())
    assert found["spec"] == plain["spec"]
    # --no-verify: no as-built headline; the plate block is the paper's model it was found by
    assert found["prediction"]["phi_deg"] is None
    assert abs(found["prediction"]["plate"]["phi_deg"] - 13.5) < 0.1
    for key, part in plain["parts"].items():
        assert found["parts"][key]["sha256"] == part["sha256"], key
