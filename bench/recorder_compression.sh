#!/usr/bin/env bash
# The recorder's compression against the fused executor's speed (issue 14's goal: >= 1000x real time per core with
# all five roles and the recorder): `helisim run --executor fused --duration D` (default 3000 s, long enough that
# start-up and the last flush do not weigh) with --compression 1 (gzip 1, the default), lz4, 0, and without the
# recorder, N rounds (default 3) interleaved. Prints per configuration the medians of the loop's real-time factor per
# CPU second of the process (one core's speed, whatever else the machine runs) and the file size, then the ratios
# to gzip 1. With BASELINE (another build's helisim, e.g. one before a change to the recorder) its gzip 1 runs are
# interleaved with the others as "baseline-gzip1".
# Usage: bash bench/recorder_compression.sh [build/bin/helisim] [N] [DURATION_S] [BASELINE]
set -euo pipefail
tool=${1:-build/bin/helisim}
runs=${2:-3}
duration=${3:-3000}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
baseline=${4:-}
configs=("gzip1|--compression 1" "lz4|--compression lz4" "none|--compression 0" "no-recorder|--omit recorder")
[ -n "$baseline" ] && configs+=("baseline-gzip1|--compression 1")
for r in $(seq "$runs"); do
  for c in "${configs[@]}"; do
    name=${c%%|*}
    run_tool=$tool
    [ "$name" = baseline-gzip1 ] && run_tool=$baseline
    rm -f "$out"/run*.h5
    # shellcheck disable=SC2086
    "$run_tool" run --executor fused --duration "$duration" --json --out "$out/run.h5" ${c#*|} >"$out/$name.$r.json" \
      2>/dev/null || echo "$name run $r failed (exit $?)" >&2
    size=$(stat -c %s "$out/run.h5" 2>/dev/null || echo 0)
    echo "$size" >"$out/$name.$r.size"
  done
done
/usr/bin/python3 - "$out" "$runs" "${configs[@]}" <<'PY'
import json, os, statistics, sys
out, runs, configs = sys.argv[1], int(sys.argv[2]), [c.split("|")[0] for c in sys.argv[3:]]
med = {}
for name in configs:
    rows = []
    for r in range(1, runs + 1):
        try:
            d = json.load(open(os.path.join(out, f"{name}.{r}.json")))
        except (OSError, ValueError):
            continue
        if d.get("ok"):
            rows.append((d["real_time_factor_per_cpu_s"], int(open(os.path.join(out, f"{name}.{r}.size")).read())))
    if not rows:
        print(f"{name}: no successful run")
        continue
    med[name] = (statistics.median(r[0] for r in rows), statistics.median(r[1] for r in rows))
    print(f"{name}: {len(rows)} runs, loop per CPU second {med[name][0]:.0f}x, file {med[name][1] / 1e6:.1f} MB")
if "gzip1" in med:
    for name, (speed, size) in med.items():
        print(f"ratio {name} / gzip1: speed {speed / med['gzip1'][0]:.2f}" +
              (f", file {size / med['gzip1'][1]:.2f}" if size and med["gzip1"][1] else ""))
PY
