#!/bin/bash
# helisim batch throughput: N hover runs of 60 s (lockstep, five services over DDS each) with --jobs 1 and --jobs 2,
# one after the other in this invocation; prints wall time and runs per minute of each and their ratio.
#   bash bench/batch_speed.sh build/bin/helisim [N=20] [PLAN]   (PLAN: another plan instead, e.g. deploy/plans/...)
set -euo pipefail
helisim=$(realpath "${1:?usage: batch_speed.sh HELISIM [N] [PLAN]}")
n=${2:-20}
dir=$(mktemp -d /tmp/helisim-batch-speed-XXXXXX)
trap 'rm -rf "$dir"' EXIT
plan=${3:-$dir/plan.toml}
if [ -z "${3:-}" ]; then
  printf '[set]\n"run.duration_s" = 60\n[[sweep]]\nkey = "run.seed"\ngrid = [1, %d, %d]\n' "$n" "$n" > "$plan"
fi
declare -A wall
for jobs in 1 2; do
  start=$(date +%s.%N)
  "$helisim" batch "$plan" --jobs "$jobs" --out "$dir/jobs$jobs" --no-progress > /dev/null 2> "$dir/err$jobs" ||
    { cat "$dir/err$jobs"; exit 1; }
  wall[$jobs]=$(echo "$(date +%s.%N) - $start" | bc -l)
  runs=$(($(wc -l < "$dir/jobs$jobs/manifest.csv") - 1))
  printf 'jobs %d: %d runs in %.1f s wall, %.1f runs/min\n' "$jobs" "$runs" "${wall[$jobs]}" \
    "$(echo "$runs * 60 / ${wall[$jobs]}" | bc -l)"
done
printf 'jobs 2 / jobs 1 throughput: %.2fx (load average: %s)\n' "$(echo "${wall[1]} / ${wall[2]}" | bc -l)" \
  "$(cut -d' ' -f1-3 /proc/loadavg)"
