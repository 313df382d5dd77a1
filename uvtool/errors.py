"""Errors raised by uvtool stages, each carrying the CLI exit code it maps to.

Exit codes (documented in README.md, "Exit codes"):

====  ==========================================================
0     success
1     bad input or a failed operation (any :class:`UVToolError`)
2     bad usage: unknown option, missing argument (click)
3     a quality gate (``--fail-if``) was violated
141   standard output was closed early (SIGPIPE convention)
====  ==========================================================
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_USAGE = 2
EXIT_GATE = 3


class UVToolError(Exception):
    """Base class: a problem a user can act on, with a one-line message."""

    exit_code = EXIT_ERROR


class MeshReadError(UVToolError):
    """A mesh file could not be read, or what it holds is not a valid mesh."""


class MeshWriteError(UVToolError):
    """An output could not be written (bad path, would overwrite an input, ...)."""


class MeshDataError(UVToolError):
    """Arrays passed to a stage do not describe a valid mesh or UV set."""


class GateFailed(UVToolError):
    """A ``--fail-if`` expression held for the report just written."""

    exit_code = EXIT_GATE


class UVToolWarning(UserWarning):
    """Something was repaired or left out while reading or writing; the CLI shows it on stderr."""


class BadExpression(UVToolError):
    """A ``--fail-if`` expression does not parse or names no report key (bad usage)."""

    exit_code = EXIT_USAGE
