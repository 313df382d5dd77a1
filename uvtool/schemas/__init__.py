"""JSON Schemas of uvtool's JSON outputs (``uvtool schema NAME`` prints one)."""

from __future__ import annotations

import json
from importlib import resources

__all__ = ["SCHEMAS", "load_schema"]

SCHEMAS = ("info", "report")


def load_schema(name: str) -> dict:
    """The JSON Schema (draft 2020-12) of output ``name``, one of :data:`SCHEMAS`."""
    if name not in SCHEMAS:
        raise KeyError(f"no schema named {name!r} (one of: {', '.join(SCHEMAS)})")
    return json.loads(resources.files(__package__).joinpath(f"{name}.schema.json").read_text())
