#!/usr/bin/env bash
# Benchmark of the out-of-core engine on meshes with triangles metres long (issue 4 section 7,
# peak RSS): two stations of the 100 M hall of scripts/scale-bench.sh (about 10 M triangles
# each), written as PLY meshes by `meshfuse convert`, with 20 k fins each added by
# scripts/break-ply.py (a face on a face's edge to a corner of a face up to 64 faces on in the
# file: some reach across a column's end, metres long). Fused with `fuse --store --threads 2`
# once per edge cap (`--mesh-max-edge`, 0: none); per run: seconds (total, tiles), tile runs
# and widened tiles, triangles loaded (sum, most in one run), faces dropped before fusing,
# output faces, peak RSS (/usr/bin/time). Writes out/fins/results.csv.
#
#   scripts/fins-bench.sh              # caps 0 and 0.25 m
#   CAPS="0.25 1" scripts/fins-bench.sh
#   THREADS=1 scripts/fins-bench.sh
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
build="${BUILD_DIR:-build}"
[ -f "$build/CMakeCache.txt" ] || cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target meshfuse meshfuse-scansim >/dev/null
bin="$build"/client/meshfuse
sim="$build"/tools/scansim/meshfuse-scansim
hall="${HALL_DIR:-out/scale/100m}"
out="${OUT_DIR:-out/fins}"
threads="${THREADS:-2}"
mkdir -p "$hall" "$out"
inputs=()
k=0
for st in 4,4,1.5 10,12,1.5; do  # stations 0 and 1 of scale-bench.sh's 100 M hall
  ptx="$hall/station$k.ptx"
  [ -f "$ptx" ] || "$sim" -q -o "$ptx" --station "$st" --h-step-deg 0.1 --v-step-deg 0.1 \
    --k 1e-5 --seed $((k + 1))
  ply="$out/station$k.ply"
  fins="$out/station$k-fins.ply"
  if [ ! -f "$fins" ]; then
    [ -f "$ply" ] || "$bin" convert "$ptx" -o "$ply"
    /usr/bin/python3 scripts/break-ply.py "$ply" "$fins" --twins 0 --fins 20000 --seed $((k + 5))
  fi
  inputs+=("$fins")
  k=$((k + 1))
done

csv="$out/results.csv"
[ -f "$csv" ] || echo "cap_m,threads,input_triangles,dropped,output_faces,tile_runs,widened,loaded,max_loaded,tiles_s,total_s,peak_rss_mib" >"$csv"
for cap in ${CAPS:-0 0.25}; do
  store="$out/store"
  rm -rf "$store"
  /usr/bin/time -f "%M" -o "$out/rss.txt" "$bin" fuse "${inputs[@]}" -o "$out/fused.ply" \
    --preset tls --min-gap 0.02 --max-gap 0.08 --store "$store" --threads "$threads" \
    --mesh-max-edge "$cap" --stats-json "$out/stats-$cap.json" -q
  rm -rf "$store" "$out/fused.ply"
  /usr/bin/python3 - "$out/stats-$cap.json" "$cap" "$threads" "$(tail -1 "$out/rss.txt")" \
    >>"$csv" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
cap, threads, rss_kib = sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
t = s["tiles"]
tri = sum(i["triangles"] + i["repaired_dropped"] for i in s["inputs"])
dropped = sum(i["repaired_dropped"] for i in s["inputs"])
print(f'{cap},{threads},{tri},{dropped},{s["output"]["faces"]},{t["runs"]},{t["widened"]},'
      f'{t["loaded"]},{t["max_loaded"]},{s["seconds"]["tiles"]:.1f},{s["seconds"]["total"]:.1f},'
      f'{rss_kib / 1024:.0f}')
EOF
  tail -1 "$csv"
done
