#!/usr/bin/env bash
# The main job, no download needed: a virtual terrestrial laser scanner (meshfuse-scansim)
# scans an analytic hall from three stations (about 4 M points, deterministic), meshfuse fuses
# the multi-scan PTX with the tls weights, and meshfuse eval measures the result against the
# hall's exact surfaces, next to the plain union of the scans. Output in out/hall/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
build="${BUILD_DIR:-build}"
# A fresh build directory uses Ninja; an existing one keeps its generator.
[ -f "$build/CMakeCache.txt" ] || cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target meshfuse meshfuse-scansim meshfuse-render
out=out/hall
mkdir -p "$out"
bin="$build"/client/meshfuse

# Three stations, 0.2 degree steps (35 mm between points at 10 m); range noise grows with
# range: 0.5 mm + 1e-5 d^2 (0.75 mm at 5 m, 4.5 mm at 20 m).
"$build"/tools/scansim/meshfuse-scansim -o "$out/hall.ptx" --scene-json "$out/hall.scene.json" \
  --station 5,4,1.5 --station 25,12,1.5 --station 15,8,1.5 \
  --h-step-deg 0.2 --v-step-deg 0.2 --k 1e-5
"$bin" fuse "$out/hall.ptx" -o "$out/fused.ply" --preset tls --min-gap 0.02 --max-gap 0.08 \
  --stats-json "$out/stats.json"
"$bin" convert "$out/hall.ptx" -o "$out/union.ply" -q
echo
echo "== fused (tls weights) against the true surfaces =="
"$bin" eval "$out/fused.ply" --scene "$out/hall.scene.json" --json "$out/eval.json"
echo
echo "== for comparison: the union of the three scans, nothing fused =="
"$bin" eval "$out/union.ply" --scene "$out/hall.scene.json" --json "$out/eval-union.json"
# Two details seen from inside the hall, a colour per scan, merge's triangles in red: relief 0
# of the default hall (west wall, reliefs[0] in hall.scene.json), and the south wall at
# x = 12.4 m, where stations 0 and 2 are equally far and the fused mesh changes scan.
"$build"/tools/meshfuse-render "$out/fused.ply" -o "$out/relief.png" --center 0,6.68,2.31 --extent 2.2 --view -90,0
"$build"/tools/meshfuse-render "$out/fused.ply" -o "$out/seam.png" --center 12.4,0,2.5 --extent 2 --view 0,-90
echo
echo "meshfuse demo: wrote $out/{hall.ptx,hall.scene.json,fused.ply,stats.json,eval.json,relief.png,seam.png}"
