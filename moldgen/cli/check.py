"""``moldgen check FILE.stl|FILE.3mf ...``: printability defects of any mesh file."""

from __future__ import annotations

import json

import click


@click.command("check")
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print the reports as JSON.")
@click.option("--no-thickness", is_flag=True,
              help="Skip the (sampled) thin-wall estimate; it only ever warns.")
@click.pass_context
def check(ctx: click.Context, files: tuple[str, ...], as_json: bool, no_thickness: bool) -> None:
    """Check STL/3MF FILES for printing on an Ultimaker 2+.

    \b
    Defects (exit status 1, each named): not watertight (holes, non-manifold edges),
    inconsistent winding or inside-out, degenerate triangles, larger than the
    223 x 223 x 205 mm build volume. Warnings (exit 0): several bodies in one object,
    walls thinner than 3 x 0.4 mm (sampled estimate).
    """
    from moldgen.filecheck import check_file, format_report

    reports = [check_file(f, thickness=not no_thickness) for f in files]
    if as_json:
        click.echo(json.dumps([r.to_dict() for r in reports], indent=2))
    else:
        click.echo("\n".join(format_report(r) for r in reports))
    bad = [r for r in reports if not r.ok]
    if bad:
        for r in bad:
            click.echo(f"{r.path}: " + "; ".join(r.defects), err=True)
        ctx.exit(1)
