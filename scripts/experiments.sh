#!/usr/bin/env bash
# Reruns every experiment in the README: the paper's split bunny (both reduce rules, with and
# without noise) and the 10 registered range scans. Prints the README's tables and redraws its
# pictures in docs/images/. Timings come from meshfuse-bench (median of repeated runs).
# Needs the Stanford bunny data in $MESHFUSE_DATA or ../shared/data.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
ninja -C build meshfuse meshfuse-render meshfuse-bunny-split meshfuse-bench >/dev/null
data="${MESHFUSE_DATA:-../shared/data}"
bunny="$data/stanford-bunny"
[ -f "$bunny/data/bun.conf" ] || { echo "experiments: no Stanford bunny data in $data" >&2; exit 2; }
out=out/experiments
mkdir -p "$out" docs/images
build/tools/meshfuse-bunny-split "$bunny/reconstruction/bun_zipper.ply" -o "$out/split" >/dev/null

for rule in hole-free paper; do
  for part in bottom bottom_noisy; do
    build/client/meshfuse fuse -q --preset bunny --min-gap 0.001 --max-gap 0.005 --reduce-rule $rule \
      -o "$out/split_${part}_$rule.ply" "$out/split/$part.ply" "$out/split/top.ply" \
      --stats-json "$out/split_${part}_$rule.json"
  done
done
build/client/meshfuse fuse -q --conf "$bunny/data/bun.conf" -o "$out/scans10.ply" --stats-json "$out/scans10.json"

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

build/tools/meshfuse-render "$out/split_bottom_hole-free.ply" -o docs/images/bunny_split.png --view 30,10 --size 800x640
build/tools/meshfuse-render "$out/split_bottom_noisy_hole-free.ply" -o docs/images/bunny_split_noisy.png --view 30,10 --size 800x640
build/tools/meshfuse-render "$out/scans10.ply" -o docs/images/bunny_10_scans.png --view 0,10 --size 800x640
echo
build/tools/meshfuse-bench --data "$data" --repeat "${REPEAT:-7}"
