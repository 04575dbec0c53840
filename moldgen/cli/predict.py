"""``moldgen predict``: the moulds as built (section FE) and the plate model beside it (no CAD
kernel is imported)."""

from __future__ import annotations

import csv
import json

import click

from moldgen.cli.options import design_options, material_option, spec_from_options


def _head(s) -> str:
    return (f"R = {s.R:g} mm, R_in = {s.R_in:g} mm (R_in/R = {s.rin:g}), h_s = {s.h_s:g} mm, "
            f"h_f = {s.h_f:g} mm, h_c = {s.h_c:g} mm, theta = {s.theta:g} deg, working pressure "
            f"{s.working_pressure:g} kPa")


def as_built_table(d) -> list[str]:
    """The as-built block of ``moldgen predict``: both points side by side."""
    from moldgen.prediction import working_text

    ab = d.as_built
    h, w = d.headline, d.working
    col = "working" if d.working_limited_by is None else "envelope end"
    rows = [("input volume", "mL", h.input_volume_ml, w.input_volume_ml, "{:.3f}"),
            ("pressure", "kPa", h.pressure_kpa, w.pressure_kpa, "{:.3f}"),
            ("doming angle phi", "deg", h.phi_deg, w.phi_deg, "{:.3f}"),
            ("dome height", "mm", h.dome_height_mm, w.dome_height_mm, "{:.3f}"),
            ("cavity volume", "mL", h.cavity_volume_ml, w.cavity_volume_ml, "{:.3f}")]
    lines = [f"as built ({ab.construction}; {ab.model}): {ab.convex_face} face convex", "",
             f"{'':22s}{'unit':>6s}{h.label:>14s}{col:>16s}"]
    for label, unit, a, b, fmt in rows:
        lines.append(f"{label:22s}{unit:>6s}{fmt.format(a):>14s}{fmt.format(b):>16s}")
    lines.append("")
    lines.append(working_text(d.to_dict(with_as_built=False)["working"]) + "; envelope to "
                 f"{ab.envelope.max_pressure_kpa:.3g} kPa / {ab.envelope.max_input_volume_ml:.3g} "
                 f"mL ({ab.envelope.limited_by})")
    lines += [f"warning: {x}" for x in d.warnings]
    return lines


def plate_lines(p) -> list[str]:
    """The plate model's labelled line, its own warnings beside it, and its device outputs
    (from its composite or large tier, shown only where that tier is valid)."""
    from moldgen.prediction import plate_block, plate_text

    lines = [plate_text(plate_block(p)), f"  misfit: {p.profile} -- {p.profile_description}"]
    if any(p.valid(t) for t in p.tiers_computed()):   # warnings beside a number shown
        lines += [f"  warning (plate model): {w}" for w in p.warnings]
    if p.adhesion is not None and p.valid(p.adhesion["tier"]):
        a = p.adhesion
        lines.append(f"  adhesion ({a['tier']} plate): holding force {a['adhesion_force_n']:.2f} N,"
                     f" cavity under-pressure {a['cavity_pressure_kpa']:.3f} kPa ({a['assumes']})")
    if p.gripper is not None and p.valid(p.gripper["tier"]):
        g = p.gripper
        lines.append(f"  gripper ({g['tier']} plate): aperture {g['aperture_open_mm']:.1f} mm open "
                     f"-> {g['aperture_closed_mm']:.1f} mm closed; graspable diameters "
                     f"{g['graspable_min_mm']:.1f}-{g['graspable_max_mm']:.1f} mm")
    return lines


def _table(d) -> str:
    lines = [_head(d.spec), ""]
    if d.as_built is not None and d.headline is None:   # folds before 4 mL
        from moldgen.prediction import headline_text

        lines.append(headline_text(d.to_dict(with_as_built=False)))
    elif d.as_built is not None:
        lines += as_built_table(d)
    else:
        lines.append(f"as built: not run ({d.skipped})")
    lines.append("")
    lines += plate_lines(d.plate)
    return "\n".join(lines)


@click.command(help="Predict the doming angle, dome height and cavity volume of the moulds as "
               "built (the section FE at 4 mL and at the working pressure), with the paper's "
               "plate model beside it.")
@design_options
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--by", "by", type=click.Choice(["as-built", "plate"]), default="as-built",
              help="as-built: the moulds as built (section FE) with the plate model beside it; "
                   "plate: the paper's plate model only, no FE (no as-built headline) "
                   "[as-built].")
@click.option("--profile-out", "profile_out", type=click.Path(dir_okay=False), default=None,
              help="Write the plate model's u_z(r) (both linear tiers) to this CSV file.")
@material_option
def predict(as_json: bool, by: str, profile_out: str | None, material: str, **kwargs) -> None:
    from moldgen.prediction import predict as run

    spec = spec_from_options(kwargs)
    if by == "plate":
        d = run(spec, verify=False, skipped="--by plate: the paper's plate model only")
    else:
        from moldgen.simulate.material import load_material

        load_material(material)    # a bad name or file: one line, before the FE
        d = run(spec, material=material)
    if as_json:
        click.echo(json.dumps(d.to_json(), allow_nan=False))
    else:
        click.echo(_table(d))
    p = d.plate
    if profile_out:
        try:
            with open(profile_out, "w", newline="", encoding="utf-8") as fh:
                w = csv.writer(fh)
                w.writerow(["r_mm", "r_over_R", "u_z_mm", "u_z_mm_thin", "u_z_mm_composite"])
                for i in range(len(p.r_mm)):
                    w.writerow([f"{p.r_mm[i]:.10g}", f"{p.r_mm[i] / spec.R:.10g}",
                                f"{p.u_z_mm[i]:.10g}", f"{p.u_z_mm_thin[i]:.10g}",
                                f"{p.u_z_mm_composite[i]:.10g}"])
        except OSError as exc:
            raise click.ClickException(f"--profile-out {profile_out}: cannot write ({exc})")
        if not as_json:
            click.echo(f"wrote u_z(r) to {profile_out}")
