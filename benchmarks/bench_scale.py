"""Speed at scale: seconds and peak memory of whole uvtool commands on a scaling
series, with xatlas (and Blender, when its bpy venv exists) beside `unwrap auto`.

Meshes (--series): ``spheres``, icospheres subdivided 6, 7 and 8 times (81,920,
327,680 and 1,310,720 faces; --max-subdivisions 9 adds 5.2M), each smooth and
with radial noise of about the edge length (2% of the radius at 6 subdivisions,
halved with every further one: the same roughness at every size, as a finer
scan of one surface has; a fixed 2% would make the finest spheres hedgehogs of
spikes nine edges tall); ``parts``, many separate pieces as kitbashed and CAD
assets are: 400 icospheres of 320 faces (128,000) and 3,000 boxes, cylinders,
spheres and tori of 12-320 faces at random sizes, places and turns (414,792), most of them
copies of one another up to a turn and a scale (``auto`` charts one of each: `unwrap.repeated_parts`),
and the same 3,000 each stretched along its axes at random, so that no two are alike; ``scan``, the corpus's kitten (a real scan, 106k faces) Loop-subdivided
once (425k) and twice (1.7M). `unwrap auto` runs in-process on both cores and,
pinned by ``taskset -c 0``, on one (each a fresh process's first call, numba's loads included),
and warm: the second call in a process.
Every command runs as its own process (so peak memory is the process's, from
wait4); xatlas runs with --xatlas-limit seconds and is reported as given up past
it, and unwrap auto past --unwrap-limit. Prints one JSON object. Goals (issue 11): unwrap auto at 1.3M faces under
5 s, time per face from 100k to 5M growing at most 1.3x, peak memory under 2 GB
at 5M; convert under 1.5 s, project within 1.5x of convert, analyze under 3 s and
bake of a 2048^2 normal:noise map (on the spherical projection) under 3 s at 1.3M faces.

Usage: python benchmarks/bench_scale.py [--max-subdivisions 8] [--commands convert,project,analyze,bake,unwrap]
       [--series spheres,parts,scan] [--xatlas-limit 120] [--unwrap-limit 900] [--skip-noisy]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
UVTOOL = [sys.executable, "-c", "import sys; from uvtool.cli.main import main; sys.argv[0] = 'uvtool'; main()"]
BPY = Path(os.environ.get("UVTOOL_BPY_PYTHON", Path.home() / ".cache/uvtool-bench/bpy-venv/bin/python"))


def timed(cmd: list[str], timeout: float | None = None) -> dict:
    """Seconds, peak resident MB and exit code of one process (killed past ``timeout``)."""
    t = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = None if timeout is None else t + timeout
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        if deadline is not None and time.perf_counter() > deadline:
            proc.kill()
            os.wait4(proc.pid, 0)
            return {"seconds": None, "gave_up_after": timeout}
        time.sleep(0.02)
    seconds = time.perf_counter() - t
    code = os.waitstatus_to_exitcode(status)
    out = {"seconds": round(seconds, 3), "peak_mb": round(usage.ru_maxrss / 1024, 1), "exit": code}
    if code != 0:
        out["error"] = proc.stderr.read().decode(errors="replace").strip().splitlines()[-1:]
    return out


def quality(report: dict) -> dict:
    """The figures a layout is judged by, from an analyze report."""
    inj = report["injectivity"]
    return {"charts": report["charts"]["count"], "stretch_l2": round(report["distortion"]["stretch_l2"], 4),
            "flips": inj["flipped_faces"], "overlaps": inj["overlapping_face_pairs"],
            "zero_area": inj["zero_area_uv_faces"], "utilization": round(report["texels"]["utilization"], 3),
            "seam_length": round(report["seams"]["length_normalized"], 1)}


def sphere(subdivisions: int, noisy: bool, folder: Path) -> Path:
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=subdivisions)
    V = np.asarray(s.vertices)
    if noisy:
        amplitude = 0.02 * 2.0 ** (6 - subdivisions)  # ~ the mean edge length
        V = V * (1 + amplitude * np.random.default_rng(0).standard_normal((len(V), 1)))
    return _saved(V, np.asarray(s.faces, dtype=np.int64), folder / f"ico{subdivisions}{'_noisy' if noisy else ''}.glb")


def _saved(V: np.ndarray, F: np.ndarray, path: Path) -> Path:
    from uvtool import Mesh
    from uvtool.io import write_mesh

    write_mesh(Mesh(V, F, name=path.stem), str(path))
    np.savez(path.with_suffix(".npz"), V=V, F=F)  # for Blender's script
    return path


def _parts(pieces: list, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The pieces (trimesh meshes) scaled, turned and placed at random on a grid, as one mesh."""
    from scipy.spatial.transform import Rotation

    side = int(np.ceil(np.sqrt(len(pieces))))
    Vs, Fs, offset = [], [], 0
    for k, piece in enumerate(pieces):
        V = np.asarray(piece.vertices) * rng.uniform(0.2, 0.45) @ Rotation.random(random_state=rng).as_matrix().T
        Vs.append(V + [k % side, k // side, rng.uniform(-0.2, 0.2)])
        Fs.append(np.asarray(piece.faces, dtype=np.int64) + offset)
        offset += len(V)
    return np.vstack(Vs), np.vstack(Fs)


def many_parts(kind: str, folder: Path) -> Path:
    import trimesh

    rng = np.random.default_rng(1)
    if kind == "spheres400":
        pieces = [trimesh.creation.icosphere(subdivisions=2)] * 400
    else:  # kitbash3000: boxes, cylinders, spheres and tori, 12-256 faces each
        make = [lambda: trimesh.creation.box(),
                lambda: trimesh.creation.cylinder(0.5, 1.0, sections=int(rng.integers(8, 33))),
                lambda: trimesh.creation.icosphere(subdivisions=int(rng.integers(1, 3))),
                lambda: trimesh.creation.torus(0.5, 0.15, major_sections=16, minor_sections=8)]
        pieces = [make[int(rng.integers(len(make)))]() for _ in range(3000)]
        if kind == "kitbash3000_distinct":  # each piece stretched along its axes: no two alike, nothing to reuse
            for piece in pieces:
                piece.vertices = np.asarray(piece.vertices) * rng.uniform(0.5, 2.0, 3)
    V, F = _parts(pieces, rng)
    return _saved(V, F, folder / f"{kind}.glb")


def scan(levels: int, folder: Path) -> Path:
    import trimesh

    from uvtool.io import read_mesh

    m = read_mesh(str(ROOT.parent / "shared" / "corpus" / "kitten.obj"))
    V, F = trimesh.remesh.subdivide_loop(m.V, m.F, iterations=levels)
    return _saved(np.asarray(V), np.asarray(F, dtype=np.int64), folder / f"kitten_loop{levels}.glb")


IN_PROCESS = """
import sys, time
import uvtool
from uvtool.io import read_mesh
mesh = read_mesh(sys.argv[1])
t = time.perf_counter()
uvtool.unwrap(mesh, "auto", measure=False)
print(time.perf_counter() - t)
"""
# The same call again in the same process: the code's speed without the first call's imports and numba loads.
IN_PROCESS_WARM = IN_PROCESS.replace("t = time.perf_counter()", 'uvtool.unwrap(mesh, "auto", measure=False)\nt = time.perf_counter()')


def seconds_printed(cmd: list[str], timeout: float) -> float | None:
    """The last line a process prints, as seconds (None past ``timeout`` or on failure)."""
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=True).stdout
        return round(float(out.strip().splitlines()[-1]), 3)
    except (subprocess.SubprocessError, ValueError, IndexError):
        return None


XATLAS = """
import sys, numpy as np, trimesh, xatlas
m = trimesh.load(sys.argv[1], force="mesh", process=False)
atlas = xatlas.Atlas(); atlas.add_mesh(np.asarray(m.vertices, np.float32), np.asarray(m.faces, np.uint32))
po = xatlas.PackOptions(); po.resolution = 1024; po.padding = 2
atlas.generate(pack_options=po)
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-subdivisions", type=int, default=8)
    ap.add_argument("--commands", default="convert,project,analyze,bake,unwrap")
    ap.add_argument("--xatlas-limit", type=float, default=120.0)
    ap.add_argument("--unwrap-limit", type=float, default=900.0, help="seconds before unwrap auto is given up")
    ap.add_argument("--skip-noisy", action="store_true")
    ap.add_argument("--series", default="spheres,parts,scan")
    args = ap.parse_args()
    commands = args.commands.split(",")
    series = args.series.split(",")
    work = Path(tempfile.mkdtemp(prefix="uvtool-bench-scale-"))
    meshes = []
    if "spheres" in series:
        meshes += [lambda s=sub, n=noisy: sphere(s, n, work) for sub in range(6, args.max_subdivisions + 1)
                   for noisy in ((False,) if args.skip_noisy else (False, True))]
    if "parts" in series:
        meshes += [lambda k=kind: many_parts(k, work) for kind in ("spheres400", "kitbash3000", "kitbash3000_distinct")]
    if "scan" in series:
        meshes += [lambda k=levels: scan(k, work) for levels in (1, 2)]
    rows = []
    for make in meshes:
        mesh = make()
        faces = int(np.load(mesh.with_suffix(".npz"))["F"].shape[0])
        row = {"mesh": mesh.stem, "faces": faces}
        out = str(work / "out.glb")
        if "convert" in commands:
            row["convert"] = timed([*UVTOOL, "convert", str(mesh), out, "--quiet"])
        if "project" in commands:
            row["project spherical"] = timed([*UVTOOL, "project", "spherical", str(mesh), "-o", out,
                                              "--report", str(work / "p.json")])
        if "analyze" in commands:
            row["analyze"] = timed([*UVTOOL, "analyze", out, "-o", str(work / "a.json")])
        if "bake" in commands:  # on the projected layout; the CLI's default 4 samples per texel, and 1
            for samples in (4, 1):  # (a rough sphere's projection folds: baked anyway, as timing is the point)
                row[f"bake normal:noise 2048 samples {samples}"] = timed(
                    [*UVTOOL, "bake", out, "-o", str(work / "b.glb"), "--source", "normal:noise",
                     "--resolution", "2048", "--samples", str(samples), "--allow-shared-texels"])
        if "unwrap" in commands:
            report = work / "u.json"
            report.unlink(missing_ok=True)
            row["unwrap auto"] = timed([*UVTOOL, "unwrap", "auto", str(mesh), "-o", out, "--report",
                                        str(report), "--quiet"], args.unwrap_limit)
            if row["unwrap auto"].get("seconds"):
                row["unwrap auto"]["seconds_per_million_faces"] = round(row["unwrap auto"]["seconds"] / faces * 1e6, 3)
                row["unwrap auto"]["quality"] = quality(json.loads(report.read_text()))
                row["unwrap auto"]["in_process_seconds"] = seconds_printed(
                    [sys.executable, "-c", IN_PROCESS, str(mesh)], args.unwrap_limit)
                row["unwrap auto"]["in_process_seconds_one_core"] = seconds_printed(
                    ["taskset", "-c", "0", sys.executable, "-c", IN_PROCESS, str(mesh)], args.unwrap_limit)
                row["unwrap auto"]["in_process_warm_seconds"] = seconds_printed(
                    [sys.executable, "-c", IN_PROCESS_WARM, str(mesh)], 2 * args.unwrap_limit)
            row["xatlas"] = timed([sys.executable, "-c", XATLAS, str(mesh)], args.xatlas_limit)
            if BPY.exists():
                row["blender"] = timed([str(BPY), str(ROOT / "benchmarks" / "blender_unwrap.py"),
                                        str(mesh.with_suffix(".npz")), str(work / "b.npz"), "--repeat", "1"],
                                       args.xatlas_limit)
                if row["blender"].get("exit") == 0:  # the UV operations alone, as the script times them
                    row["blender"]["uv_seconds"] = round(float(np.load(work / "b.npz")["seconds"]), 3)
        rows.append(row)
        print(json.dumps(row), file=sys.stderr)
    json.dump({"benchmark": "scale", "cpus": os.cpu_count(), "rows": rows}, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
