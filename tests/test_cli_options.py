"""The commands' design options come from DesignSpec field metadata (one source)."""

from __future__ import annotations

import dataclasses

from click.testing import CliRunner

from moldgen.cli import main
from moldgen.cli.options import DESIGN_OPTIONS, FAB_OPTIONS
from moldgen.spec.designspec import DesignSpec


def _flags(command: str) -> set[str]:
    from moldgen.cli import COMMANDS  # noqa: F401  (the table the lazy group reads)

    cmd = main.get_command(None, command)
    return {opt for p in cmd.params for opt in p.opts}


def test_every_spec_field_is_an_option_of_build_and_design():
    fields = dataclasses.fields(DesignSpec)
    assert {f.name for f in fields} == {fld for _, fld, _, _ in DESIGN_OPTIONS + FAB_OPTIONS}
    for command in ("build", "design"):
        assert {f.metadata["cli"] for f in fields} <= _flags(command)
    model = {f.metadata["cli"] for f in fields if f.metadata["group"] == "model"}
    fab = {f.metadata["cli"] for f in fields if f.metadata["group"] == "fabrication"}
    assert model <= _flags("predict") and not fab & _flags("predict")


def test_help_states_range_and_default_from_the_metadata():
    out = CliRunner().invoke(main, ["build", "--help"], terminal_width=200).output
    for f in dataclasses.fields(DesignSpec):
        rng = f.metadata.get("range")
        if rng is not None:
            assert str(rng) in " ".join(out.split()), f.name
    assert "[38]" in out and "[derived from the parameters]" in out


def test_option_range_error_names_the_flag():
    res = CliRunner().invoke(main, ["predict", "--theta", "50"])
    assert res.exit_code != 0 and "--theta" in res.output and "Traceback" not in res.output
