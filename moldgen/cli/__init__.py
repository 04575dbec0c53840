"""The ``moldgen`` command: thin click glue over the library.

Subcommands live in their own modules and are imported only when invoked (``--help`` lists them
from the table below without importing numpy, manifold3d or trimesh). Every
:class:`~moldgen.errors.MoldgenError` is translated here, once, into a one-line message and a
non-zero exit, with no traceback.

Layer: the top. It may import everything; nothing in moldgen imports it (pyproject.toml,
``[tool.importlinter]``).
"""

from __future__ import annotations

import importlib
import importlib.util
import sys

import click

from moldgen import __version__
from moldgen.errors import MoldgenError

#: name -> ("module:attribute", short help). The help is here so ``--help`` imports nothing.
COMMANDS: dict[str, tuple[str, str]] = {
    "predict": ("moldgen.cli.predict:predict", "Predict doming angle, dome profile and cavity volume."),
    "build": ("moldgen.cli.build:build", "Build the moulds of one design and write slicer-ready files."),
    "check": ("moldgen.cli.check:check", "Check an STL/3MF file for printability defects."),
    "catalogue": ("moldgen.cli.catalogue:catalogue", "Build a grid of designs in parallel, with an index."),
    "design": ("moldgen.cli.design:design", "Find a design that meets a target angle or volume."),
    "simulate": ("moldgen.cli.simulate:simulate", "Finite-strain FE of the moulded section under pressure or volume."),
    "serve": ("moldgen.cli.serve:serve", "Serve the local design page: live model, 3D moulds, zip."),
    "calibrate": ("moldgen.cli.calibrate:calibrate", "Fit material constants to bench measurements (a test coupon)."),
    "measure": ("moldgen.cli.measure:measure", "Phi and dome profile from edge-on photos with a marker."),
}


class LazyGroup(click.Group):
    """A group whose subcommands are imported on first use and whose errors are translated."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return [name for name in COMMANDS if _available(name)]

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name not in COMMANDS or not _available(name):
            return None
        target, _ = COMMANDS[name]
        mod_name, attr = target.split(":")
        return getattr(importlib.import_module(mod_name), attr)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = [(name, COMMANDS[name][1]) for name in self.list_commands(ctx)]
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except MoldgenError as exc:
            raise click.ClickException(str(exc)) from None
        except OSError as exc:  # the environment (a full disk, a path that is a file), not a
            raise click.ClickException(_os_error(exc)) from None  # bug: one line too


def _os_error(exc: OSError) -> str:
    where = f"{exc.filename}: " if exc.filename else ""
    return f"{where}{exc.strerror or exc} (errno {exc.errno})"


def _available(name: str) -> bool:
    mod_name = COMMANDS[name][0].split(":")[0]
    return importlib.util.find_spec(mod_name) is not None


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="moldgen")
def main() -> None:
    """Moulds and predictions for pneumatic soft doming actuators (Tang & Yin).

    \b
    moldgen predict --theta -1.5          model only: phi, dome height, cavity volume
    moldgen build --theta -1.5 --rin 0.5  moulds for an Ultimaker 2+ under out/
    """


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
