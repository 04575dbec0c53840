"""``moldgen catalogue``: build a grid of designs in parallel, incrementally, with an index.

Every design or fabrication option takes a grid: a value, a list ``a,b,c`` or an inclusive range
``start:stop:step``. Precedence per field: defaults < ``--template`` < ``--config`` ``[design]``
< ``--config`` ``[grid]`` < the command line.
"""

from __future__ import annotations

import os
import sys
import time

import click

from moldgen.cli.options import DESIGN_OPTIONS, FAB_OPTIONS, TEMPLATES, template_path

#: ``moldgen catalogue --simulate`` pressure sweep, kPa: the moulds as built balloon near
#: 9-10 kPa in the section FE (docs/simulate-validation.md), so 0-10 kPa reaches that limit or
#: the linear range's end for most designs in 4 steps (seconds per design at the default mesh).
CATALOGUE_SIMULATE_PRESSURE = "0:10:2.5"

_GRID_OPTIONS = [(opt, fld, help_) for opt, fld, _, help_ in DESIGN_OPTIONS + FAB_OPTIONS
                 if fld != "name"]


def _grid_options(fn):
    for opt, fld, help_ in reversed(_GRID_OPTIONS):
        fn = click.option(opt, fld, type=str, default=None, metavar="GRID",
                          help=f"{help_} Grid: a,b,c or start:stop:step.")(fn)
    return fn


def _split(value: str | None) -> list[str] | None:
    if value is None:
        return None
    return [s.strip() for s in value.split(",") if s.strip()]


class _Progress:
    """Progress on stderr: click's progress bar on a terminal, one line per design otherwise.

    Use as a context manager around the run; call it as ``progress(row, done, total)``.
    """

    def __init__(self, total: int, stream=None):
        self.total = total
        self.stream = stream if stream is not None else click.get_text_stream("stderr")
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.monotonic()
        self.counts = {"built": 0, "skipped": 0, "failed": 0}
        self.bar = None

    def __enter__(self) -> "_Progress":
        if self.tty and self.total:
            self.bar = click.progressbar(length=self.total, file=self.stream, label="building",
                                         show_eta=True, show_pos=True,
                                         item_show_func=self._counts_text)
            self.bar.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        if self.bar is not None:
            self.bar.__exit__(*exc)
            self.bar = None

    def _counts_text(self, _row=None) -> str:
        c = self.counts
        return f"built {c['built']} skipped {c['skipped']} failed {c['failed']}"

    def _eta(self, done: int) -> str:
        worked = self.counts["built"] + self.counts["failed"]
        if done >= self.total:
            return "0:00"
        if not worked:
            return "--:--"
        s = int(round((time.monotonic() - self.t0) / worked * (self.total - done)))
        return f"{s // 60}:{s % 60:02d}"

    def __call__(self, row: dict, done: int, total: int) -> None:
        status = row["status"]
        self.counts[status] = self.counts.get(status, 0) + 1
        if self.bar is not None:
            self.bar.update(1, row)
            return
        msg = f"[{done}/{total}] {row['id']} {status}"
        if row.get("error"):
            msg += f": {row['error']}"
        self.stream.write(f"{msg}  (ETA {self._eta(done)})\n")
        self.stream.flush()


def _check_names(parts: list[str] | None, formats: list[str] | None) -> None:
    """Unknown part or format names: one error naming this command's option, before any work."""
    from moldgen.catalogue import requested_parts
    from moldgen.errors import SpecError
    from moldgen.files.parts import normalize_formats

    for option, values, check in (("--parts", parts, requested_parts),
                                  ("--formats", formats, normalize_formats)):
        if values is not None:
            try:
                check(values)
            except SpecError as exc:
                raise SpecError(option, exc.value, exc.allowed, exc.hint) from None


def _simulate_options(on: bool, pressure: str | None, mesh_size: float | None) -> dict | None:
    """The section-simulation options of every design's task (None without --simulate);
    bad values fail here, before any work."""
    from moldgen import constants as C
    from moldgen.errors import SpecError
    from moldgen.simulate.output import parse_loads

    if not on:
        if pressure is not None or mesh_size is not None:
            raise SpecError("--simulate-pressure/--simulate-mesh-size",
                            pressure if pressure is not None else mesh_size,
                            "only together with --simulate")
        return None
    h = C.SIM_DEFAULT_H_MM if mesh_size is None else float(mesh_size)
    lo, hi = C.SIM_MESH_SIZE_RANGE_MM
    if not (lo <= h <= hi):
        raise SpecError("--simulate-mesh-size", h, f"an element size in [{lo:g}, {hi:g}] mm")
    loads = parse_loads("--simulate-pressure",
                        CATALOGUE_SIMULATE_PRESSURE if pressure is None else pressure)
    return {"pressure_kpa": loads, "mesh_size_mm": h}


@click.command(context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--template", type=click.Choice(TEMPLATES), default=None,
              help="Base design: one of the paper's designs.")
