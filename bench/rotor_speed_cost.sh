#!/usr/bin/env bash
# The cost of flying the rotor speed: `helisim simulate --duration 3600` of the whole plant (bench/whole_plant.toml at
# 3 m over builtin:flat) with the constant rotor speed and with [rotor_speed] enabled (engine, governor, drivetrain
# inertia), run N times each (default 5), interleaved, pinned to one core. Prints each run's CPU time (user + system),
# the medians, the real-time factors and the ratio rotor speed on / off, all from this one run.
set -euo pipefail
cd "$(dirname "$0")/.."
tool=${1:-build/bin/helisim}
runs=${2:-5}
declare -a off_cpu on_cpu
measure() {  # prints the CPU time
  local out
  out=$( { /usr/bin/time -f "%e %U %S" taskset -c 0 "$tool" simulate --duration 3600 --input doublet:b1:0.001:2:1 \
           --params bench/whole_plant.toml --altitude 3 "$@" >/dev/null; } 2>&1 | tail -1)
  awk '{printf "%.2f\n", $2 + $3}' <<<"$out"
}
for i in $(seq "$runs"); do
  off_cpu+=("$(measure)")
  on_cpu+=("$(measure --set rotor_speed.enabled=true)")
  echo "run $i: constant rotor speed ${off_cpu[-1]} s CPU; rotor speed flown ${on_cpu[-1]} s CPU"
done
median() { printf '%s\n' "$@" | sort -n | awk '{t[NR]=$1} END {print (NR%2)?t[(NR+1)/2]:(t[NR/2]+t[NR/2+1])/2}'; }
awk -v a="$(median "${off_cpu[@]}")" -v b="$(median "${on_cpu[@]}")" 'BEGIN {
  printf "median CPU time for 3600 s simulated: constant rotor speed %.2f s (real-time factor %.0f), rotor speed flown %.2f s (%.0f); on / off %.3f\n",
         a, 3600 / a, b, 3600 / b, b / a }'
