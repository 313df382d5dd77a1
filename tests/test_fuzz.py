"""A mutation fuzzer over the readers' bytes: every mutated file is a mesh or a
UVToolError (the CLI's `Error:` and exit 1), never another exception.

The budget is fixed (UVTOOL_FUZZ_CASES per format, default 60; `make fuzz` runs
thousands) and the cases are seeded, so a failure names a case that reproduces.
Inputs that once broke a reader are kept in tests/data/fuzz/ and replayed.
"""

import io
import json
import os
import random
import re
import struct
import tempfile
from pathlib import Path

import numpy as np
import pytest
import trimesh

from uvtool.errors import UVToolError
from uvtool.io import read_mesh, write_mesh
from uvtool.metrics.info import mesh_info

from conftest import VENDORED_CORPUS

CASES = int(os.environ.get("UVTOOL_FUZZ_CASES", "60"))
KEPT = Path(__file__).parent / "data" / "fuzz"
NASTY_NUMBERS = ["nan", "-inf", "1e308", "-1", "0", "4294967296", "99999999999999999999", "1e-320", "-0", "3.5"]


def _seeds() -> dict[str, bytes]:
    box = trimesh.creation.box()
    out = {"obj": (VENDORED_CORPUS / "fuze.obj").read_bytes(), "glb": (VENDORED_CORPUS / "BoxTextured.glb").read_bytes(),
           "stl": (VENDORED_CORPUS / "soup.stl").read_bytes()}
    for fmt in ("ply", "off"):
        out[fmt] = box.export(file_type=fmt) if fmt == "off" else box.export(file_type="ply", encoding="ascii")
        if isinstance(out[fmt], str):
            out[fmt] = out[fmt].encode()
    doc, binary = _glb_parts(out["glb"])
    import base64

    doc["buffers"][0] = {"byteLength": len(binary),
                         "uri": "data:application/octet-stream;base64," + base64.b64encode(binary).decode()}
    out["gltf"] = json.dumps(doc).encode()
    return out


def _glb_parts(data: bytes):
    jlen = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + jlen])
    blen = struct.unpack_from("<I", data, 20 + jlen)[0]
    return doc, data[28 + jlen: 28 + jlen + blen]


def _mutate_json(doc, rng: random.Random):
    """Replace one value somewhere in the document with something hostile."""
    paths = []

    def walk(node, path):
        paths.append(path)
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, path + [k])
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, path + [i])

    walk(doc, [])
    path = rng.choice(paths[1:])
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    parent[path[-1]] = rng.choice([-1, 0, 2**31, 10**15, 1.5, "x", None, [], {}, [[[[[]]]]], True, -2**63,
                                   float("nan") if rng.random() < 0.5 else 1e308])
    return doc


def mutate(data: bytes, fmt: str, rng: random.Random) -> bytes:
    kind = rng.randrange(6)
    b = bytearray(data)
    if kind == 0:  # bit flips
        for _ in range(rng.randint(1, 16)):
            i = rng.randrange(len(b))
            b[i] ^= 1 << rng.randrange(8)
        return bytes(b)
    if kind == 1:  # truncation
        return bytes(b[: rng.randrange(len(b))])
    if kind == 2:  # a slice repeated or removed
        i, j = sorted(rng.randrange(len(b)) for _ in range(2))
        return bytes(b[:i] + (b[i:j] * rng.randint(0, 3)) + b[j:])
    if kind == 3 and fmt in ("obj", "ply", "off"):  # numbers in the text replaced by nasty ones
        text = data.decode("latin-1")
        nums = list(re.finditer(r"-?\d+(\.\d+)?(e-?\d+)?", text))
        for m in rng.sample(nums, min(len(nums), rng.randint(1, 8))):
            text = text[: m.start()] + rng.choice(NASTY_NUMBERS).ljust(len(m.group())) + text[m.end():]
        return text.encode("latin-1")
    if kind == 3 and fmt in ("glb", "gltf"):  # a JSON member with a hostile value
        doc, binary = _glb_parts(data) if fmt == "glb" else (json.loads(data), b"")
        doc = _mutate_json(doc, rng)
        body = json.dumps(doc).encode()
        if fmt == "gltf":
            return body
        body += b" " * (-len(body) % 4)
        return (b"glTF" + struct.pack("<II", 2, 28 + len(body) + len(binary)) + struct.pack("<I", len(body)) + b"JSON"
                + body + struct.pack("<I", len(binary)) + b"BIN\x00" + binary)
    if kind == 4 and fmt == "glb":  # chunk or header lengths
        off = rng.choice([8, 12, 20 + struct.unpack_from("<I", data, 12)[0]])
        struct.pack_into("<I", b, off, rng.choice([0, 1, 2**31, 2**32 - 1, len(b) * 2]))
        return bytes(b)
    # random garbage in the middle
    i = rng.randrange(len(b))
    return bytes(b[:i] + bytes(rng.randrange(256) for _ in range(rng.randint(1, 64))) + b[i:])


