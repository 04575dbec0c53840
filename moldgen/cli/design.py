"""``moldgen design``: find theta (and what else the user frees) that meets a target, then build.

By default (``--by simulate``) the search runs on the moulds as built: the section FE of the
section the moulds make (moldgen.design.simdesign), the target met at ``--at-volume`` or
``--at-pressure`` (default: the design's working pressure). ``--by plate`` keeps the paper's
method: its analytic plate model with the DIC misfit (moldgen.design.inverse)."""

from __future__ import annotations

import dataclasses
import json

import click

from moldgen.cli.options import design_options, fabrication_options, spec_from_options
from moldgen.errors import SpecError
from moldgen.files.parts import FORMATS


@click.command("design")
@click.option("--target-angle", type=float, default=None,
              help="Target rim doming angle phi, degrees.")
@click.option("--target-volume", type=float, default=None, help="Target cavity volume, mL.")
@click.option("--free", "free_text", default="",
              help="Also free these (comma list): hf, rin; with --by simulate: hf, hc, "
                   "channel_width, channel_wall, sheet. theta is always free.")
@click.option("--by", "by", type=click.Choice(["simulate", "plate", "model"]),
              default="simulate",
              help="Search the moulds as built with the section FE (simulate) or with the "
                   "paper's plate model and its DIC misfit (plate; 'model' is the 0.1.x name) "
                   "[simulate].")
@click.option("--at-volume", "at_volume", type=float, default=None,
              help="With --by simulate: the input volume the target angle is met at, mL.")
@click.option("--at-pressure", "at_pressure", type=float, default=None,
              help="With --by simulate: the pressure the target angle is met at, kPa "
                   "[the design's --working-pressure].")
@click.option("--material", "material", default=None,
              help="With --by simulate: the silicone's constants (as moldgen simulate) "
                   "[marechal-yeoh].")
@click.option("--mesh-size", "mesh_size", type=float, default=None,
              help="With --by simulate: element size of the refinement and the reported "
                   "design, mm [SIM_DEFAULT_H_MM: 0.75].")
@click.option("--coarse-mesh-size", "coarse_mesh_size", type=float, default=None,
              help="With --by simulate: element size of the bracketing search, mm [1.5].")
@click.option("--envelope/--no-envelope", "envelope", default=True,
              help="With --by simulate: also run the as-built verdict of the found design "
                   "(its envelope to the working pressure, on the coarse mesh) [on].")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--build", "do_build", is_flag=True,
              help="Then build the found design exactly as 'moldgen build' would.")
@click.option("--parts", default=None, help="With --build: parts to build (as moldgen build).")
@click.option("--format", "--formats", "formats", default=None,
              help="With --build: mesh formats (as moldgen build).")
@click.option("--out", "out_dir", default=None, help="With --build: output folder.")
@click.option("--no-verify", "no_verify", is_flag=True,
              help="With --build: skip the as-built verdict (as moldgen build).")
@design_options
@fabrication_options
def design(target_angle, target_volume, free_text, by, at_volume, at_pressure, material,
           mesh_size, coarse_mesh_size, envelope, as_json, do_build, parts, formats, out_dir,
           no_verify, **kwargs) -> None:
    """Find a design that meets a target rim angle or cavity volume.

    theta is searched within the paper's calibrated range [-1.5, 3] deg under the chosen
    --model (for --model large/fe: searched with composite, then theta is refined so that the
    requested tier meets the target); the rest of the design comes from the usual options or a --template. Only the
    closed-form model runs in the search (no CSG).
    """
    from moldgen.design.inverse import find_design, parse_free

    explicit_name = kwargs.get("name")
    if by == "simulate" and target_volume is not None and target_angle is None:
        raise SpecError("--target-volume", target_volume,
                        "--target-angle with --by simulate (the default: the FE's target is "
                        "the rim angle); --by plate designs a cavity volume with the paper's "
                        "plate model")
    if by == "simulate":
        spec = _by_simulate(target_angle, target_volume, free_text, at_volume, at_pressure,
                            material, mesh_size, coarse_mesh_size, envelope, as_json, kwargs)
        if do_build:
            _build(spec, explicit_name, parts, formats, out_dir, not no_verify, material)
        return
    for opt, v in (("--at-volume", at_volume), ("--at-pressure", at_pressure),
                   ("--material", material), ("--mesh-size", mesh_size),
                   ("--coarse-mesh-size", coarse_mesh_size)):
        if v is not None:
            raise SpecError(opt, v, "only with --by simulate")
    if (target_angle is None) == (target_volume is None):
        raise SpecError("--target-angle/--target-volume", None, "exactly one of the two")
    kind, target = ("angle", target_angle) if target_angle is not None else ("volume",
                                                                             target_volume)
    base = spec_from_options(kwargs)   # profile auto: the plate model's DIC calibration
    tier = base.model
    if tier in ("large", "fe"):  # search with composite, refine the found design under the tier
        base = dataclasses.replace(base, model="composite")
    result = find_design(base, kind=kind, target=target, free=parse_free(free_text))
    if tier in ("large", "fe"):
        from moldgen.design.refine import refine

        result = refine(result, tier)
    if as_json:
        click.echo(json.dumps({**result.to_dict(), "by": "plate (the paper's Eq. 2-5, its DIC "
                               "misfit)"}, indent=None, sort_keys=True))
    else:
        click.echo("by the paper's plate model (Eq. 2-5, its DIC misfit): not the moulds as "
                   "built -- drop --by plate for that")
        _echo_table(result)
    for w in result.warnings:
        click.echo(f"warning: {w}", err=True)
    if do_build:
        _build(result.spec, explicit_name, parts, formats, out_dir, not no_verify)


