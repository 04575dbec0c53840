"""``moldgen simulate``: the channel-resolved hyperelastic FE of the moulded section."""

from __future__ import annotations

import json

import click

from moldgen import constants as C
from moldgen.cli.options import (design_options, fabrication_options, material_option,
                                 spec_from_options)
from moldgen.simulate.section import CHANNEL_FACES


@click.command(help="Axisymmetric finite-strain FE of the moulded cross-section under channel "
               "pressure (--pressure) or injected air (--volume, isothermal syringe).")
@design_options
@fabrication_options
@click.option("--pressure", "pressure", default=None, metavar="KPA[:KPA:STEP]",
              help="Channel gauge pressures, kPa: one value, a,b,c or start:stop:step.")
@click.option("--volume", "volume", default=None, metavar="ML[:ML:STEP]",
              help="Injected air volumes at atmospheric pressure, mL (syringe-driven).")
@material_option
@click.option("--mesh-size", "mesh_size", type=float, default=None,
              help=f"FE element size, mm [{C.SIM_DEFAULT_H_MM:g}].")
@click.option("--channel-face", "channel_face", type=click.Choice(list(CHANNEL_FACES)),
              default="bonded", help="Face the channel opens on: bonded (as moulded) or top "
              "(under a thin roof) [bonded].")
@click.option("--bond-film", "bond_film", type=float, default=None,
              help=f"Bond film thickness between the layers, mm [{C.BOND_FILM_MM:g}].")
@click.option("--top-roof", "top_roof", type=float, default=None,
              help="Roof over a --channel-face top channel, mm [h_f + bond film].")
@click.option("--stability/--no-stability", "stability", default=True,
              help="Check the axisymmetric states against the harmonics n = 1-4 (their first "
              "critical points: 'stability' in --json) [on].")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--out", "out", type=click.Path(file_okay=False), default=None,
              help="Write simulate.json, simulate.csv and simulate.svg into this directory.")
def simulate(pressure, volume, material, mesh_size, channel_face, bond_film, top_roof,
             stability, as_json, out, **kwargs) -> None:
    from moldgen.errors import SpecError
    from moldgen.simulate import output
    from moldgen.simulate.run import simulate as run

    from moldgen.simulate.material import load_material

    spec = spec_from_options(kwargs)
    material = load_material(material)
    if (pressure is None) == (volume is None):
        raise SpecError("--pressure/--volume", "both" if pressure else "neither",
                        "exactly one of --pressure KPA[:KPA:STEP] or --volume ML[:ML:STEP]")
    loads = output.parse_loads("--pressure" if pressure else "--volume", pressure or volume)
    h = C.SIM_DEFAULT_H_MM if mesh_size is None else mesh_size
    err = click.get_text_stream("stderr")
    with click.progressbar(length=1000, label="simulating", file=err,
                           show_eta=False) as bar:
        done = [0]

        def progress(frac):
            n = int(frac * 1000)
            if n > done[0]:
                bar.update(n - done[0])
                done[0] = n
        sim = run(spec, pressures=loads if pressure else None,
                  volumes=loads if volume else None, material=material, h=h,
                  channel_face=channel_face, bond=bond_film, top_roof=top_roof,
                  progress=progress, stability=stability)
    data = sim.to_dict()
    data["warnings"] = output.warnings(sim)
    if out:
        from moldgen.files.export import Staging

        with Staging(out) as st:
            for name, blob in output.files(sim).items():
                st.add(name, blob)
            st.commit()
    if as_json:
        click.echo(json.dumps(data, allow_nan=False))
    else:
        click.echo(output.table(sim))
        if out:
            click.echo(f"wrote simulate.json, simulate.csv, simulate.svg to {out}")
    if sim.stopped and as_json:  # the table already says it
        last = sim.steps[-1] if sim.steps else None
        reached = (f"; reached P = {last.pressure_kpa:.4g} kPa, V_in = "
                   f"{last.input_volume_ml:.4g} mL" if last else "")
        click.echo(f"stopped: {sim.stopped}{reached}", err=True)
