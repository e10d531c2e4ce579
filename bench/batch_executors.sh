#!/bin/bash
# helisim batch by executor: N hover runs of 60 s with --jobs J (default 2), once with --executor fused (the five
# roles and the recorder in one process) and once with --executor dds (five service processes over DDS), one after
# the other in this invocation; prints each one's wall time and runs per minute, and the ratio fused / dds.
#   bash bench/batch_executors.sh build/bin/helisim [N=200] [J=2]
set -euo pipefail
helisim=$(realpath "${1:?usage: batch_executors.sh HELISIM [N] [J]}")
n=${2:-200}
jobs=${3:-2}
dir=$(mktemp -d /tmp/helisim-batch-executors-XXXXXX)
trap 'rm -rf "$dir"' EXIT
printf '[set]\n"run.duration_s" = 60\n[[sweep]]\nkey = "run.seed"\ngrid = [1, %d, %d]\n' "$n" "$n" > "$dir/plan.toml"
declare -A wall rate
for executor in fused dds; do
  start=$(date +%s.%N)
  # A failed run is in the manifest with its reason (exit 1); anything else stops the bench.
  status=0
  "$helisim" batch "$dir/plan.toml" --jobs "$jobs" --executor "$executor" --out "$dir/$executor" --no-progress \
    > /dev/null 2> "$dir/err-$executor" || status=$?
  [ "$status" -le 1 ] || { cat "$dir/err-$executor"; exit 1; }
  wall[$executor]=$(echo "$(date +%s.%N) - $start" | bc -l)
  done_runs=$(grep -c ',complete,' "$dir/$executor/manifest.csv" || true)
  rate[$executor]=$(echo "$done_runs * 60 / ${wall[$executor]}" | bc -l)
  /usr/bin/python3 -c '
import csv, sys
for row in csv.DictReader(open(sys.argv[1])):
    if row["status"] != "complete":
        print("  %s %s: %s: %s" % (sys.argv[2], row["id"], row["status"], row["reason"][:300]))
' "$dir/$executor/manifest.csv" "$executor"
  # runs of 60 s per minute of wall time is also the batch's real-time factor
  printf '%s: %d of %d runs complete in %.1f s wall, %.1f runs/min\n' "$executor" "$done_runs" "$n" \
    "${wall[$executor]}" "${rate[$executor]}"
done
printf 'fused / dds throughput: %.2fx (--jobs %d; load average: %s)\n' "$(echo "${rate[fused]} / ${rate[dds]}" | bc -l)" \
  "$jobs" "$(cut -d' ' -f1-3 /proc/loadavg)"
