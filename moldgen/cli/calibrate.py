"""``moldgen calibrate coupon FILE.csv``: material constants from a pulled test coupon."""

from __future__ import annotations

import json
import math

import click

from moldgen.spec import coupon as coupon_dims


@click.group(help="Fit material constants to bench measurements.")
def calibrate() -> None:
    pass


@calibrate.command(help="Fit the simulation's material models to a pulled test coupon: a CSV "
                   "with columns extension_mm,force_n (or mass_g), one row per reading.")
@click.argument("file", type=str)
@click.option("--gauge-mm", "gauge_mm", type=float, default=coupon_dims.GAUGE_MM,
              help=f"Distance between the gauge marks, unloaded, mm [{coupon_dims.GAUGE_MM:g}: "
                   "ASTM D412 die C, the coupon mould].")
@click.option("--width-mm", "width_mm", type=float, default=coupon_dims.WIDTH_MM,
              help=f"Width of the narrow section, mm [{coupon_dims.WIDTH_MM:g}].")
@click.option("--thickness-mm", "thickness_mm", type=float, default=coupon_dims.THICKNESS_MM,
              help=f"Thickness of the narrow section, mm [{coupon_dims.THICKNESS_MM:g}].")
@click.option("--model", "model", type=str, default=None,
              help="Family written to --out: neo-hookean, yeoh, yeoh2, gent, ogden1, ogden2, "
                   "ogden3 [that of the default material].")
@click.option("--name", "name", type=str, default=None, help="Material name [coupon-FILE].")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--out", "out", type=click.Path(dir_okay=False), default=None,
              help="Write the material file (material.toml) that --material FILE accepts.")
def coupon(file, gauge_mm, width_mm, thickness_mm, model, name, as_json, out) -> None:
    from moldgen.calibrate.coupon import DEFAULT_FAMILIES, DEFAULT_FAMILY, calibrate_coupon, material_toml

    family = model or DEFAULT_FAMILY
    cal = calibrate_coupon(file, gauge_mm=gauge_mm, width_mm=width_mm,
                           thickness_mm=thickness_mm, families=DEFAULT_FAMILIES,
                           family=family, name=name)
    if out:
        _write_atomic(out, material_toml(cal))
    if as_json:
        data = cal.to_dict()
        if out:
            data["out"] = out
        click.echo(json.dumps(_finite(data), allow_nan=False))
        return
    click.echo(_table(cal))
    if out:
        click.echo(f"wrote {out} (use: --material {out})")


def _write_atomic(path: str, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same directory, so a failed
    write leaves nothing half-written."""
    import os
    import tempfile

    from moldgen.errors import SpecError

    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise SpecError("--out", path, "a file in an existing directory")
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".material-", suffix=".toml")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _finite(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def _table(cal) -> str:
    d = cal.data
    lines = [f"{cal.file}: {len(d.stretch)} points of {d.rows} rows, strain "
             f"{100 * (d.stretch.min() - 1):.1f}-{100 * (d.stretch.max() - 1):.1f} %, coupon "
             f"gauge {cal.gauge_mm:g} mm, {cal.width_mm:g} x {cal.thickness_mm:g} mm",
             f"mu0 = {cal.mu0_kpa:.4g} kPa ({cal.family}"
             + (f", 95 % CI +/- {cal.fits[cal.family].mu0_ci95:.2g}"
                if math.isfinite(cal.fits[cal.family].mu0_ci95) else "") + ")", ""]
    for fam, f in cal.fits.items():
        mark = " <- material" if fam == cal.family else ""
        lines.append(f"{fam} ({f.material.label}): mu0 = {f.mu0_kpa:.4g} kPa +/- "
                     f"{f.mu0_ci95:.2g}, RMS relative residual {100 * f.rms_rel:.2f} %, "
                     f"{'stable' if f.stable else 'NOT stable'}{mark}")
        for k, v, h in zip(f.names, f.values, f.ci95):
            ci = f"+/- {h:.3g}" if math.isfinite(h) else "(interval undefined)"
            lines.append(f"    {k:>7s} = {v:.5g} {ci}")
        for n in f.notes:
            lines.append(f"    note: {n}")
    for n in d.notes + cal.notes:
        lines.append(f"note: {n}")
    lines.append("95 % intervals: linearised least squares on the relative residuals "
                 "(t quantile, Jacobian at the optimum); moduli kPa")
    return "\n".join(lines)


def _attach_actuator() -> None:
    from moldgen.cli.calibrate_actuator import actuator

    calibrate.add_command(actuator)


_attach_actuator()
