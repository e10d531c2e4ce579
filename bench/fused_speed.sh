#!/usr/bin/env bash
# Speed of `helisim run --executor fused` (the five roles and the recorder in one process, no DDS): N runs (default 5)
# of 60 s per configuration, interleaved, beside the distributed run. Prints per configuration the median loop
# real-time factor per CPU second of the process (60 s / CPU time of the frame loop: one core's speed, whatever else
# the machine runs), the median loop and whole-run factors against wall time, and the ratio of fused to dds whole
# runs. Goal: >= 1000x per core with all five roles and the recorder.
set -euo pipefail
tool=${1:-build/bin/helisim}
runs=${2:-5}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
configs=("fused|--executor fused" "fused-gzip0|--executor fused --compression 0" "fused-no-recorder|--executor fused --omit recorder"
         "dds|--executor dds")
# shellcheck source=bench/lockstep_runs.sh
source "$(dirname "$0")/lockstep_runs.sh"
run_interleaved "$tool" "$runs" "$out" "${configs[@]}"
PYTHONPATH="$(dirname "$0")" /usr/bin/python3 - "$out" "${configs[@]}" <<'PY'
import statistics, sys
from lockstep_runs import ok_runs
out, configs = sys.argv[1], [c.split("|")[0] for c in sys.argv[2:]]
whole = {}
for name in configs:
    runs = ok_runs(out, name)
    if not runs:
        print(f"{name}: no successful run")
        continue
    whole[name] = statistics.median(d["duration_s"] / d["wall_s"] for d in runs)
    line = f"{name}: {len(runs)} runs, whole run {whole[name]:.1f}x, loop {statistics.median(d['real_time_factor'] for d in runs):.1f}x"
    if "real_time_factor_per_cpu_s" in runs[0]:
        line += f", loop per CPU second {statistics.median(d['real_time_factor_per_cpu_s'] for d in runs):.0f}x"
    print(line)
if "dds" in whole:
    for name, w in whole.items():
        print(f"ratio {name} / dds: whole run {w / whole['dds']:.1f}")
PY
