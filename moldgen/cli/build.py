"""``moldgen build``: the moulds of one design, as slicer-ready files and a JSON report.

Thin glue over :func:`moldgen.build.build_design`; the CAD kernel and trimesh are imported only
inside the command, so ``moldgen --help`` and ``moldgen build --help`` stay fast.
"""

from __future__ import annotations

from pathlib import Path

import click

from moldgen.cli.options import (design_options, fabrication_options, material_option,
                                 spec_from_options)


@click.command("build")
@design_options
@fabrication_options
@click.option("--parts", "parts", default=None, metavar="LIST",
              help="Parts to build, comma-separated: top,bottom,assistor,fins (or the report "
                   "keys top_mould,bottom_mould) [top,bottom; +assistor for an annulus; "
                   "+fins with --fins].")
@click.option("--format", "--formats", "formats", default="stl,3mf", show_default=True,
              metavar="LIST", help="Mesh formats, comma-separated: stl,3mf.")
@click.option("--out", "out", type=click.Path(file_okay=False), default=None,
              help="Output directory [out/<design-name>/].")
@click.option("--force", is_flag=True, help="Rebuild even if the output is up to date.")
@click.option("--slice", "slice_", is_flag=True,
              help="Slice every part with CuraEngine (Ultimaker 2+ definition) and add print "
                   "time, filament length and mass to the report and the summary.")
@click.option("--plate", is_flag=True,
              help="Also write all parts (every copy) arranged on one 223 x 223 mm bed: "
                   "<name>-plate.3mf and <name>-plate.stl.")
@click.option("--preview", is_flag=True,
              help="Also write the channel layout (top view) and the predicted dome profile "
                   "u_z(r) as SVG pictures (preview_layout.svg, preview_profile.svg).")
@click.option("--no-verify", "no_verify", is_flag=True,
              help="Skip the as-built verdict (the section FE of the moulds as built: which "
                   "way they dome, their pressure envelope); the report says it was skipped.")
@material_option
def build(parts, formats, out, force, slice_=False, plate=False, preview=False,
          no_verify=False, material=None, **kwargs) -> None:
    """Build the moulds of one design and write slicer-ready files.

    \b
    moldgen build --theta -1.5 --rin 0.5      annulus gripper moulds + assistors under out/
    moldgen build --template swimmer          the paper's swimmer (with fins)
    moldgen build --template adhesion --parts top --format stl
    """
    from moldgen.build import BuildOptions

    run_build(spec_from_options(kwargs), BuildOptions(
        parts=parts, formats=formats, force=force, plate=plate, slice=slice_, preview=preview,
        verify=not no_verify, material=material), out)


def run_build(spec, options, out: str | None = None) -> None:
    """Build ``spec`` into ``out`` (default ``out/<name>``) and print the summary."""
    from moldgen.fabrication import printprep
    from moldgen.build import build_design

    out_dir = Path(out) if out else Path("out") / spec.name
    result = build_design(spec, options, out=out_dir)
    report = result.to_dict()
    lines = [summary(report, out_dir), *printprep.summary_lines(report)]
    if report.get("preview"):
        lines.append("pictures: " + ", ".join(report["preview"].values()))
    click.echo("\n".join(lines))


def prediction_lines(pred: dict) -> list[str]:
    """The build summary's prediction: the as-built headline first (report ``prediction``),
    then the plate model's one labelled line, with its own warnings where it shows a number."""
    if not pred:
        return []
    from moldgen.prediction import headline_text, plate_text

    plate = pred.get("plate") or {}
    lines = [headline_text(pred), "  " + plate_text(plate)]
    if any(v["valid"] for v in (plate.get("tiers") or {}).values()):
        lines += [f"    warning (plate model): {w}" for w in plate.get("warnings") or ()]
    return lines


def summary(report: dict, out_dir: Path) -> str:
    """A few lines: files, predicted phi and cavity volume, silicone per layer."""
    lines = []
    if report.get("up_to_date"):
        lines.append(f"{report['name']}: up to date in {out_dir}/ (use --force to rebuild)")
    else:
        lines.append(f"{report['name']}: built in {report.get('build_s', 0):.2f} s -> {out_dir}/")
    for key, part in report["parts"].items():
        count = f"  (print {part['count']})" if part.get("count", 1) > 1 else ""
        lines.append(f"  {key:<13} {part['file']}  {part['triangles']:,} triangles{count}")
        if part.get("svg"):
            lines.append(f"  {'':<13} {part['svg']}  (cut outline)")
    if report.get("3mf"):
        lines.append(f"  {'3mf':<13} {report['3mf']['file']}  "
                     f"({len(report['3mf']['objects'])} objects, mm)")
    if report.get("casting"):
        cs = report["casting"]
        lines.append(f"  {'casting':<13} {cs['file']}  (mix {cs['total_mix_g']:.1f} g Ecoflex "
                     f"00-50: {cs['total_part_a_g']:.2f} g A + {cs['total_part_b_g']:.2f} g B)")
    lines.append(f"  {'report':<13} report.json")
    lines[0:0] = prediction_lines(report.get("prediction") or {})
    ch = report.get("channel") or {}
    if ch:
        lines.append(f"channel: {ch['turns']:.2f} turns, {ch['volume_ml']:.2f} mL, height "
                     f"{ch['height_start_mm']:.2f} -> {ch['height_end_mm']:.2f} mm (centre -> rim)")
    sil = report.get("silicone") or {}
    if sil:
        lines.append(f"silicone ({sil['material']}): top {sil['top']['volume_ml']:.1f} mL / "
                     f"{sil['top']['mass_g']:.1f} g, bottom {sil['bottom']['volume_ml']:.1f} mL / "
                     f"{sil['bottom']['mass_g']:.1f} g")
    lines += [f"warning: {w}" for w in report.get("warnings") or ()]
    return "\n".join(lines)
