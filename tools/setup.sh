#!/usr/bin/env bash
# helisim set-up on Debian 12 (as root): installs the Debian packages it needs when missing, configures, builds, runs.
#   bash tools/setup.sh run    the main job on the built-in defaults (R-50): trim, linearize, a 20 s doublet
#                              simulation, then the distributed run (five services over DDS, HDF5 dataset)
#   bash tools/setup.sh test   every test, then again under AddressSanitizer + UndefinedBehaviorSanitizer (all but the
#                              tests labelled release_only: the network-namespace, Slurm and validation system tests);
#                              the sanitizer tree is built, at nice 19, while the Release tests run
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(build-essential cmake g++ pkg-config libeigen3-dev libcli11-dev libtomlplusplus-dev nlohmann-json3-dev
          cyclonedds-dev cyclonedds-tools iceoryx libhdf5-dev python3-h5py procps iproute2
          libgtest-dev libgmock-dev libbenchmark-dev python3 python3-numpy python3-scipy python3-matplotlib bc
          libembree-dev liboctomap-dev libceres-dev slurm-wlm munge openssl libddsc0debian libevdev-dev
          faketime hdf5-filter-plugin libdeflate-dev)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

jobs=$(nproc)
build() {  # build DIR BUILD_TYPE [cmake options...]
  local dir=$1 type=$2
  shift 2
  cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE="$type" "$@" >/dev/null
  cmake --build "$dir" -j"$jobs"
}

case "${1:-}" in
  run)
    build build Release
    mkdir -p out
    tool=build/bin/helisim
    echo "== helisim trim (R-50, control rotor, hover)"
    "$tool" trim
    echo "== helisim linearize"
    "$tool" linearize
    echo "== helisim simulate --duration 20, doublets in each axis"
    "$tool" simulate --duration 20 --input doublet:b1:0.02:2:1 --input doublet:a1:0.02:6:1 \
      --input doublet:coll_mr:0.01:10:1 --input doublet:coll_tr:0.005:14:1 --csv out/doublet.csv
    echo "== helisim run: the five services over DDS, lockstep, hover at 10 m with a doublet per axis"
    "$tool" run --out out/helisim-run.h5
    ;;
  test)
    build build Release
    # The Release tests leave a core idle much of the time (the DDS system tests run one at a time, mostly waiting on
    # frames), so the sanitizer tree is built beside them, at the lowest CPU priority; their log is printed after.
    log=$(mktemp)
    ctest --test-dir build --output-on-failure -j"$jobs" >"$log" 2>&1 &
    release_tests=$!
    sanitizer_build=0
    nice -n 19 bash -c "set -euo pipefail; $(declare -f build); jobs=$jobs; build build-sanitize RelWithDebInfo -DHELISIM_SANITIZE=ON \
      -DHELISIM_BUILD_BENCHMARKS=OFF" || sanitizer_build=$?
    release_status=0
    wait "$release_tests" || release_status=$?
    cat "$log"
    rm -f "$log"
    if [ "$release_status" -ne 0 ]; then
      echo "setup: the Release tests failed (exit $release_status)" >&2
      exit "$release_status"
    fi
    if [ "$sanitizer_build" -ne 0 ]; then
      echo "setup: the sanitizer build failed (exit $sanitizer_build)" >&2
      exit "$sanitizer_build"
    fi
    ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
      ctest --test-dir build-sanitize --output-on-failure -j"$jobs" -LE release_only
    ;;
  *)
    echo "usage: bash tools/setup.sh run|test" >&2
    exit 2
    ;;
esac
