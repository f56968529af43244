#!/usr/bin/env bash
# Compares two meshfuse binaries on the 10 Stanford bunny scans (read to write, one core), the
# way speed changes are judged here: this machine's speed drifts by up to 2x from one hour to
# the next, so the two builds run alternately in the same minutes (A B, then B A, ...), and the
# medians of each phase (`--stats-json` seconds) are compared. Also checks that both write the
# same bytes. PAUSE=S waits S seconds before each run: run back to back, a run reuses memory the
# one before it has just freed, which the kernel hands out already backed by the hypervisor;
# after a pause of a few seconds (4 s here) the guest has reported it free (virtio-balloon free page
# reporting, 2 MiB blocks) and every page is first touched again, as in a single run of the demo.
#
#   scripts/compare-builds.sh OLD/client/meshfuse NEW/client/meshfuse [RUNS]   # RUNS=8
#   PAUSE=4 scripts/compare-builds.sh OLD NEW 6                                # cold runs
set -euo pipefail
if [ $# -lt 2 ] || [ "$1" = "-h" ] || [ "$1" = "--help" ]; then
  sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
a=$(realpath "$1")
b=$(realpath "$2")
runs="${3:-8}"
data="${MESHFUSE_DATA:-$(dirname "$0")/../../shared/data}"
dir="$data/stanford-bunny/data"
if [ ! -f "$dir/bun.conf" ]; then
  echo "compare-builds: $dir/bun.conf not found (set MESHFUSE_DATA to the folder holding stanford-bunny/)" >&2
  exit 2
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
scans=(bun000.ply bun045.ply bun090.ply bun180.ply bun270.ply bun315.ply chin.ply ear_back.ply
  top2.ply top3.ply)
cd "$dir"
for i in $(seq "$runs"); do
  order="A B"
  [ $((i % 2)) = 0 ] && order="B A"
  for t in $order; do
    bin=$a
    [ "$t" = B ] && bin=$b
    [ "${PAUSE:-0}" = 0 ] || sleep "$PAUSE"
    "$bin" fuse --conf bun.conf -o "$tmp/$t.ply" --quiet --stats-json "$tmp/$t.$i.json" "${scans[@]}"
  done
done
python3 - "$tmp" "$runs" "$a" "$b" <<'EOF'
import json, statistics, sys
tmp, runs = sys.argv[1], int(sys.argv[2])
keys = ["read", "triangulate", "prepare", "reduce", "reduce_decide", "merge", "write", "total"]
print(f"median of {runs} runs, ms (A = {sys.argv[3]}, B = {sys.argv[4]})")
print("   " + "".join(f"{k:>15}" for k in keys))
for t in "AB":
    s = [json.load(open(f"{tmp}/{t}.{i}.json"))["seconds"] for i in range(1, runs + 1)]
    print(f"{t}: " + "".join(f"{statistics.median(x[k] for x in s) * 1000:15.0f}" for k in keys))
EOF
if cmp -s "$tmp/A.ply" "$tmp/B.ply"; then echo "outputs: byte-identical"; else echo "outputs: DIFFER"; fi
