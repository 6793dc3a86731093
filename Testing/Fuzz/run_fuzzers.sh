#!/usr/bin/env bash
# Runs each libFuzzer harness for the given number of seconds (default 60), one at a time
# (one process each, no -jobs/-fork: the machine's cores are shared), seeded with the
# bad-input corpus (and the shipped template, the model sidecar, a synthetic case), in
# build-fuzz/ (configured here with clang and AVM_FUZZ=ON when absent).
#   bash Testing/Fuzz/run_fuzzers.sh [seconds] [build dir] [harness names...]
# e.g. run_fuzzers.sh 600 "" surface volume. Per harness, in <build>/fuzz-out/<name>/:
# corpus/ (kept between runs: libFuzzer adds every input with new coverage), crash-* /
# oom-* / timeout-* artifacts, and log-<date>.txt (the last line: execs, time, cov, ft).
set -euo pipefail
seconds=${1:-60}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=${2:-}
[ -n "$build" ] || build=$here/build-fuzz
shift $(( $# > 2 ? 2 : $# ))
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(markups surface quadmesh volume case model_meta batch_manifest)
if [ ! -f "$build/build.ninja" ]; then
  cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DAVM_FUZZ=ON \
    -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++
fi
cmake --build "$build" -j2
bad=$here/Testing/Data/bad
out=$build/fuzz-out
seeds=$out/seeds
# put DIR PREFIX_BYTE FILES...: the file harnesses take the format from the first byte.
put() {
  local dir=$1 byte=$2; shift 2
  mkdir -p "$dir"
  for f in "$@"; do [ -f "$f" ] && { printf "\\x$(printf %02x "$byte")"; cat "$f"; } > "$dir/$(basename "$f")"; done
  return 0
}
rm -rf "$seeds"; mkdir -p "$seeds/markups"
cp "$bad"/markups/*.json "$bad"/fit_markups/*.json "$seeds/markups/"
i=0; for e in stl obj ply vtk vtp; do put "$seeds/surface" $i "$bad"/surface/*."$e"; i=$((i+1)); done
put "$seeds/quadmesh" 0 "$bad"/mesh/*.vtp "$here/Resources/Templates/avm_template_default.vtp"
put "$seeds/quadmesh" 1 "$bad"/mesh/*.vtk
put "$seeds/quadmesh" 2 "$bad"/mesh/*.vtu
put "$seeds/volume" 0 "$bad"/volume/*.nii
put "$seeds/volume" 1 "$bad"/volume/*.nrrd
put "$seeds/volume" 2 "$bad"/volume/*.mha
mkdir -p "$seeds/model_meta" "$seeds/case" "$seeds/batch_manifest"
printf 'case,split,dir\ncase_0000,train,case_0000\ncase_0001,test,/abs/case_0001\n' > "$seeds/batch_manifest/synth.csv"
printf 'case_id,case_dir,ct,reference,mesh\n"a ""q""",d,d/ct.nii.gz,,m.vtp\n' > "$seeds/batch_manifest/all_columns.csv"
cp "$here"/Resources/Models/avm_unetdisp.json "$seeds/model_meta/"
# The case and model harnesses write their own seeds (a small synthetic case split into
# its files; a UNet-GCN sidecar).
for h in case model_meta; do
  [ -x "$build/bin/fuzz_$h" ] && "$build/bin/fuzz_$h" -avm_make_seed="$seeds/$h" >/dev/null 2>&1 || true
done
for name in "${names[@]}"; do
  stamp=$(date -u +%Y%m%dT%H%M%SZ)
  bin=$build/bin/fuzz_$name
  [ -x "$bin" ] || { echo "== fuzz_$name: not built, skipped"; continue; }
  mkdir -p "$out/$name/corpus"
  log=$out/$name/log-$stamp.txt
  echo "== fuzz_$name for ${seconds}s (log: $log)"
  # -malloc_limit_mb: a single allocation above it is a finding (the library must refuse
  # such sizes from its AvmLimits before allocating).
  ASAN_OPTIONS=allocator_may_return_null=1 "$bin" -max_total_time="$seconds" \
    -rss_limit_mb=2048 -malloc_limit_mb=1024 -timeout=30 -print_final_stats=1 \
    -artifact_prefix="$out/$name/" "$out/$name/corpus" "$seeds/$name" > "$log" 2>&1 || true
  grep -E '^#[0-9]+' "$log" | tail -n 1 || true
  grep -E 'stat::number_of_executed_units|stat::new_units_added|Done [0-9]+ runs' "$log" || true
  grep -E '^==[0-9]+==ERROR|SUMMARY|Test unit written|ALARM|out-of-memory|malloc\(' "$log" | head -n 5 || true
done
echo "== findings (if any):"; find "$out" -maxdepth 2 \( -name 'crash-*' -o -name 'oom-*' -o -name 'timeout-*' -o -name 'leak-*' \) | sed 's/^/  /'
