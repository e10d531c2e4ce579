#!/usr/bin/env bash
# Two builds' lockstep speed side by side (e.g. main's protocol against a branch's): `helisim run --lockstep
# --duration 60` RUNS times (default 7) with each tool, alternating A, B, A, B, ... so that a slow spell of the shared
# machine hits both alike. Prints per tool the median whole-run factor (60 s / wall time), the median loop factor
# (the dynamics' frames only), the median wall time of a frame and of its round trip truth(k) -> actuators(k) (the
# dynamics' latency p50), the median CPU seconds of every service, then B's medians over A's.
# Usage: bench/lockstep_compare.sh TOOL_A TOOL_B [RUNS] [OPTIONS...] (options go to every run)
set -euo pipefail
a=$1 b=$2 runs=${3:-7}
shift 3 || shift $#
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for r in $(seq "$runs"); do
  for name in A B; do
    tool=$a
    [ "$name" = B ] && tool=$b
    "$tool" run --lockstep --duration 60 --json --out "$out/run.h5" "$@" >"$out/$name.$r.json" 2>/dev/null ||
      echo "$name run $r failed (exit $?)" >&2
    rm -f "$out"/run*.h5
  done
done
PYTHONPATH="$(dirname "$0")" /usr/bin/python3 - "$out" "$a" "$b" <<'PY'
import statistics, sys
from lockstep_runs import ok_runs
out, tools = sys.argv[1], dict(A=sys.argv[2], B=sys.argv[3])
med = {}
for name in "AB":
    runs = ok_runs(out, name)
    if not runs:
        print(f"{name} ({tools[name]}): no successful run")
        continue
    whole = statistics.median(d["duration_s"] / d["wall_s"] for d in runs)
    loop = statistics.median(d["real_time_factor"] for d in runs)
    cpu = {s: statistics.median(r["services"][s]["process_cpu_s"]["user"] + r["services"][s]["process_cpu_s"]["system"]
                                for r in runs) for s in runs[0]["services"]}
    # A frame's wall time in the loop, and of it the round trip truth(k) -> actuators(k) (the dynamics' latency).
    frame_us = statistics.median(1e6 * d["duration_s"] / d["real_time_factor"] / d["frames"] for d in runs)
    trip_us = statistics.median(d["latency_us"]["p50"] for d in runs)
    med[name] = (whole, loop, sum(cpu.values()))
    print(f"{name} ({tools[name]}): {len(runs)} runs, whole run {whole:.1f}x, loop {loop:.1f}x; a frame {frame_us:.0f} us, "
          f"truth -> actuators p50 {trip_us:.0f} us; median CPU s: " +
          ", ".join(f"{s} {v:.2f}" for s, v in sorted(cpu.items())) + f"; sum {sum(cpu.values()):.2f}")
if len(med) == 2:
    (wa, la, ca), (wb, lb, cb) = med["A"], med["B"]
    print(f"ratio B / A: whole run {wb / wa:.2f}, loop {lb / la:.2f}, CPU {cb / ca:.2f}")
PY