def _build(spec, explicit_name, parts, formats, out_dir, verify=True, material=None) -> None:
    from moldgen.build import BuildOptions
    from moldgen.cli.build import run_build

    if explicit_name:
        spec = dataclasses.replace(spec, name=explicit_name)
    run_build(spec, BuildOptions(parts=parts, formats=formats or FORMATS, verify=verify,
                                 material=material), out_dir)


def _by_simulate(target_angle, target_volume, free_text, at_volume, at_pressure, material,
                 mesh_size, coarse_mesh_size, envelope, as_json, kwargs):
    """``--by simulate``: the section-FE search; prints the result, returns the spec."""
    from moldgen import constants as C
    from moldgen.design.simdesign import COARSE_H_MM, find_design_by_simulation
    from moldgen.design.simparams import parse_free
    from moldgen.simulate.material import DEFAULT_MATERIAL, material as get_material

    if target_volume is not None or target_angle is None:
        raise SpecError("--target-angle", target_volume and "--target-volume",
                        "--target-angle with --by simulate (the FE's target is the rim angle)")
    mat = get_material(material or DEFAULT_MATERIAL)
    base = spec_from_options(kwargs)
    if at_volume is None and at_pressure is None:   # the design's working pressure
        at_pressure = base.working_pressure
    err = click.get_text_stream("stderr")
    log = None if as_json else (lambda line: click.echo(line, file=err))
    result = find_design_by_simulation(
        base, target=target_angle, at_volume=at_volume, at_pressure=at_pressure,
        free=parse_free(free_text), material=mat,
        h=C.SIM_DEFAULT_H_MM if mesh_size is None else mesh_size,
        coarse_h=COARSE_H_MM if coarse_mesh_size is None else coarse_mesh_size,
        envelope=envelope, log=log)
    if as_json:
        click.echo(json.dumps(result.to_dict(), allow_nan=False, sort_keys=True))
    else:
        _echo_sim_table(result)
    for n in result.notes:
        click.echo(f"note: {n}", err=True)
    return result.spec


def _echo_sim_table(result) -> None:
    from moldgen.design.simparams import PARAMETERS

    s = result.spec
    d = result.to_dict()
    unit = PARAMETERS[result.parameter][1]
    rows = [
        ("target", f"phi {result.target:g} deg at {result.load.label} (section FE, moulds as "
                   f"built, {result.material})"),
        ("achieved", f"{result.achieved:.4f} deg (error {result.achieved - result.target:+.3g}"
                     f" deg) at P = {result.pressure_kpa:.4g} kPa, V_in = "
                     f"{result.input_volume_ml:.4g} mL; mesh {result.mesh_mm:g} mm"),
        ("met by", f"{result.parameter} = {d['value']:g} {unit}"),
        ("theta", f"{s.theta:g} deg"),
        ("h_f / h_c", f"{s.h_f:g} / {s.h_c:g} mm"),
        ("sensitivity", f"{result.sensitivity:+.4g} deg per {unit} of {result.parameter} "
                        f"(mesh {result.sensitivity_mesh_mm:g} mm); d phi/d theta "
                        f"{result.dphi_dtheta:+.4g}"),
        ("FE runs", f"{len(result.evaluations)} in {result.elapsed_s:.1f} s"),
        ("design name", s.name),
    ]
    env = result.envelope
    if env:
        e = env["envelope"]
        rows.append(("as built", f"{env['convex_face']} face convex; envelope to "
                                 f"{e['max_pressure_kpa']:.3g} kPa / "
                                 f"{e['max_input_volume_ml']:.3g} mL ({e['limited_by']})"))
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        click.echo(f"{k:<{width}}  {v}")


def _echo_table(result) -> None:
    from moldgen.design.inverse import QUANTITIES

    name, unit = QUANTITIES[result.kind]
    s = result.spec
    other = "thin (paper)" if s.model == "composite" else "composite"
    rows = [
        ("target", f"{result.target:g} {unit} ({'rim angle' if result.kind == 'angle' else 'cavity volume'}, {s.model} model)"),
        ("achieved", f"{result.achieved:.4f} {unit}  (error {result.achieved - result.target:+.2e})"),
        (f"same design, {other}", f"{result.achieved_other_model:.4f} {unit}"),
        ("theta", f"{s.theta:g} deg"),
        ("h_f", f"{s.h_f:g} mm"),
        ("R_in/R", f"{s.rin:g}  (R_in = {s.R_in:g} mm)"),
        ("sensitivity", f"{result.sensitivity_per_deg:+.4g} {unit} per deg of theta"),
        ("free", ", ".join(result.free)),
        ("design name", s.name),
    ]
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        click.echo(f"{k:<{width}}  {v}")
    if result.alternatives:
        click.echo("alternatives meeting the target:")
        for c in result.alternatives:
            click.echo(f"  theta = {c.theta:g} deg, h_f = {c.h_f:.4g} mm, R_in/R = {c.rin:.4g}"
                       f" -> {c.achieved:.4f} {unit}")
    click.echo(f"validity: {result.validity}")
