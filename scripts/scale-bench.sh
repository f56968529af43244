#!/usr/bin/env bash
# Scale benchmark of the out-of-core engine (issue 4 section 7): simulated halls from about 1 M
# to about 100 M triangles (meshfuse-scansim, one PTX per station), each fused with
# `meshfuse fuse --store` on 1 and 2 threads with default tiling. Per run: seconds per phase
# (ingest = read + triangulate + bucket into the store, tiles, write), input triangles/s per
# core end to end, peak RSS (/usr/bin/time), store size. Writes out/scale/results.csv and a
# log-log plot out/scale/scale.svg.
#
#   scripts/scale-bench.sh            # the sizes below: 1m 10m 100m (and 80m: two big scans)
#   scripts/scale-bench.sh 1m 10m     # some of them
#   THREADS="2" scripts/scale-bench.sh 100m
#   PAIRS=5 scripts/scale-bench.sh 10m   # 1 and 2 threads alternated 5 times: speedup per pair
#   CEILING=1 scripts/scale-bench.sh 10m # also: two 1-thread runs at once, against one alone
#                                        # (what this machine's two cores give independent
#                                        # jobs: the most 2 threads could gain)
#
# The machine's speed drifts (by up to 2x over hours), so a speedup is only read from runs made
# next to each other: with PAIRS > 1 the thread counts take turns and the script prints, per
# size, each turn's 1-thread time over its other times, and their median.
set -euo pipefail
cd "$(dirname "$0")/.."
build="${BUILD_DIR:-build}"
[ -f "$build/CMakeCache.txt" ] || cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target meshfuse meshfuse-scansim >/dev/null
bin="$build"/client/meshfuse
sim="$build"/tools/scansim/meshfuse-scansim
out="${OUT_DIR:-out/scale}"
mkdir -p "$out"
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(1m 10m 100m)
threads_list=(${THREADS:-1 2})
pairs="${PAIRS:-1}"
this_run=$(mktemp)
trap 'rm -f "$this_run"' EXIT

# name -> "step_deg station station ...": stations spread over the 30 x 16 m hall.
declare -A hall=(
  [1m]="0.45 5,4,1.5 25,12,1.5"
  [10m]="0.2 5,4,1.5 25,12,1.5 15,8,1.5 10,12,1.5"
  [100m]="0.1 4,4,1.5 10,12,1.5 15,4,1.5 20,12,1.5 26,4,1.5 4,12,1.5 10,4,1.5 15,12,1.5 20,4,1.5 26,12,1.5"
  # Two stations of about 40 M triangles each (800 MB PTX files): large single scans, which
  # ingest streams band by band (fuse --stream-ptx).
  [80m]="0.05 7.5,4,1.5 22.5,12,1.5"
)

csv="$out/results.csv"
[ -f "$csv" ] || echo "name,threads,input_triangles,output_faces,tiles,tile_size,ingest_s,tiles_s,write_s,total_s,triangles_per_s_per_core,peak_rss_mib,store_mib,ptx_mib" >"$csv"
for name in "${sizes[@]}"; do
  spec="${hall[$name]:?unknown size $name (1m, 10m, 100m)}"
  read -r step stations <<<"$spec"
  dir="$out/$name"
  mkdir -p "$dir"
  inputs=()
  k=0
  for st in $stations; do
    ptx="$dir/station$k.ptx"
    if [ ! -f "$ptx" ]; then
      "$sim" -q -o "$ptx" --station "$st" --h-step-deg "$step" --v-step-deg "$step" --k 1e-5 --seed $((k + 1))
    fi
    inputs+=("$ptx")
    k=$((k + 1))
  done
  ptx_mib=$(du -sm "$dir"/station*.ptx | awk '{s += $1} END {print s}')
  for ((turn = 1; turn <= pairs; turn++)); do
  for threads in "${threads_list[@]}"; do
    store="$dir/store$threads"
    rm -rf "$store" "$dir/fused$threads.ply"
    /usr/bin/time -f "%M" -o "$dir/rss$threads.txt" \
      "$bin" fuse "${inputs[@]}" -o "$dir/fused$threads.ply" --preset tls --min-gap 0.02 \
      --max-gap 0.08 --store "$store" --threads "$threads" --stats-json "$dir/stats$threads.json" -q
    rss_kib=$(tail -1 "$dir/rss$threads.txt")
    store_mib=$(du -sm "$store" | cut -f1)
    python3 - "$dir/stats$threads.json" "$name" "$threads" "$rss_kib" "$store_mib" "$ptx_mib" >>"$csv" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
name, threads, rss_kib, store_mib, ptx_mib = sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5], sys.argv[6]
tri = sum(i["triangles"] for i in s["inputs"])
sec = s["seconds"]
print(f'{name},{threads},{tri},{s["output"]["faces"]},{s["tiles"]["tiles"]},{s["tiles"]["tile_size"]:.3g},'
      f'{sec["ingest"]:.2f},{sec["tiles"]:.2f},{sec["write"]:.2f},{sec["total"]:.2f},'
      f'{tri / sec["total"] / threads:.0f},{rss_kib / 1024:.0f},{store_mib},{ptx_mib}')
