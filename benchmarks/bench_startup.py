"""Start-up: wall time of whole `uvtool` processes, and what they import.

Goals (issue 11): `uvtool --help` and `uvtool --version` under 0.15 s,
`uvtool info` of a 6k-face OBJ under 0.4 s. Prints one JSON object: the median
seconds of each command over --repeat runs, and for `info` the ten imports
with the largest cumulative time (`python -X importtime`).

Usage: python benchmarks/bench_startup.py [--repeat 15]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
UVTOOL = [sys.executable, "-c", "import sys; from uvtool.cli.main import main; sys.argv[0] = 'uvtool'; main()"]
COMMANDS = {
    "python -c pass": [sys.executable, "-c", "pass"],
    "uvtool --version": [*UVTOOL, "--version"],
    "uvtool --help": [*UVTOOL, "--help"],
    "uvtool info spot.obj (5,856 faces)": [*UVTOOL, "info", str(ROOT / "data" / "spot.obj")],
    "uvtool info spot.obj --json": [*UVTOOL, "info", str(ROOT / "data" / "spot.obj"), "--json"],
}


def median_seconds(cmd: list[str], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True)
        times.append(time.perf_counter() - t)
    return round(statistics.median(times), 4)


def top_imports(cmd: list[str], n: int = 10) -> list[dict]:
    """The n imports made at top level (not from inside another import) with the largest cumulative time."""
    err = subprocess.run([cmd[0], "-X", "importtime", *cmd[1:]], capture_output=True, text=True).stderr
    rows = []
    for line in err.splitlines():
        if not line.startswith("import time:") or "cumulative" in line:
            continue
        self_us, cum_us, name = line[len("import time:"):].split("|")
        if not name.startswith(" ") or name.startswith("  "):  # nested imports are indented further
            continue
        rows.append({"module": name.strip(), "self_s": int(self_us) / 1e6, "cumulative_s": int(cum_us) / 1e6})
    return sorted(rows, key=lambda r: -r["cumulative_s"])[:n]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args()
    out = {"benchmark": "startup", "repeat": args.repeat, "median_seconds": {}}
    for label, cmd in COMMANDS.items():
        out["median_seconds"][label] = median_seconds(cmd, args.repeat)
    out["info_top_imports"] = top_imports(COMMANDS["uvtool info spot.obj (5,856 faces)"])
    json.dump(out, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
