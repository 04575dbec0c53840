"""``moldgen measure PHOTO... --marker-mm MM``: phi, the convex face, the dome height and the
profile from edge-on photos with the kit's ArUco marker (moldgen.measure); ``--kit DIR`` writes
the photo kit instead (sheet, stand, instructions)."""

from __future__ import annotations

import json
from pathlib import Path

import click

from moldgen import constants as C


@click.command("measure")
@click.argument("photos", nargs=-1, metavar="PHOTO...", type=click.Path(dir_okay=False))
@click.option("--marker-mm", "marker_mm", type=float, default=None,
              help="The printed marker's side, mm (measure it on the print; the kit states it).")
@click.option("--conditions", "conditions", type=click.Path(dir_okay=False), default=None,
              help="CSV photo,pressure_kpa or photo,input_volume_ml: one row per photo.")
@click.option("--views", "views", type=click.IntRange(1, 2), default=1,
              help="2: the photos come in pairs, two views a quarter turn apart at one "
                   "condition; says whether the actuator is still axisymmetric [1].")
@click.option("--design", "design", type=click.Path(dir_okay=False), default=None,
              help="A build's report.json: compare with its section FE at each condition "
                   "(profile RMS) and draw both on the photo.")
@click.option("--material", "material", default=None, metavar="NAME|FILE",
              help="The material of the --design FE (as moldgen simulate) [the default].")
@click.option("--mesh-size", "mesh_size", type=float, default=1.5,
              help="FE element size of the --design comparison, mm [1.5].")
@click.option("--distance-mm", "distance_mm", type=float, default=None,
              help="Camera to actuator, mm, if known [the kit's least, 400]: sizes the "
                   "near-orthographic allowance in the uncertainty.")
@click.option("--out", "out", type=click.Path(dir_okay=False), default=None,
              help="Write the rows as the CSV moldgen calibrate actuator reads (with "
                   "--design also one overlay PNG per photo beside it).")
@click.option("--kit", "kit", type=click.Path(file_okay=False), default=None,
              help="Write the photo kit into this folder (marker sheet SVG + PDF, stand STL, "
                   "instructions) and exit; --design sizes the stand.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def measure(photos, marker_mm, conditions, views, design, material, mesh_size, distance_mm,
            out, kit, as_json) -> None:
    """Measure phi (the rim's rotation), the convex face, the dome height and the profile from
    edge-on photos of the actuator with the kit's marker in its axis plane.

    \b
    moldgen measure --kit kit/ --design out/<name>/report.json
    moldgen measure p0.jpg p1.jpg p2.jpg --marker-mm 30 --conditions photos.csv --out m.csv
    moldgen calibrate actuator m.csv --design out/<name>/report.json
    """
    from moldgen.errors import SpecError
    from moldgen.measure import MeasureError

    spec = None
    if design:
        from moldgen.calibrate.actuator_data import spec_from_report

        spec = spec_from_report(design)
    if kit:
        from moldgen.measure.kit import write_kit

        files = write_kit(kit, spec=spec, marker_mm=marker_mm)
        if as_json:
            click.echo(json.dumps({"kit": str(kit), "files": files}))
        else:
            click.echo(f"wrote {', '.join(files)} to {kit}")
        return
    if marker_mm is None:
        raise MeasureError("--marker-mm is needed: the printed marker's side in mm")
    if not photos:
        raise MeasureError("no photo given (moldgen measure PHOTO... --marker-mm MM)")
    if out and not conditions:
        raise MeasureError("--out needs the photos' conditions (--conditions photos.csv): "
                           "moldgen calibrate actuator reads phi against pressure_kpa or "
                           "input_volume_ml")
    if distance_mm is not None and not distance_mm > 0:
        raise SpecError("--distance-mm", distance_mm, "a camera distance > 0 mm")
    lo, hi = C.SIM_MESH_SIZE_RANGE_MM
    if not (lo <= mesh_size <= hi):
        raise SpecError("--mesh-size", mesh_size, f"an element size in [{lo:g}, {hi:g}] mm")
    from moldgen.measure.api import MIN_VIEW_DISTANCE_MM, measure_all

    mat = None
    if material:
        from moldgen.simulate.material import material as get_material

        mat = get_material(material)
    err = click.get_text_stream("stderr")
    log = None if as_json else (lambda line: click.echo(line, file=err))
    res = measure_all(photos, marker_mm, conditions=conditions, views=views, design=spec,
                      material=mat, h=mesh_size,
                      distance_mm=distance_mm or MIN_VIEW_DISTANCE_MM, log=log)
    payload = {}
    if out:
        payload[Path(out).name] = res.csv_text().encode()
        if res.predictions:
            from moldgen.measure.compare import overlay_png

            for m, p in zip(res.measurements, res.predictions):
                payload[f"{Path(m.photo).stem}.overlay.png"] = overlay_png(m, p)
        from moldgen.files.export import Staging

        with Staging(Path(out).parent if str(Path(out).parent) else ".") as st:
            for name, data in payload.items():
                st.add(name, data)
            st.commit()
    d = res.to_dict()
    if out:
        d["wrote"] = sorted(payload)
    if as_json:
        click.echo(json.dumps(d, allow_nan=False))
        return
    for m in res.measurements:
        u = 2 * m.phi_u_deg
        cond = ", ".join(f"{k} {v:g}" for k, v in m.condition.items())
        click.echo(f"{m.photo}{' (' + cond + ')' if cond else ''}: phi {m.phi_deg:+.2f} deg "
                   f"+- {u:.2f} (95 %; rims {m.phi_left_deg:+.2f} / {m.phi_right_deg:+.2f}), "
                   f"{m.convex_face} face convex, dome {m.dome_height_mm:+.2f} +- "
                   f"{2 * m.dome_u_mm:.2f} mm ({m.convex_face} face), marker "
                   f"{m.marker_px:.0f} px")
    for p in res.predictions:
        click.echo(f"  predicted ({', '.join(f'{k} {v:g}' for k, v in p.condition.items())}): "
                   f"phi {p.phi_deg:+.2f} deg, {p.face} face profile rms {p.rms_mm:.3f} mm "
                   f"over {p.points} radii")
    for v in res.views:
        click.echo(f"views {Path(v.photos[0]).name} / {Path(v.photos[1]).name}: {v.reason}")
    if out:
        click.echo(f"wrote {', '.join(sorted(payload))} to {Path(out).parent or '.'}")
    for n in res.notes:
        click.echo(f"note: {n}", err=True)
