"""Shared fixtures: the third-party corpus, hand-made meshes, the glTF validator."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from uvtool import Mesh, UVSet
from uvtool.cli.main import cli as uvtool_cli
from uvtool.schemas import load_schema

ROOT = Path(__file__).resolve().parent.parent
SHARED_CORPUS = ROOT.parent / "shared" / "corpus"
VENDORED_CORPUS = ROOT / "tests" / "data"  # a few small corpus meshes, so a fresh clone runs every test class
# The wide sweep where ../shared is present (always in CI), the vendored subset elsewhere.
CORPUS = SHARED_CORPUS if SHARED_CORPUS.is_dir() else VENDORED_CORPUS
DATA = ROOT / "data"
VALIDATOR = ROOT / "tests" / "js" / "validate_gltf.mjs"
IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")


def _need(condition: bool, reason: str):
    """Skip locally, fail in CI: CI installs everything the tests need."""
    if not condition:
        if IN_CI:
            pytest.fail(reason + " (CI must provide it: see .ci/run)")
        pytest.skip(reason)


# The schema of the JSON each command prints or writes with --report (and analyze with -o).
COMMAND_SCHEMA = {"info": "info", "analyze": "report", "project": "project", "seams": "seams", "unwrap": "unwrap",
                  "pack": "pack", "bake": "bake", "displace": "displace", "plot": "plot", "render": "render",
                  "envmap": "envmap", "batch": "batch"}


def run_cli(*args, input=None):
    """Invoke ``uvtool ARGS`` in-process; every JSON report it prints or writes
    is validated against the command's schema before the result is returned."""
    import jsonschema

    argv = [str(a) for a in args]
    result = CliRunner().invoke(uvtool_cli, argv, input=input)
    schema_name = COMMAND_SCHEMA.get(argv[0]) if argv else None
    # Reports exist on success and after a gate (3); batch also prints its summary when assets failed (1).
    if schema_name is None or (result.exit_code not in (0, 3) and argv[0] != "batch"):
        return result
    validator = jsonschema.Draft202012Validator(load_schema(schema_name))
    texts = []
    if result.stdout.lstrip().startswith("{"):
        texts.append(("stdout", result.stdout))
    for flag in ("--report", "-o", "--output") if argv[0] == "analyze" else ("--report",):
        if flag in argv:
            path = argv[argv.index(flag) + 1]
            if path != "-" and os.path.isfile(path):
                texts.append((path, Path(path).read_text()))
    for where, text in texts:
        errors = sorted(validator.iter_errors(json.loads(text)), key=str)
        assert not errors, f"uvtool {argv[0]} wrote JSON ({where}) that breaks its schema: {errors[0]}"
    return result


@pytest.fixture
def run():
    """``run(*args, input=None)``: the shared CLI runner (:func:`run_cli`)."""
    return run_cli


@pytest.fixture(scope="session")
def corpus() -> Path:
    """The corpus folder (../shared/corpus, or the vendored tests/data)."""
    return CORPUS


def corpus_file(name: str) -> Path:
    """A corpus mesh by name; skipped when only the vendored subset is here and it lacks
    the file (CI has ../shared/corpus, where every name exists, so there it never skips)."""
    path = CORPUS / name
    _need(path.exists() or CORPUS == VENDORED_CORPUS and not IN_CI,
          f"{name} is not in the corpus at {CORPUS}")
    if not path.exists():
        pytest.skip(f"{name} is only in ../shared/corpus (the vendored tests/data has a subset)")
    return path


def corpus_manifest() -> dict[str, dict]:
    path = CORPUS / "MANIFEST.tsv"
    if not path.exists():
        return {}
    with open(path, newline="") as fh:
        return {r["file"]: r for r in csv.DictReader(fh, delimiter="\t")}


MESH_EXTENSIONS = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf")


