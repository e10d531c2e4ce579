#!/usr/bin/env bash
# Builds one libFuzzer target of tests/fuzz with clang-14 under ASan + UBSan (build-fuzz/) and runs it, one process,
# for MINUTES (fractions allowed) on a copy of its seed corpus (tests/fuzz/corpus/TARGET). Crash inputs go to
# build-fuzz/artifacts/TARGET/ (an input taking over 10 s or 2 GB counts as one). Targets: params_toml scenario_toml
# record_csv record_hdf5 obj stl pgm heightmap_csv octomap ulog batch_plan.
#   bash tools/fuzz.sh TARGET MINUTES [libFuzzer options...]
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -lt 2 ]; then
  echo "usage: bash tools/fuzz.sh TARGET MINUTES [libFuzzer options...]" >&2
  exit 2
fi
target=$1 minutes=$2
shift 2
seeds=tests/fuzz/corpus/$target
[ -d "$seeds" ] || { echo "fuzz: no target '$target' (no $seeds)" >&2; exit 2; }
seconds=$(awk -v m="$minutes" 'BEGIN { s = int(m * 60); if (s < 1) exit 1; print s }') ||
  { echo "fuzz: MINUTES must be a positive number, not '$minutes'" >&2; exit 2; }
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 \
  -DHELISIM_FUZZ=ON -DHELISIM_SANITIZE=ON -DHELISIM_BUILD_BENCHMARKS=OFF "${launcher[@]}" >/dev/null
cmake --build build-fuzz -j2 --target "fuzz_$target"
work=build-fuzz/corpus/$target artifacts=build-fuzz/artifacts/$target/
mkdir -p "$work" "$artifacts"
cp -n "$seeds"/* "$work"/ 2>/dev/null || true
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  "build-fuzz/tests/fuzz/fuzz_$target" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
  -artifact_prefix="$artifacts" \
  "$@" "$work"
