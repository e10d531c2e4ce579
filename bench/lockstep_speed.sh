#!/usr/bin/env bash
# Lockstep speed of the whole distributed run: `helisim run --lockstep --duration 60` N times (default 5) for each
# configuration, interleaved so that a slow spell of the machine hits them alike. Prints per configuration the
# median whole-run factor (60 s / wall time, start-up and shutdown included), the median loop factor (the dynamics'
# frames only), the median CPU time of every service (wait4, all threads), and each factor's ratio to the five-
# service loopback run measured in the same invocation. Requirement: whole run >= 20x (goal 100x) on 2 cores.
set -euo pipefail
tool=${1:-build/bin/helisim}
runs=${2:-5}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
configs=("loopback|" "shm|--shm" "no-recorder|--omit recorder")
# shellcheck source=bench/lockstep_runs.sh
source "$(dirname "$0")/lockstep_runs.sh"
run_interleaved "$tool" "$runs" "$out" "${configs[@]}"
PYTHONPATH="$(dirname "$0")" /usr/bin/python3 - "$out" "${configs[@]}" <<'EOF'
import statistics, sys
from lockstep_runs import ok_runs
out, configs = sys.argv[1], [c.split("|")[0] for c in sys.argv[2:]]
results = {}
for name in configs:
    runs = ok_runs(out, name)
    if not runs:
        print(f"{name}: no successful run")
        continue
    whole = statistics.median(d["duration_s"] / d["wall_s"] for d in runs)
    loop = statistics.median(d["real_time_factor"] for d in runs)
    cpu = {s: statistics.median(r["services"][s]["process_cpu_s"]["user"] + r["services"][s]["process_cpu_s"]["system"]
                                for r in runs) for s in runs[0]["services"]}
    results[name] = (whole, loop)
    print(f"{name}: {len(runs)} runs, whole run {whole:.1f}x, loop {loop:.1f}x; median CPU s: " +
          ", ".join(f"{s} {v:.2f}" for s, v in sorted(cpu.items())))
if "loopback" in results:
    w0, l0 = results["loopback"]
    for name, (w, l) in results.items():
        print(f"ratio {name} / loopback: whole run {w / w0:.2f}, loop {l / l0:.2f}")
EOF