def check(data: bytes, fmt: str, label: str) -> None:
    try:
        mesh = read_mesh(f"fuzz.{fmt}", format=fmt, data=data)
    except UVToolError:
        return
    except Exception as exc:  # noqa: BLE001 (what the test is for)
        pytest.fail(f"{label}: {type(exc).__name__}: {exc}")
    try:
        mesh_info(mesh)
    except UVToolError:
        pass
    except Exception as exc:  # noqa: BLE001
        pytest.fail(f"{label}: info: {type(exc).__name__}: {exc}")
    with tempfile.TemporaryDirectory() as tmp:  # written back (a glTF through the lossless editor), or refused
        for ext in ("glb", "gltf"):
            try:
                write_mesh(mesh, os.path.join(tmp, f"out.{ext}"))
            except UVToolError:
                pass
            except Exception as exc:  # noqa: BLE001
                pytest.fail(f"{label}: write .{ext}: {type(exc).__name__}: {exc}")


@pytest.mark.parametrize("fmt", ["obj", "ply", "stl", "off", "gltf", "glb"])
def test_mutated_files_are_meshes_or_clear_errors(fmt):
    seed = _seeds()[fmt]
    check(seed, fmt, f"{fmt} seed")
    for case in range(CASES):
        rng = random.Random(f"{fmt}-{case}")
        check(mutate(seed, fmt, rng), fmt, f"{fmt} case {case} (random.Random('{fmt}-{case}'))")


@pytest.mark.parametrize("path", sorted(KEPT.glob("*")) if KEPT.is_dir() else [], ids=lambda p: p.name)
def test_kept_crashers_stay_fixed(path):
    check(path.read_bytes(), path.suffix.lstrip("."), path.name)


def test_hostile_uvs_through_every_stage(tmp_path, run):
    """Huge, NaN and degenerate texture coordinates through analyze, bake and unwrap:
    a result or a clear error (the texel rasterisers once overflowed and died by SIGSEGV)."""
    base = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
    cases = {"huge": "vt 0 0\nvt 1 0\nvt 0.5 -1e20\nvt 1e300 1e300\nf 1/1 2/2 3/3\nf 2/2 4/4 3/3\n",
             "nan": "vt 0 0\nvt 1 0\nvt nan 0\nvt 1 1\nf 1/1 2/2 3/3\nf 2/2 4/4 3/3\n",
             "flat": "vt 0.5 0.5\nf 1/1 2/1 3/1\nf 2/1 4/1 3/1\n"}
    for name, tail in cases.items():
        path = tmp_path / f"{name}.obj"
        path.write_text(base + tail)
        for args in (["analyze", path, "--resolution", "64"],
                     ["bake", path, "-o", tmp_path / f"{name}.glb", "--source", "checker", "--resolution", "64"],
                     ["unwrap", "auto", path, "-o", tmp_path / f"{name}_u.glb"]):
            r = run(*args)
            assert r.exit_code in (0, 1), (name, args[0], r.output)
            assert "unexpected" not in r.stderr and "Traceback" not in r.output, (name, args[0], r.stderr)
    assert np.isfinite(json_load(run("analyze", tmp_path / "huge.obj", "--resolution", "64").stdout)["texels"]["utilization"])


def json_load(text):
    return json.load(io.StringIO(text))
