#!/usr/bin/env bash
# Whole-process speed of the nonlinear simulation: `helisim simulate --duration 3600` run N times (default 5);
# prints each wall time, the median, and the real-time factor 3600 s / median (goal: >= 5000 on one core).
set -euo pipefail
tool=${1:-build/bin/helisim}
runs=${2:-5}
times=()
for _ in $(seq "$runs"); do
  start=$(date +%s.%N)
  taskset -c 0 "$tool" simulate --duration 3600 --input doublet:b1:0.001:2:1 >/dev/null
  end=$(date +%s.%N)
  times+=("$(echo "$end - $start" | bc -l)")
done
printf '%s\n' "${times[@]}" | sort -n | awk -v n="$runs" '{t[NR]=$1; printf "run %d: %.3f s\n", NR, $1}
  END {m=(n%2)?t[(n+1)/2]:(t[n/2]+t[n/2+1])/2; printf "median %.3f s for 3600 s simulated: real-time factor %.0f\n", m, 3600/m}'
