#!/usr/bin/env bash
# Whole-process speed of `helisim simulate --duration 3600`: the bare airframe (--bare) and the whole plant
# (bench/whole_plant.toml at 3 m over builtin:flat: servos, yaw damper, wind, turbulence, ground effect), run N times
# each (default 5), interleaved, pinned to one core. Prints each run's wall and CPU (user + system) time, the
# medians, the real-time factors 3600 s / median (goals: >= 5000 bare, >= 3000 whole plant) and the whole plant's
# cost relative to the bare one, all from this one run. On a loaded machine the wall time includes the waits for the
# core; the CPU time does not.
set -euo pipefail
cd "$(dirname "$0")/.."
tool=${1:-build/bin/helisim}
runs=${2:-5}
declare -a bare_wall bare_cpu whole_wall whole_cpu
measure() {  # prints "wall cpu"
  local out
  out=$( { /usr/bin/time -f "%e %U %S" taskset -c 0 "$tool" simulate --duration 3600 --input doublet:b1:0.001:2:1 \
           "$@" >/dev/null; } 2>&1 | tail -1)
  awk '{printf "%s %.2f\n", $1, $2 + $3}' <<<"$out"
}
for i in $(seq "$runs"); do
  read -r w c < <(measure --bare)
  bare_wall+=("$w"); bare_cpu+=("$c")
  read -r w c < <(measure --params bench/whole_plant.toml --altitude 3)
  whole_wall+=("$w"); whole_cpu+=("$c")
  echo "run $i: bare ${bare_wall[-1]} s wall ${bare_cpu[-1]} s CPU; whole plant ${whole_wall[-1]} s wall ${whole_cpu[-1]} s CPU"
done
median() { printf '%s\n' "$@" | sort -n | awk '{t[NR]=$1} END {print (NR%2)?t[(NR+1)/2]:(t[NR/2]+t[NR/2+1])/2}'; }
for kind in wall cpu; do
  b=bare_$kind[@]; w=whole_$kind[@]
  awk -v k="$kind" -v b="$(median "${!b}")" -v w="$(median "${!w}")" 'BEGIN {
    printf "median %s time for 3600 s simulated: bare %.2f s (real-time factor %.0f), whole plant %.2f s (%.0f); whole / bare %.2f\n",
           k, b, 3600 / b, w, 3600 / w, w / b }'
done