@click.option("--config", type=click.Path(dir_okay=False), default=None,
              help="Catalogue TOML: [design] base, [grid] axes, [catalogue] settings "
                   "(see templates/catalogue-example.toml).")
@_grid_options
@click.option("--parts", default=None,
              help="Parts to build, comma-separated (top_mould,bottom_mould,assistor,fins) "
                   "[all the design has].")
@click.option("--formats", default=None, help="Mesh formats, comma-separated [stl,3mf].")
@click.option("--out", "out", type=click.Path(file_okay=False), default=None,
              help="Catalogue root [out/catalogue].")
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=None,
              help="Worker processes [number of cores]; 1 builds in this process.")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Dask scheduler address (tcp://host:8786): build on that cluster instead; "
                   "the root must be on a filesystem its workers share.")
@click.option("--force", is_flag=True, help="Rebuild designs that are up to date.")
@click.option("--no-preview", is_flag=True, help="Skip the per-design SVG pictures.")
@click.option("--no-verify", "no_verify", is_flag=True,
              help="Skip every design's as-built verdict (the section FE of the moulds as "
                   "built, the index's as_built_* columns).")
@click.option("--simulate", "do_simulate", is_flag=True,
              help="Also run the section FE (moldgen simulate) of every design: simulate.json, "
                   ".csv, .svg in its directory and the simulated phi in the index.")
@click.option("--simulate-pressure", default=None, metavar="KPA[:KPA:STEP]",
              help="Pressures of --simulate, kPa [CATALOGUE_SIMULATE_PRESSURE: 0:10:2.5, to "
                   "where the moulds as built balloon].")
@click.option("--simulate-mesh-size", type=float, default=None, metavar="MM",
              help="Element size of --simulate, mm [SIM_DEFAULT_H_MM: 0.75].")
@click.option("--builder", default=None, hidden=True, metavar="MODULE:FUNCTION",
              help="Build function with build_design's signature (tests, plugins).")
def catalogue(template, config, parts, formats, out, jobs, scheduler, force, no_preview,
              no_verify, do_simulate, simulate_pressure, simulate_mesh_size, builder, **axes):
    """Build a grid of designs into OUT/<design-id>/ with index.csv, index.json, index.html.

    \b
    moldgen catalogue --theta -1.5:3:0.75 --rin 0,0.25,0.5 --R 28,38
    moldgen catalogue --config templates/catalogue-example.toml --jobs 4

    Up-to-date designs (same spec, tool version and files) are skipped; a design that fails is
    recorded with its error and the others go on; the exit code is 1 if any design failed.
    """
    from moldgen import catalogue as cat
    from moldgen.spec.designspec import load_toml

    base: dict = {}
    grid_axes: dict = {}
    cfg = cat.load_config(config) if config else cat.CatalogueConfig()
    if template:
        base.update(load_toml(str(template_path(template))))
    base.update(cfg.base)
    for key, value in cfg.grid.items():
        grid_axes[cat.field_name(key)] = value
    for fld, value in axes.items():
        if value is not None:
            grid_axes[fld] = value
    grid = cat.parse_grid(grid_axes)
    designs = cat.expand(grid, base)
    root = out or cfg.out or "out/catalogue"
    parts_l = _split(parts) if parts is not None else cfg.parts
    formats_l = _split(formats) if formats is not None else cfg.formats
    jobs = jobs if jobs is not None else cfg.jobs
    scheduler = scheduler or cfg.scheduler

    _check_names(parts_l, formats_l)
    simulate = _simulate_options(do_simulate, simulate_pressure, simulate_mesh_size)
    n = len(designs)
    where = f"Dask scheduler {scheduler}" if scheduler else f"jobs {jobs or os.cpu_count()}"
    click.echo(f"catalogue: {n} design{'s' if n != 1 else ''} into {root} ({where})", err=True)
    with _Progress(n) as progress:
        result = cat.run_catalogue(designs, root, parts=parts_l, formats=formats_l, jobs=jobs,
                                   scheduler=scheduler, force=force, preview=not no_preview,
                                   grid=grid, progress=progress, simulate=simulate,
                                   builder=builder or cat.DEFAULT_BUILDER,
                                   verify=not no_verify)
    if result.removed_stale:
        click.echo(f"removed {len(result.removed_stale)} stale temp entr"
                   f"{'y' if len(result.removed_stale) == 1 else 'ies'} of an interrupted run",
                   err=True)
    for row in result.rows:
        if row["status"] == cat.STATUS_FAILED:
            click.echo(f"FAILED {row['id']} {row.get('name', '')}: {row.get('error')}", err=True)
    click.echo(f"{n} designs: {result.built} built, {result.skipped} skipped (up to date), "
               f"{result.failed} failed in {result.wall_s:.1f} s; index: "
               f"{result.root / 'index.html'}", err=True)
    if not result.ok:
        sys.exit(1)
