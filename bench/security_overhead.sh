#!/usr/bin/env bash
# The cost of DDS Security (docs/security.md): `helisim run` with and without `--security DIR` (keys made once by
# `helisim lab keys`), interleaved so that a slow spell of the machine hits both alike. N rounds (default 5), each:
# a lockstep run of LOCKSTEP_S simulated seconds (default 60) and a real-time run of REALTIME_S (default 30), secured
# and not. Prints per configuration the medians of the whole-run factor (simulated / wall time, start-up included),
# the loop factor (the dynamics' frames only), and, in real time, the latency truth(k) -> actuators(k) p50/p99, the
# period jitter p99 and the late commands; then the ratios secured / unsecured. "secured" is the default governance
# (data ENCRYPT), "signed" the keys of `helisim lab keys --data-protection sign`.
# Usage: bash bench/security_overhead.sh [build/bin/helisim] [N] [LOCKSTEP_S] [REALTIME_S]
set -euo pipefail
tool=${1:-build/bin/helisim}
runs=${2:-5}
lockstep_s=${3:-60}
realtime_s=${4:-30}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$tool" lab keys --out "$out/keys" --services dynamics,sensors,terrain,controller,recorder >/dev/null
"$tool" lab keys --out "$out/keys-sign" --services dynamics,sensors,terrain,controller,recorder \
  --data-protection sign >/dev/null
for r in $(seq "$runs"); do
  for mode in lockstep realtime; do
    duration=$([ "$mode" = lockstep ] && echo "$lockstep_s" || echo "$realtime_s")
    for c in "plain|" "secured|--security $out/keys" "signed|--security $out/keys-sign"; do
      name=${c%%|*}
      # shellcheck disable=SC2086
      "$tool" run --$mode --duration "$duration" --json --out "$out/run.h5" ${c#*|} >"$out/$mode-$name.$r.json" \
        2>/dev/null || echo "$mode $name run $r failed (exit $?)" >&2
      rm -f "$out"/run*.h5
    done
  done
done
PYTHONPATH="$(dirname "$0")" /usr/bin/python3 - "$out" <<'EOF'
import statistics, sys
from lockstep_runs import ok_runs
out = sys.argv[1]
med = statistics.median
res = {}
for mode in ("lockstep", "realtime"):
    for name in ("plain", "secured", "signed"):
        runs = ok_runs(out, f"{mode}-{name}")
        if not runs:
            print(f"{mode} {name}: no successful run")
            continue
        row = {"whole": med(d["duration_s"] / d["wall_s"] for d in runs), "loop": med(d["real_time_factor"] for d in runs)}
        line = f"{mode} {name}: {len(runs)} runs, whole run {row['whole']:.2f}x, loop {row['loop']:.2f}x"
        if mode == "realtime":
            row.update(p50=med(d["latency_us"]["p50"] for d in runs), p99=med(d["latency_us"]["p99"] for d in runs),
                       jitter=med(d["jitter_us"]["p99"] for d in runs), late=med(d["late_commands"] for d in runs))
            line += (f", latency p50 {row['p50'] / 1e3:.3f} ms, p99 {row['p99'] / 1e3:.3f} ms, jitter p99 "
                     f"{row['jitter']:.0f} us, late commands {row['late']:g}")
        cpu = med(sum(s["process_cpu_s"]["user"] + s["process_cpu_s"]["system"] for s in d["services"].values())
                  for d in runs)
        row["cpu"] = cpu
        print(line + f", CPU of the services {cpu:.2f} s")
        res[(mode, name)] = row
for mode in ("lockstep", "realtime"):
    for name in ("secured", "signed"):
        if (mode, "plain") in res and (mode, name) in res:
            a, b = res[(mode, "plain")], res[(mode, name)]
            keys = ["whole", "loop", "cpu"] + (["p50", "p99"] if mode == "realtime" else [])
            print(f"ratio {mode} {name} / plain: " + ", ".join(f"{k} {b[k] / a[k]:.2f}" for k in keys if a[k]))
EOF
