"""JSON Schemas (draft 2020-12) of uvtool's JSON outputs; ``uvtool schema NAME`` prints one.

``unwrap`` and ``pack`` reports are the ``analyze`` report extended by
composition: :func:`load_schema` builds them from ``report`` plus the
section schema of the stage (``unwrap_section``, ``pack_section``).
"""

from __future__ import annotations

import copy
import json
from importlib import resources

__all__ = ["SCHEMAS", "load_schema"]

SCHEMAS = ("info", "report", "project", "seams", "unwrap", "pack", "bake", "displace", "plot", "render", "envmap", "batch", "batch-record")
_SECTIONS = {"unwrap": "unwrap_section", "pack": "pack_section"}


def _read(name: str) -> dict:
    return json.loads(resources.files(__package__).joinpath(f"{name.replace('-', '_')}.schema.json").read_text())


def load_schema(name: str) -> dict:
    """The JSON Schema of output ``name``, one of :data:`SCHEMAS`.

    Raises
    ------
    KeyError
        For an unknown name.
    """
    if name not in SCHEMAS:
        raise KeyError(f"no schema named {name!r} (one of: {', '.join(SCHEMAS)})")
    if name not in _SECTIONS:
        return _read(name)
    schema = copy.deepcopy(_read("report"))
    section = _read(_SECTIONS[name])
    section.pop("$schema", None)
    schema["$id"] = schema["$id"].replace("report.schema", f"{name}.schema")
    schema["title"] = f"uvtool {name} --report (the analyze report plus `{name}`)"
    schema["properties"][name] = section
    schema["required"] = [*schema["required"], name]
    return schema
