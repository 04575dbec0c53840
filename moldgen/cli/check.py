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
    from moldgen.errors import MoldgenError
    from moldgen.files.filecheck import check_file, format_report

    if len(files) == 1:  # one file: an unreadable one is the command's error (no traceback)
        reports, unreadable = [check_file(files[0], thickness=not no_thickness)], []
    else:  # several: report the unreadable ones and go on with the rest
        reports, unreadable = [], []
        for f in files:
            try:
                reports.append(check_file(f, thickness=not no_thickness))
            except MoldgenError as exc:
                unreadable.append(str(exc))
    if as_json:
        click.echo(json.dumps([r.to_dict() for r in reports], indent=2))
    else:
        click.echo("\n".join(format_report(r) for r in reports))
    bad = [r for r in reports if not r.ok]
    for r in bad:
        click.echo(f"{r.path}: " + "; ".join(r.defects), err=True)
    for msg in unreadable:
        click.echo(f"Error: {msg}", err=True)
    if bad or unreadable:
        ctx.exit(1)