def corpus_meshes() -> list[str]:
    if not CORPUS.is_dir():
        return []
    return sorted(p.name for p in CORPUS.iterdir() if p.suffix.lower() in MESH_EXTENSIONS)


@pytest.fixture(scope="session")
def validate_gltf():
    """``validate_gltf(*paths) -> list of reports`` using the Khronos glTF-Validator."""
    node = shutil.which("node")
    _need(node is not None, "node is not installed")
    _need((ROOT / "tests/js/node_modules/gltf-validator").is_dir(), "gltf-validator not installed (make node-tools)")

    def run(*paths):
        out = subprocess.run([node, str(VALIDATOR), *map(str, paths)], capture_output=True, text=True, check=True)
        return [json.loads(line) for line in out.stdout.splitlines()]

    return run


@pytest.fixture(scope="session")
def mikktspace_ref(tmp_path_factory):
    """``mikktspace_ref(P, N, UV) -> (c, 4)`` reference tangents of unindexed corners
    (c = 3 * faces) from mikktspace-wasm, given uvtool's bottom-left UVs."""
    node = shutil.which("node")
    _need(node is not None, "node is not installed")
    _need((ROOT / "tests/js/node_modules/mikktspace").is_dir(), "mikktspace not installed (make node-tools)")
    script = ROOT / "tests" / "js" / "mikktspace_ref.mjs"

    def run(P, N, UV):
        d = tmp_path_factory.mktemp("mikk")
        for name, a in (("positions", P), ("normals", N), ("uvs", UV)):
            np.asarray(a, dtype=np.float32).tofile(d / f"{name}.f32")
        subprocess.run([node, str(script), str(d)], check=True, capture_output=True)
        return np.fromfile(d / "tangents.f32", dtype=np.float32).reshape(-1, 4).astype(np.float64)

    return run


def assert_valid_gltf(reports):
    for r in reports:
        assert r["errors"] == 0 and r["warnings"] == 0, r


@pytest.fixture
def square() -> Mesh:
    """Unit square in the z=0 plane, two triangles, identity UVs."""
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    F = np.array([[0, 1, 2], [0, 2, 3]])
    return Mesh(V, F, (UVSet(V[:, :2].copy(), F),), name="square")


@pytest.fixture
def cube() -> Mesh:
    """Unit cube, 12 outward-facing triangles; side s fills cell (s % 3, s // 3) of a
    3x2 atlas with a margin, so there are 6 charts and 24 distinct (position, UV) corners."""
    V = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    F = np.array([[q[0], q[1], q[2]] for q in quads] + [[q[0], q[2], q[3]] for q in quads])
    corner = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    UV = np.vstack([(0.1 + 0.8 * corner + [s % 3, s // 3]) / [3, 2] for s in range(6)])
    base = 4 * np.arange(6)[:, None]
    FUV = np.vstack([base + [0, 1, 2], base + [0, 2, 3]])
    return Mesh(V, F, (UVSet(UV, FUV),), name="cube")


def random_mesh(seed: int, n: int = 60, m: int = 120) -> Mesh:
    """Random triangles over random vertices, with random corner UVs (a soup of seams)."""
    rng = np.random.default_rng(seed)
    V = rng.normal(size=(n, 3))
    F = np.array([rng.choice(n, 3, replace=False) for _ in range(m)])
    UV = rng.random((n + 20, 2))
    FUV = rng.integers(0, len(UV), size=(m, 3))
    return Mesh(V, F, (UVSet(UV, FUV),), name=f"random{seed}")


def grid(n=6, w=1.0, h=1.0):
    """Flat n x n grid in z=0 over [0,w] x [0,h]: V (vertices, 3) and F (2 n^2, 3)."""
    xs, ys = np.linspace(0, w, n + 1), np.linspace(0, h, n + 1)
    V = np.array([[x, y, 0.0] for y in ys for x in xs])
    F = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            F += [[a, a + 1, a + n + 2], [a, a + n + 2, a + n + 1]]
    return V, np.array(F)
