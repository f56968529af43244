#!/usr/bin/env bash
# Installs the Debian 12 packages meshfuse builds with, if any are missing (apt, as root or via
# sudo). Nothing is downloaded at build or run time beyond these packages.
set -euo pipefail
packages=(
  cmake ninja-build g++ pkg-config python3
  libgtest-dev libgmock-dev           # tests
  libcli11-dev nlohmann-json3-dev     # command line, stats JSON
  libpng-dev                          # meshfuse-render
  libnanoflann-dev                    # the k-d tree the benchmark compares with
  libcgal-dev libopenmesh-dev         # independent oracles in the tests
  libtbb-dev                          # the tiled engine's workers
  librocksdb-dev                      # the tile store
  libjemalloc-dev                     # malloc with huge pages (CMakeLists.txt says why)
  python3-numpy                       # scripts/break-ply.py (benchmark inputs)
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "meshfuse: installing ${missing[*]}" >&2
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
