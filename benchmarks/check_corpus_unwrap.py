"""Run every chart method (lscm, harmonic, arap, slim) and auto on every corpus mesh and
check each result with `analyze`: flip-free, overlap-free, no collapsed or non-finite UV
faces, inside [0,1]^2 - or a clear UVToolError. Prints one JSON object; exit 1 if any
method crashed or returned an invalid layout.

Usage: python benchmarks/check_corpus_unwrap.py [--methods lscm,harmonic,arap,slim,auto]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

from uvtool.errors import UVToolError
from uvtool.io import read_mesh
from uvtool.metrics import analyze
from uvtool.unwrapping import unwrap, valid_layout
from uvtool.unwrapping import UnwrapOptions

CORPUS = Path(__file__).resolve().parents[2] / "shared" / "corpus"
EXT = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf")


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--methods", default="lscm,harmonic,arap,slim,auto")
    ap.add_argument("--meshes", help="comma-separated corpus file names (default: all)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    rows, bad = [], 0
    names = set(args.meshes.split(",")) if args.meshes else None
    for path in sorted(p for p in CORPUS.iterdir() if p.suffix.lower() in EXT and (names is None or p.name in names)):
        try:
            mesh = read_mesh(str(path))
        except UVToolError as exc:
            rows.append({"mesh": path.name, "read_error": str(exc)})
            continue
        for method in args.methods.split(","):
            row = {"mesh": path.name, "faces": int(len(mesh.F)), "method": method}
            t = time.perf_counter()
            try:
                res = unwrap(mesh, method, UnwrapOptions(resolution=1024))
                info = res.info
                row["seconds"] = round(time.perf_counter() - t, 3)
                r = analyze(res.mesh, resolution=1024).report  # the mesh's document kept: instances share UVs
                ok, why = valid_layout(r)
                row.update({"valid": ok, "problems": why, "charts": r["charts"]["count"],
                            "stretch_l2": r["distortion"]["stretch_l2"], "utilization": r["texels"]["utilization"],
                            "chart_methods": info.get("chart_methods")})
                bad += not ok
            except UVToolError as exc:
                row.update({"seconds": round(time.perf_counter() - t, 3), "error": str(exc)})
            except Exception as exc:  # a crash: exactly what this check exists to catch
                row.update({"crash": f"{type(exc).__name__}: {exc}"})
                bad += 1
            rows.append(row)
            print(json.dumps(row), file=sys.stderr)
    json.dump({"check": "corpus unwrap", "failures": bad, "results": rows}, sys.stdout, indent=1)
    print()
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
