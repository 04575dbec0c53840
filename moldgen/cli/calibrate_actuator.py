"""``moldgen calibrate actuator FILE.csv --design out/<name>/report.json``: fit the material scale
(and the sheet, where the data carry it) to a measured inflation curve with the section FE of
that design as built (moldgen.calibrate.actuator).

``actuator`` is a click command of the ``calibrate`` group (moldgen/cli/calibrate.py).
"""

from __future__ import annotations

import json

import click

from moldgen import constants as C


@click.command("actuator")
@click.argument("data_file", metavar="FILE.csv", type=click.Path(dir_okay=False))
@click.option("--design", "design", required=True, type=click.Path(dir_okay=False),
              help="The build's report.json (out/<name>/report.json): its spec is simulated.")
@click.option("--material", "material", default=None, metavar="NAME|FILE",
              help="The material whose moduli are scaled (a name or a material.toml, as "
                   "moldgen simulate) [the default material].")
@click.option("--mesh-size", "mesh_size", type=float, default=None,
              help=f"FE element size, mm [{C.SIM_DEFAULT_H_MM:g}].")
@click.option("--fit-sheet/--no-fit-sheet", "fit_sheet", default=None,
              help="Also fit the sheet's stiffness (default: when the design has a sheet, "
                   "if the data constrain it).")
@click.option("--out", "out", type=click.Path(file_okay=False), default=None,
              help="Write material.toml, calibrate.svg and calibrate.json into this folder.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def actuator(data_file, design, material, mesh_size, fit_sheet, out, as_json) -> None:
    """Fit the silicone's modulus scale to an actuator's measured inflation curve.

    FILE.csv columns: input_volume_ml and/or pressure_kpa, optionally phi_deg and
    dome_height_mm.
    """
    from moldgen.calibrate.actuator import calibrate_actuator
    from moldgen.calibrate.actuator_data import read_csv, spec_from_report
    from moldgen.calibrate.actuator_files import material_toml, svg
    from moldgen.errors import SpecError
    from moldgen.simulate.material import material as get_material

    h = C.SIM_DEFAULT_H_MM if mesh_size is None else mesh_size
    lo, hi = C.SIM_MESH_SIZE_RANGE_MM
    if not (lo <= h <= hi):
        raise SpecError("--mesh-size", h, f"an element size in [{lo:g}, {hi:g}] mm")
    spec = spec_from_report(design)
    data = read_csv(data_file)
    mat = get_material(material) if material else None
    err = click.get_text_stream("stderr")
    log = None if as_json else (lambda line: click.echo(line, file=err))
    fit = calibrate_actuator(spec, data, material=mat, h=h, fit_sheet=fit_sheet, log=log)
    d = fit.to_dict()
    if out:
        from moldgen.files.export import Staging

        with Staging(out) as st:
            st.add("material.toml", material_toml(fit).encode())
            st.add("calibrate.svg", svg(fit).encode())
            st.add("calibrate.json", json.dumps(d, allow_nan=False, indent=1).encode())
            st.commit()
    if as_json:
        click.echo(json.dumps(d, allow_nan=False))
    else:
        click.echo(f"{fit.spec.name}: {fit.points} load points ({data.control} control; "
                   f"compared on {', '.join(data.observed)}), {fit.fe_runs} FE runs, mesh "
                   f"{h:g} mm, {fit.elapsed_s:.1f} s")
        for c in fit.constants:
            tag = "" if c.fitted else "  (not fitted)"
            click.echo(f"  {c.name:<8} {c.value:10.5g} {c.unit:<5} 95 % [{c.low:.5g}, "
                       f"{c.high:.5g}]  start {c.start:g}{tag}")
        click.echo("  residual rms: " + ", ".join(f"{k} {v:.3g}"
                                                  for k, v in fit.residual_rms.items()))
        if out:
            click.echo(f"wrote material.toml, calibrate.svg, calibrate.json to {out}")
    for w in fit.warnings:
        click.echo(f"warning: {w}", err=True)
    for n in fit.notes:
        click.echo(f"note: {n}", err=True)
