#!/usr/bin/env bash
# One-command setup on a fresh Debian 12 machine (as root): install the Debian packages,
# build, then either run the demo or the whole test suite.
#   bash .ci/quickstart.sh demo [DIR]   -> builds and runs `avm demo --out DIR` (default avm-demo)
#   bash .ci/quickstart.sh test         -> builds and runs ctest, then again under ASan + UBSan
set -euo pipefail
mode=${1:-}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"

case "$mode" in
  demo|test) ;;
  *) echo "usage: bash .ci/quickstart.sh demo [DIR] | test" >&2; exit 2 ;;
esac

install_packages() {
  mapfile -t packages < <(grep -v '^#' .ci/debian-packages.txt | sed '/^$/d')
  missing=()
  for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "== installing ${#missing[@]} Debian packages: ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${missing[@]}"
  else
    echo "== Debian packages already installed"
  fi
}

build() {  # build DIR [cmake options...]
  local dir=$1; shift
  echo "== configuring and building ($dir/)"
  cmake -S . -B "$dir" -G Ninja "$@"
  cmake --build "$dir" -j2
}

install_packages
build build -DCMAKE_BUILD_TYPE=Release
if [ "$mode" = demo ]; then
  out=${2:-avm-demo}
  echo "== running: build/bin/avm demo --out $out"
  build/bin/avm demo --out "$out"
else
  echo "== running the test suite (release build)"
  ctest --test-dir build --output-on-failure -j2
  # The library, CLI and unit tests again under AddressSanitizer + UndefinedBehaviorSanitizer.
  # Left out there (run above): the GUI tests, and the Python drivers that start hundreds
  # of avm processes or compare with PyTorch (their C code paths are the unit tests' own), and
  # the cohort-sized property tests and other long drivers (ctest labels "cohort" and "heavy", e.g.
  # test_measure_cohort's 24 fits; the fit runs under the sanitizers in test_fit, the measures in
  # test_measure).
  build build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DAVM_SANITIZE=ON -DAVM_BUILD_VIEWER=OFF
  echo "== running the test suite (ASan + UBSan build)"
  ctest --test-dir build-asan --output-on-failure -j2 -LE "cohort|heavy" -E "check_bad_corpus|check_sigkill|check_infer_vs_torch"
fi
