#!/usr/bin/env bash
# numba compiles each kernel on its first use in a fresh clone (into __pycache__, kept for later
# runs): about three minutes on this machine's two cores when the tests meet the kernels one by
# one. Two processes meet the unwrap/analyze kernels and the bake/picture kernels side by side
# first, on data/spot.obj, so the tests load them from the cache. A failure here is a failure.
set -euo pipefail
cd "$(dirname "$0")/.."
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
uvtool=.venv/bin/uvtool
"$uvtool" unwrap auto data/spot.obj -o "$work/auto.glb" --report "$work/auto.json" --quiet &
unwrap=$!
( "$uvtool" project spherical data/spot.obj -o "$work/sph.glb" --quiet >/dev/null
  "$uvtool" bake "$work/sph.glb" -o "$work/bake.glb" --source normal:noise --resolution 256 --allow-shared-texels >/dev/null
  "$uvtool" render "$work/bake.glb" -o "$work/render.png" >/dev/null
  "$uvtool" plot "$work/sph.glb" -o "$work/plot.png" --color stretch >/dev/null ) &
pictures=$!
wait "$unwrap"
wait "$pictures"
