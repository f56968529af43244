#!/usr/bin/env bash
# The second example: fuse the 10 Stanford bunny range scans (registered by
# bun.conf) into one mesh whose every vertex is an original measurement, then draw it.
# Output in out/bunny/: fused.ply, fused.png (merge's triangles red), stats.json.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
build="${BUILD_DIR:-build}"
# A fresh build directory uses Ninja; an existing one keeps its generator.
[ -f "$build/CMakeCache.txt" ] || cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target meshfuse meshfuse-render
data="${MESHFUSE_DATA:-../shared/data}"
conf="$data/stanford-bunny/data/bun.conf"
if [ ! -f "$conf" ]; then
  echo "meshfuse demo: $conf not found. Get bunny.tar.gz from The Stanford 3D Scanning Repository" >&2
  echo "(http://graphics.stanford.edu/data/3Dscanrep/), unpack it as <DIR>/stanford-bunny/{data,reconstruction}," >&2
  echo "and run again with MESHFUSE_DATA=<DIR>." >&2
  exit 2
fi
mkdir -p out/bunny
"$build"/client/meshfuse fuse --conf "$conf" -o out/bunny/fused.ply --stats-json out/bunny/stats.json
"$build"/tools/meshfuse-render out/bunny/fused.ply -o out/bunny/fused.png --view 0,10
echo "meshfuse demo: wrote out/bunny/fused.ply, out/bunny/fused.png, out/bunny/stats.json"
