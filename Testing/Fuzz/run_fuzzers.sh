#!/usr/bin/env bash
# Runs each libFuzzer harness for the given number of seconds (default 60), one at a time,
# seeded with the bad-input corpus (and the shipped template), in build-fuzz/ (configured
# here with clang and AVM_FUZZ=ON when absent). Crashes land in build-fuzz/fuzz-out/<name>/.
#   bash Testing/Fuzz/run_fuzzers.sh [seconds] [build dir]
set -euo pipefail
seconds=${1:-60}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=${2:-$here/build-fuzz}
if [ ! -f "$build/build.ninja" ]; then
  cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DAVM_FUZZ=ON \
    -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++
fi
cmake --build "$build" -j2
bad=$here/Testing/Data/bad
out=$build/fuzz-out
# seeds DIR PREFIX_BYTE FILES...: the file harnesses take the format from the first byte.
seeds() {
  local dir=$1 byte=$2; shift 2
  mkdir -p "$dir"
  for f in "$@"; do [ -f "$f" ] && { printf "\\x$(printf %02x "$byte")"; cat "$f"; } > "$dir/$(basename "$f")"; done
}
rm -rf "$out"; mkdir -p "$out"
mkdir -p "$out/seeds/markups"; cp "$bad"/markups/*.json "$bad"/fit_markups/*.json "$out/seeds/markups/"
i=0; for e in stl obj ply vtk vtp; do seeds "$out/seeds/surface" $i "$bad"/surface/*."$e"; i=$((i+1)); done
seeds "$out/seeds/quadmesh" 0 "$bad"/mesh/*.vtp "$here/Resources/Templates/avm_template_default.vtp"
seeds "$out/seeds/quadmesh" 1 "$bad"/mesh/*.vtk
seeds "$out/seeds/quadmesh" 2 "$bad"/mesh/*.vtu
seeds "$out/seeds/volume" 0 "$bad"/volume/*.nii
seeds "$out/seeds/volume" 1 "$bad"/volume/*.nrrd
seeds "$out/seeds/volume" 2 "$bad"/volume/*.mha
for name in markups surface quadmesh volume; do
  mkdir -p "$out/$name"
  echo "== fuzz_$name for ${seconds}s"
  ASAN_OPTIONS=allocator_may_return_null=1 "$build/bin/fuzz_$name" -max_total_time="$seconds" \
    -rss_limit_mb=2048 -timeout=30 -artifact_prefix="$out/$name/" "$out/seeds/$name" 2>&1 | tail -n 3 || true
done
echo "== crashes (if any):"; find "$out" -name 'crash-*' -o -name 'oom-*' -o -name 'timeout-*' | sed 's/^/  /'
