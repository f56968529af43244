#!/usr/bin/env bash
# Reruns every experiment in the README: the paper's split bunny (both reduce rules, with and
# without noise), the 10 registered range scans, and the TLS claim on a simulated hall (about
# 10 M points; set TLS_STEP=0.5 for a quick run). Prints the README's tables and redraws its
# pictures in docs/images/. Timings come from meshfuse-bench (median of repeated runs).
# Needs the Stanford bunny data in $MESHFUSE_DATA or ../shared/data.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
build="${BUILD_DIR:-build}"
# A fresh build directory uses Ninja; an existing one keeps its generator.
[ -f "$build/CMakeCache.txt" ] || cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target meshfuse meshfuse-render meshfuse-bunny-split meshfuse-bench \
  meshfuse-scansim meshfuse-tls-claim meshfuse-ptx-bench >/dev/null
data="${MESHFUSE_DATA:-../shared/data}"
bunny="$data/stanford-bunny"
[ -f "$bunny/data/bun.conf" ] || { echo "experiments: no Stanford bunny data in $data" >&2; exit 2; }
out=out/experiments
mkdir -p "$out" docs/images
"$build"/tools/meshfuse-bunny-split "$bunny/reconstruction/bun_zipper.ply" -o "$out/split" >/dev/null

for rule in hole-free paper; do
  for part in bottom bottom_noisy; do
    "$build"/client/meshfuse fuse -q --preset bunny --min-gap 0.001 --max-gap 0.005 --reduce-rule $rule \
      -o "$out/split_${part}_$rule.ply" "$out/split/$part.ply" "$out/split/top.ply" \
      --stats-json "$out/split_${part}_$rule.json"
  done
done
"$build"/client/meshfuse fuse -q --conf "$bunny/data/bun.conf" -o "$out/scans10.ply" --stats-json "$out/scans10.json"

python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
print("| mesh 1 | reduce rule | deleted | created (seeds + stitched) | border edges before merge -> after |")
print("|---|---|---:|---:|---:|")
for part, name in (("bottom", "bottom"), ("bottom_noisy", "bottom + noise")):
    for rule in ("hole-free", "paper"):
        j = json.load(open(f"{out}/split_{part}_{rule}.json"))
        deleted = sum(i["deleted"] + i["dropped_bow_tie"] for i in j["inputs"])
        c = j["created"]
        print(f"| {name} | {rule} | {deleted:,} | {c['seeds'] + c['stitched']:,} ({c['seeds']:,} + {c['stitched']:,}) "
              f"| {j['border_edges']['before']:,} -> {j['border_edges']['after']:,} |")
j = json.load(open(f"{out}/scans10.json"))
tri = sum(i["triangles"] for i in j["inputs"])
deleted = sum(i["deleted"] + i["dropped_bow_tie"] for i in j["inputs"])
c = j["created"]
print()
print("| inputs | triangles in | deleted | created (seeds + stitched) | faces out | vertices out | border edges before merge -> after | seconds (read, triangulate, fuse, write) |")
print("|---|---:|---:|---:|---:|---:|---:|---|")
s = j["seconds"]
print(f"| 10 range scans | {tri:,} | {deleted:,} | {c['seeds'] + c['stitched']:,} ({c['seeds']:,} + {c['stitched']:,}) "
      f"| {j['output']['faces']:,} | {j['output']['vertices']:,} | {j['border_edges']['before']:,} -> {j['border_edges']['after']:,} "
      f"| {s['total']:.2f} ({s['read']:.2f}, {s['triangulate']:.2f}, {s['prepare'] + s['reduce'] + s['merge']:.2f}, {s['write']:.2f}) |")
PY

"$build"/tools/meshfuse-render "$out/split_bottom_hole-free.ply" -o docs/images/bunny_split.png --view 30,10 --size 800x640
"$build"/tools/meshfuse-render "$out/split_bottom_noisy_hole-free.ply" -o docs/images/bunny_split_noisy.png --view 30,10 --size 800x640
"$build"/tools/meshfuse-render "$out/scans10.ply" -o docs/images/bunny_10_scans.png --view 0,10 --size 800x640
echo
"$build"/tools/meshfuse-bench --data "$data" --repeat "${REPEAT:-7}"

# The TLS claim: two stations 20 m apart, 0.1 degree steps (10.8 M points).
echo
"$build"/tools/meshfuse-tls-claim --step-deg "${TLS_STEP:-0.1}" --work-dir "$out/tls-claim"
rm -f "$out/tls-claim/hall.ptx"
# A Fig. 7 like detail: two stations equally far from relief 0 of the default hall, 0.05 degree
# steps over the west wall, so the seam runs through the relief; merge's triangles in red.
"$build"/tools/scansim/meshfuse-scansim -q -o "$out/relief.ptx" --scene-json "$out/relief.scene.json" \
  --station 3,3.5,2.3,180 --station 3,9.86,2.3,180 --h-step-deg 0.05 --v-step-deg 0.05 \
  --h-fov-deg 130 --v-min-deg -30 --v-max-deg 30 --k 1e-5 --decimals shortest
"$build"/client/meshfuse fuse -q "$out/relief.ptx" -o "$out/relief.ply" --preset tls \
  --min-gap 0.01 --max-gap 0.04 --stats-json "$out/relief.json"
"$build"/tools/meshfuse-render "$out/relief.ply" -o docs/images/hall_relief_fused.png \
  --center 0,6.68,2.31 --extent 1.0 --size 800x600 --view -90,0
"$build"/client/meshfuse fuse -q "$out/relief.ptx" -o "$out/relief-rings0.ply" --preset tls \
  --min-gap 0.01 --max-gap 0.04 --quality-rings 0 --stats-json "$out/relief-rings0.json"
"$build"/tools/meshfuse-render "$out/relief-rings0.ply" -o docs/images/hall_relief_rings0.png \
  --center 0,6.68,3.6 --extent 0.6 --size 600x460 --view -90,0
"$build"/tools/meshfuse-render "$out/relief.ply" -o docs/images/hall_relief_rings2.png \
  --center 0,6.68,3.6 --extent 0.6 --size 600x460 --view -90,0
python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
print()
print("| quality rings | deleted | dropped (bow-ties) | created | border edges: input -> before merge -> after |")
print("|---:|---:|---:|---:|---|")
for rings, f in ((0, "relief-rings0"), (2, "relief")):
    j = json.load(open(f"{out}/{f}.json"))
    d = sum(i["deleted"] for i in j["inputs"]); b = sum(i["dropped_bow_tie"] for i in j["inputs"])
    c = j["created"]; e = j["border_edges"]
    print(f"| {rings} | {d:,} | {b:,} | {c['seeds'] + c['stitched']:,} | {e['input']:,} -> {e['before']:,} -> {e['after']:,} |")
PY
rm -f "$out/relief.ptx" "$out/relief-rings0.ply"
echo
"$build"/tools/meshfuse-ptx-bench