EOF
    tail -1 "$csv" | tee -a "$this_run"
    rm -rf "$store" "$dir/fused$threads.ply"
  done
  done
  if [ "${CEILING:-0}" = 1 ]; then
    # The same 1-thread job alone, then two copies of it at once (own stores and outputs).
    one() {
      rm -rf "$dir/ceiling$1.store"
      /usr/bin/time -f "%e" -o "$dir/ceiling$1.txt" "$bin" fuse "${inputs[@]}" \
        -o "$dir/ceiling$1.ply" --preset tls --min-gap 0.02 --max-gap 0.08 \
        --store "$dir/ceiling$1.store" --threads 1 -q
      rm -rf "$dir/ceiling$1.store" "$dir/ceiling$1.ply"
    }
    one 0
    one 1 &
    one 2
    wait
    python3 - "$name" "$dir"/ceiling{0,1,2}.txt <<'EOF' | tee -a "$out/ceiling.txt"
import sys
alone, a, b = (float(open(f).read().split()[-1]) for f in sys.argv[2:])
print(f"{sys.argv[1]}: one 1-thread run alone {alone:.1f} s, two at once {a:.1f} and {b:.1f} s: "
      f"the two cores give {2 * alone / max(a, b):.2f}x the work of one")
EOF
    rm -f "$dir"/ceiling{0,1,2}.txt
  fi
done

# Speedups, from this invocation's runs only: turn k's 1-thread run against its other runs.
python3 - "$this_run" "${#threads_list[@]}" <<'EOF'
import statistics, sys
rows = [l.strip().split(",") for l in open(sys.argv[1]) if l.strip()]
per_turn = int(sys.argv[2])
by_name = {}
for r in rows: by_name.setdefault(r[0], []).append(r)
for name, rs in by_name.items():
    ratios = {}
    for k in range(0, len(rs), per_turn):
        turn = {int(r[1]): float(r[9]) for r in rs[k:k + per_turn]}
        if 1 not in turn: continue
        for t, s in turn.items():
            if t != 1: ratios.setdefault(t, []).append(turn[1] / s)
    for t, v in sorted(ratios.items()):
        print(f"{name}: {t} threads against 1, end to end: " + " ".join(f"{x:.2f}x" for x in v) +
              f" (median {statistics.median(v):.2f}x of {len(v)} turns)")
EOF

# The plot: total seconds against input triangles, one line per thread count (log-log SVG).
python3 - "$csv" "$out/scale.svg" <<'EOF'
import csv, math, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))
W, H, L, B = 560, 380, 70, 50
xs = [int(r["input_triangles"]) for r in rows]; ys = [float(r["total_s"]) for r in rows]
if not rows: sys.exit(0)
x0, x1 = math.log10(min(xs)) - 0.1, math.log10(max(xs)) + 0.1
y0, y1 = math.log10(min(ys)) - 0.1, math.log10(max(ys)) + 0.1
X = lambda v: L + (math.log10(v) - x0) / (x1 - x0) * (W - L - 20)
Y = lambda v: H - B - (math.log10(v) - y0) / (y1 - y0) * (H - B - 20)
svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
       f'<rect width="{W}" height="{H}" fill="white"/>',
       f'<line x1="{L}" y1="{H-B}" x2="{W-20}" y2="{H-B}" stroke="black"/><line x1="{L}" y1="20" x2="{L}" y2="{H-B}" stroke="black"/>']
for e in range(math.ceil(x0), math.floor(x1) + 1):
    svg.append(f'<text x="{X(10**e):.0f}" y="{H-B+16}" text-anchor="middle">1e{e}</text>')
for e in range(math.ceil(y0), math.floor(y1) + 1):
    svg.append(f'<text x="{L-6}" y="{Y(10**e)+4:.0f}" text-anchor="end">{10**e:g} s</text>')
svg.append(f'<text x="{(L+W)/2}" y="{H-12}" text-anchor="middle">input triangles</text>')
colors = {"1": "#1f77b4", "2": "#d62728"}
for t in sorted({r["threads"] for r in rows}):
    runs = {}  # (several turns of one size: their median)
    for r in rows:
        if r["threads"] == t: runs.setdefault(int(r["input_triangles"]), []).append(float(r["total_s"]))
    pts = sorted((x, statistics.median(v)) for x, v in runs.items())
    c = colors.get(t, "gray")
    svg.append('<polyline fill="none" stroke="%s" stroke-width="2" points="%s"/>' % (c, " ".join(f"{X(x):.1f},{Y(y):.1f}" for x, y in pts)))
    for x, y in pts: svg.append(f'<circle cx="{X(x):.1f}" cy="{Y(y):.1f}" r="3" fill="{c}"/>')
    svg.append(f'<text x="{L+10}" y="{30 + 16 * int(t)}" fill="{c}">{t} thread{"s" if t != "1" else ""} (ingest + fuse + write)</text>')
svg.append('</svg>')
open(sys.argv[2], "w").write("\n".join(svg))
EOF
echo "meshfuse scale benchmark: wrote $csv and $out/scale.svg"
