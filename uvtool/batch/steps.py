"""The steps of a batch: single uvtool commands, parsed by the very click command
that runs each alone (no second option parser), and run in-process on one asset.

A step is the command line of one command without its paths:
``unwrap auto --padding 4``, ``analyze --resolution 2048``,
``bake --source marble --resolution 1024``. The batch supplies the mesh, the
output and the report paths; each step that writes a mesh hands it to the
next one.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shlex
from dataclasses import dataclass

import click

from ..errors import EXIT_USAGE, UVToolError
from ..files import guarding_inputs

__all__ = ["STEP_COMMANDS", "Step", "BatchUsageError", "parse_steps", "load_recipe", "run_step"]

# Commands a batch can chain, and what each writes: a mesh (passed on), a report, or both.
STEP_COMMANDS = {
    "info": {"mesh": False, "report": "stdout"},
    "convert": {"mesh": True, "report": None},
    "project": {"mesh": True, "report": "--report"},
    "seams": {"mesh": True, "report": "stdout"},
    "unwrap": {"mesh": True, "report": "--report"},
    "pack": {"mesh": True, "report": "--report"},
    "analyze": {"mesh": False, "report": "-o"},
    "bake": {"mesh": True, "report": "--report"},
}
_PATH_OPTIONS = {"-o", "--output", "--report", "--to", "--format", "-f", "--seams-out", "--per-face", "--mip-dir"}


class BatchUsageError(UVToolError):
    """A step or recipe that does not parse (exit 2, before any asset is touched)."""

    exit_code = EXIT_USAGE


@dataclass(frozen=True)
class Step:
    """One command of a batch.

    Attributes
    ----------
    name : str
        The command (``unwrap``).
    tokens : tuple of str
        Its arguments as the user gave them, without paths (``auto --padding 4``).
    canonical : str
        The options as click parsed them, with defaults filled in: equal for
        ``--padding 4`` and ``--padding=4``, so it keys resumption.
    label : str
        The file stem of its outputs (``unwrap``; ``bake-2`` for a second bake).
    """

    name: str
    tokens: tuple[str, ...]
    canonical: str
    label: str

    @property
    def writes_mesh(self) -> bool:
        return STEP_COMMANDS[self.name]["mesh"]

    def argv(self, mesh: str, folder: str) -> tuple[list[str], str | None, str | None]:
        """The full argument list for this step on ``mesh``, writing into ``folder``.

        Returns
        -------
        argv : list of str
        mesh_out : str or None
            The mesh it writes (handed to the next step).
        report_out : str or None
            The JSON report it writes.
        """
        kind = STEP_COMMANDS[self.name]
        mesh_out = os.path.join(folder, f"{self.label}.glb") if kind["mesh"] else None
        report_out = os.path.join(folder, f"{self.label}.json") if kind["report"] else None
        args = list(self.tokens)
        if self.name == "convert":
            args += [mesh, mesh_out]
        else:
            args.append(mesh)
            if mesh_out:
                args += ["-o", mesh_out]
            if kind["report"] in ("--report", "-o"):
                args += [kind["report"], report_out]
            if kind["report"] == "stdout" and "--json" not in args:
                args.append("--json")
        return args, mesh_out, report_out


def _command(name: str) -> click.Command:
    from ..cli.main import cli

    cmd = cli.get_command(click.Context(cli), name)
    if cmd is None or name not in STEP_COMMANDS:
        raise BatchUsageError(f"unknown step {name!r} (one of: {', '.join(STEP_COMMANDS)})")
    return cmd


def _parse_one(text: str, taken: dict[str, int]) -> Step:
    try:
        tokens = shlex.split(text)
    except ValueError as exc:
        raise BatchUsageError(f"step {text!r}: {exc}") from None
    if not tokens:
        raise BatchUsageError("an empty step (two ';' in a row?)")
    name, rest = tokens[0], tokens[1:]
    cmd = _command(name)
    for tok in rest:
        if tok.split("=", 1)[0] in _PATH_OPTIONS or tok == "-":
            raise BatchUsageError(f"step {text!r}: {tok.split('=', 1)[0]} is set by the batch (outputs go to OUTDIR)")
    taken[name] = taken.get(name, 0) + 1
    label = name if taken[name] == 1 else f"{name}-{taken[name]}"
    step = Step(name, tuple(rest), "", label)
    argv, _, _ = step.argv("input.glb", "out")
    try:
        with contextlib.redirect_stderr(io.StringIO()):
            ctx = cmd.make_context(name, list(argv), resilient_parsing=False)
    except click.exceptions.Exit:
        raise BatchUsageError(f"step {text!r}: --help is not a step") from None
    except click.ClickException as exc:
        raise BatchUsageError(f"step {text!r}: {exc.format_message()}") from None
    params = {k: v for k, v in ctx.params.items() if k not in ("mesh", "source", "target", "output", "report")}
    canonical = json.dumps({"command": name, **params}, sort_keys=True, default=repr)
    return Step(name, tuple(rest), canonical, label)


def parse_steps(text: str) -> list[Step]:
    """Parse ``"unwrap auto --padding 4; analyze; bake --source marble"``.

    Raises
    ------
    BatchUsageError
        For an unknown command, an unknown option or a bad value (click's own
        message), or a path option the batch sets itself.
    """
    taken: dict[str, int] = {}
    parts = [p.strip() for p in text.split(";")]
    if parts and parts[-1] == "":
        parts.pop()
    steps = [_parse_one(p, taken) for p in parts]
    if not steps:
        raise BatchUsageError("no steps given")
    return steps


def load_recipe(path: str) -> list[Step]:
    """Steps from a TOML recipe: ``steps = ["unwrap auto --padding 4", "analyze"]``."""
    import tomllib

    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except OSError as exc:
        raise BatchUsageError(f"{path}: cannot read recipe ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise BatchUsageError(f"{path}: not valid TOML ({exc})") from None
    steps = doc.get("steps")
    if not isinstance(steps, list) or not steps or not all(isinstance(s, str) for s in steps):
        raise BatchUsageError(f'{path}: expected steps = ["command options", ...]')
    unknown = sorted(set(doc) - {"steps"})
    if unknown:
        raise BatchUsageError(f"{path}: unknown key(s) {', '.join(unknown)} (a recipe holds `steps`)")
    return parse_steps("; ".join(steps))


def run_step(step: Step, mesh: str, folder: str) -> tuple[str | None, str | None, list[str]]:
    """Run ``step`` on ``mesh`` in this process, writing into ``folder``.

    Returns
    -------
    mesh_out, report_out : str or None
        What it wrote.
    warnings : list of str
        The ``Warning:`` lines it gave.

    Raises
    ------
    UVToolError
        As the command raises it (GateFailed for an analyze step's own --fail-if).
    click.ClickException
        For a usage problem only the data reveals (e.g. --from with a source that takes none).
    """
    import warnings

    argv, mesh_out, report_out = step.argv(mesh, folder)
    cmd = _command(step.name)
    out = io.StringIO()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()), guarding_inputs():
            cmd.main(args=argv, prog_name=f"uvtool {step.name}", standalone_mode=False)
    if STEP_COMMANDS[step.name]["report"] == "stdout":
        from ..io import atomic_write

        atomic_write(report_out, out.getvalue().encode())
    return mesh_out, report_out, [str(w.message) for w in caught]
