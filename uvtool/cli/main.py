"""The ``uvtool`` click group: error handling, warnings, ``--debug``, ``--version``.

Commands are imported when they run (or show their help), not at start-up:
``uvtool --help`` and ``uvtool --version`` load click and nothing of numpy.
"""

from __future__ import annotations

import os
import warnings

# One BLAS thread (uvtool.threads says why), set before numpy loads; an explicit setting of the user's wins.
for _blas in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_blas, "1")

import click

from .._version import __version__
from ..errors import EXIT_ERROR, UVToolError
from ..files import guarding_inputs
from .limits import format_size, memory_limit, memory_share, size_option

def _print_traceback() -> None:
    import traceback  # only for --debug: 25 ms of every start otherwise

    traceback.print_exc()


EPILOG = """\b
Exit codes: 0 ok, 1 error (bad input, failed operation), 2 bad usage,
3 a --fail-if quality gate was violated, 141 standard output closed early.
Run `uvtool COMMAND --help` for a command's options and examples."""


# name -> (module in uvtool.cli, attribute, one-line help shown by `uvtool --help`)
COMMANDS = {
    "info": ("info", "command", "Describe a mesh: counts, topology, defects, materials, UV sets."),
    "convert": ("convert", "command", "Convert a mesh to another format, keeping every corner's UV."),
    "project": ("project", "command", "Compute UVs by a projection (planar ... cubemap, box)."),
    "seams": ("seams", "command", "Find the seams of existing UVs and split vertices along them."),
    "unwrap": ("unwrap", "command", "Compute UVs by unwrapping into packed charts."),
    "pack": ("unwrap", "pack_command", "Repack the charts of existing UVs."),
    "analyze": ("analyze", "command", "Measure a UV layout: distortion, flips, overlaps, texel use."),
    "plot": ("plot", "command", "Draw a UV layout: charts or a distortion heat map, PNG or SVG."),
    "render": ("render", "command", "Render a textured mesh with a GPU's texture lookups: views, shadows, environment."),
    "envmap": ("envmap", "command", "Convert environment maps: equirectangular <-> cube map (OpenGL faces)."),
    "bake": ("bake", "command", "Bake a texture (procedural, transferred, normal map, AO) into a material slot."),
    "displace": ("displace", "command", "Subdivide a mesh and move it along its normals by a height map."),
    "batch": ("batch", "command", "Run steps over a library of assets: parallel, resumable, crash-isolated."),
    "schema": ("schema", "command", "Print the JSON Schema of one of uvtool's JSON outputs."),
}


class UVToolGroup(click.Group):
    """Turns library errors into ``Error: ...`` on stderr and an exit code, and
    shows warnings as ``Warning: ...`` lines; ``--debug`` shows tracebacks."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return list(COMMANDS)

    def get_command(self, ctx: click.Context, name: str):
        if name not in COMMANDS:
            return None
        import importlib

        module, attr, _ = COMMANDS[name]
        return getattr(importlib.import_module(f".{module}", __package__), attr)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        """The command list from :data:`COMMANDS`, without importing every command."""
        with formatter.section("Commands"):
            formatter.write_dl([(name, short) for name, (_, _, short) in COMMANDS.items()])

    def invoke(self, ctx: click.Context):
        debug = bool(ctx.params.get("debug"))
        limit = ctx.params.get("max_memory")
        with warnings.catch_warnings():
            warnings.simplefilter("default")
            warnings.showwarning = _show_warning
            try:
                with guarding_inputs(), memory_limit(limit):
                    return super().invoke(ctx)
            except MemoryError:
                if debug:
                    _print_traceback()
                given = ctx.meta.get("uvtool.max_memory_given")
                click.echo(f"Error: out of memory: the command needed more than {format_size(limit) if limit else 'the machine has'}"
                           f"{'' if given else ' (the default --max-memory, 3/4 of physical memory)'}; "
                           "raise it (uvtool --max-memory 16G COMMAND ...) or lower the work (--resolution, "
                           "fewer faces)", err=True)
                ctx.exit(EXIT_ERROR)
            except UVToolError as exc:
                if debug:
                    _print_traceback()
                click.echo(f"Error: {exc}", err=True)
                ctx.exit(exc.exit_code)
            except (click.exceptions.Exit, click.exceptions.Abort, click.ClickException):
                raise
            except BrokenPipeError:  # `uvtool ... | head`: the reader left; end quietly, as cat does
                _silence_stdout()
                ctx.exit(141)
            except KeyboardInterrupt:
                click.echo("Error: interrupted", err=True)
                ctx.exit(130)
            except Exception as exc:  # a bug: say so, without a traceback unless --debug
                if debug:
                    _print_traceback()
                click.echo(
                    f"Error: unexpected {type(exc).__name__}: {exc} (a bug in uvtool; --debug shows the traceback)",
                    err=True,
                )
                ctx.exit(EXIT_ERROR)


def _max_memory(ctx, param, value):
    ctx.meta["uvtool.max_memory_given"] = value is not None
    return size_option(ctx, param, value) if value is not None else memory_share()


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so the interpreter's final flush does not fail again."""
    import os
    import sys

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def _show_warning(message, category, filename, lineno, file=None, line=None):
    click.echo(f"Warning: {message}", err=True)


@click.group(cls=UVToolGroup, epilog=EPILOG, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="uvtool")
@click.option("--debug", is_flag=True, help="Show tracebacks for errors.")
@click.option("--max-memory", callback=_max_memory, metavar="SIZE", is_eager=True,
              help="Refuse to use more memory than this (e.g. 4G): an allocation beyond it is an error, not swap "
                   "[default: 3/4 of physical memory].")
@click.pass_context
def cli(ctx: click.Context, debug: bool, max_memory: int | None):
    """uvtool: texture coordinates from the command line.

    Read meshes (OBJ, PLY, STL, OFF, glTF, GLB), compute UVs, split seams,
    measure distortion and write glTF/GLB/OBJ.

    \b
    Examples:
      uvtool info spot.obj
      uvtool info Duck.glb --json | jq .uv_sets
      uvtool convert spot.obj spot.glb --texture spot_texture.png
      uvtool project spherical spot.obj -o spot.glb
      uvtool analyze spot.glb --fail-if "injectivity.flipped_faces > 0"
    """
    ctx.ensure_object(dict)["debug"] = debug


def main():
    """Console-script entry point."""
    cli(prog_name="uvtool")
