"""Hostile specs, generated from DesignSpec field metadata, through the CLI and the Python API.

Every field is drawn inside, at and beyond its range, with NaN, +-inf, huge, tiny and (for the
API) non-numeric values and wrong types; names from the name rule and from paths that would
leave the output folder. Each case ends in success or in one line naming the parameter (the
oracle of tests/fuzz_support.py); a valid spec builds watertight parts; nothing is written
outside the output folder, nothing partial inside it.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fuzz_support as F
from moldgen.errors import MoldgenError
from moldgen.spec.designspec import TEMPLATES, DesignSpec, NAME_RULE

FUZZ = dict(deadline=None, suppress_health_check=list(HealthCheck), print_blob=True)


def _sandbox() -> tempfile.TemporaryDirectory:
    return tempfile.TemporaryDirectory(prefix="moldgen-fuzz-")


def _expect_named(o: F.Outcome, changes: dict) -> None:
    """A refusal names a parameter, one of the out-of-range ones if there are any; an
    acceptance had none out of range."""
    F.assert_clean(o, changes)
    bad = F.out_of_own_range(changes)
    if o.exit_code == 0:
        assert not bad, f"accepted {changes!r} although {bad} are out of range"
        return
    line = o.error_line
    assert F.names_a_parameter(line), (changes, o.output)
    numbers = F.out_of_own_range(changes, numeric_only=True)
    if numbers:  # the spec (and click) check numbers first: one of them is named
        assert any(flag in line for flag in numbers), (numbers, line)


# 40 in the default run (each valid case runs the as-built FE: ~1 s), 3000 in the slow one
@settings(max_examples=F.examples(40, 3000), **FUZZ)
@given(changes=F.spec_changes(group="model"), template=st.sampled_from((None,) + TEMPLATES))
def test_predict_takes_any_spec_or_names_the_parameter(changes, template):
    with _sandbox() as tmp:
        args = ["predict", *(["--template", template] if template else []),
                *F.cli_args(changes)]
        expensive = F.is_expensive(changes)
        o = F.run_cli("cli predict", args, Path(tmp), outs=(),
                      time_limit_s=F.EXPENSIVE_TIME_LIMIT_S if expensive else None)
    _expect_named(o, changes)


@st.composite
def _inside(draw):
    """A few fields moved inside their ranges (valid one by one; together they may still not
    fit the printer, which must be said in one line)."""
    chosen = draw(st.lists(st.sampled_from(F.NUMERIC), min_size=1, max_size=2,
                           unique_by=lambda f: f.name))
    out = {}
    for f in chosen:
        rng = f.metadata["range"]
        if f.type in ("int", int):
            out[f.name] = draw(st.integers(int(rng.lo), int(rng.hi)))
        else:
            hi = min(rng.hi, rng.lo + 4 * max(abs(f.default), 1.0)) if rng.hi > 100 else rng.hi
            out[f.name] = draw(st.floats(rng.lo, hi, exclude_min=rng.lo_open,
                                         exclude_max=rng.hi_open, allow_nan=False))
    return out


@settings(max_examples=F.examples(6, 300), **FUZZ)
@given(changes=st.one_of(_inside(), F.spec_changes(max_fields=2)),
       name=st.one_of(st.none(), F.names()))
def test_build_top_is_watertight_or_named(changes, name):
    """``moldgen build --parts top --no-verify`` into the default ``out/<name>``: a valid spec
    gives a watertight mould; a bad one (or a bad --name) one line; files only under out/."""
    if name is not None:
        changes = {**changes, "name": name}
    with _sandbox() as tmp:
        root = Path(tmp) / "a" / "b"
        args = ["build", "--parts", "top", "--no-verify", "--format", "stl",
                *F.cli_args(changes)]
        o = F.run_cli("cli build", args, root, outs=("work/out",), build_outs=("work/out",))
        _expect_named(o, changes)
        if o.exit_code == 0:
            import trimesh

            stls = sorted((root / "work" / "out").rglob("*-top_mould.stl"))
            assert len(stls) == 1, o.output
            mesh = trimesh.load(stls[0], force="mesh")
            assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
        else:
            assert not (root / "work" / "out").exists() or not any(
                (root / "work" / "out").rglob("*")), "a refused build wrote files"


@settings(max_examples=F.examples(40), **FUZZ)
@given(changes=F.spec_changes(api=True))
def test_python_api_raises_one_line_or_builds(changes):
    """``moldgen.build(mapping, out=...)``: a BuildResult, or a MoldgenError (one line naming
    the parameter) -- never another exception type."""
    import time

    import moldgen

    with _sandbox() as tmp:
        out = Path(tmp) / "out"
        before = F.snapshot(Path(tmp))
        t0 = time.perf_counter()
        exc = None
        try:
            with F.numeric_warnings():
                moldgen.build(changes, out=out, parts="top", formats="stl", verify=False)
        except MoldgenError as e:
            exc = e
        except Exception as e:  # noqa: BLE001 -- any other type is the defect this finds
            F.tally("python api", "error", ["traceback"])
            raise AssertionError(f"{type(e).__name__} for {changes!r}: {e}") from e
        elapsed = time.perf_counter() - t0
        text = str(exc) if exc else ""
        bad = F.violations_of(1 if exc else 0, text, None, elapsed, max_lines=1)
        bad += ["escape"] if F.escapes(before, F.snapshot(Path(tmp)), ["out"]) else []
        bad += ["partial"] if F.partial_files(out) else []
        F.tally("python api", "error" if exc else "ok", bad, elapsed_s=round(elapsed, 4))
        assert not bad, (bad, changes, text)
    if exc is not None:
        assert "\n" not in text and F.names_a_parameter(text), text
        wrong = F.out_of_own_range(changes, numeric_only=True, api=True)
        if wrong:
            assert any(flag in text for flag in wrong), (wrong, text)
    else:
        assert not F.out_of_own_range(changes, api=True), changes


# --- the three defects of issue 27, by name ---------------------------------------------------
@pytest.mark.parametrize("name", ["../../escape", "a/b", "x" * 300])
def test_name_that_would_leave_the_folder_is_one_line_and_writes_nothing(tmp_path, name):
    o = F.run_cli("cli build", ["build", "--template", "swimmer", "--name", name],
                  tmp_path / "a" / "b", outs=())
    F.assert_clean(o)
    assert o.exit_code != 0
    assert F.lines_of(o.output) == [o.error_line]
    assert o.error_line.startswith("Error: --name = ") and NAME_RULE in o.error_line
    assert len(o.error_line) < 300
    assert F.snapshot(tmp_path) == {}


def test_design_toml_with_a_5000_digit_integer_is_one_line(tmp_path):
    cfg = tmp_path / "work" / "big.toml"
    cfg.parent.mkdir()
    cfg.write_text("[design]\nR = " + "7" * 5000 + "\n")
    o = F.run_cli("design toml", ["build", "--config", "big.toml"], tmp_path, outs=())
    F.assert_clean(o)
    assert o.exit_code != 0 and F.lines_of(o.output) == [o.error_line]
    assert "--R" in o.error_line and "5000 digits" in o.error_line and "[1, 1000]" in o.error_line
    assert len(o.error_line) < 200


def test_the_name_rule_is_the_servers(tmp_path):
    """One rule: the spec refuses what serve refused, with serve's words, and both take the
    same good names."""
    from moldgen.serve import inputs

    assert inputs.NAME_RULE is NAME_RULE
    for bad in ("../x", "a/b", "x" * 65, ".x", "-x", "a b"):
        with pytest.raises(MoldgenError, match="--name"):
            DesignSpec(name=bad)
        with pytest.raises(MoldgenError, match="--name"):
            inputs.spec_from_request({"name": bad})
    for good in ("x", "gripper-v2.1", "A_" + "b" * 62):
        assert DesignSpec(name=good).name == good
        assert inputs.spec_from_request({"name": good})[0].name == good
