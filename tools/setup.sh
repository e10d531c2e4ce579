#!/usr/bin/env bash
# helisim set-up on Debian 12 (as root): installs the Debian packages it needs when missing, configures, builds, runs.
#   bash tools/setup.sh run    the main job on the built-in defaults (R-50): trim, linearize, a 20 s doublet
#                              simulation, then the distributed run (five services over DDS, HDF5 dataset)
#   bash tools/setup.sh test   every test, then again under AddressSanitizer + UndefinedBehaviorSanitizer (all but the
#                              two long system tests labelled release_only: the network-namespace hosts, the validation batch)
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
    ctest --test-dir build --output-on-failure -j"$jobs"
    build build-sanitize RelWithDebInfo -DHELISIM_SANITIZE=ON -DHELISIM_BUILD_BENCHMARKS=OFF
    ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
      ctest --test-dir build-sanitize --output-on-failure -j"$jobs" -LE release_only
    ;;
  *)
    echo "usage: bash tools/setup.sh run|test" >&2
    exit 2
    ;;
esac
