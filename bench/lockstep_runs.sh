# Sourced by the lockstep bench scripts: `run_interleaved TOOL RUNS OUT "NAME|OPTIONS" ...` runs
# `helisim run --lockstep --duration 60 --json OPTIONS` RUNS times per configuration, interleaved so that a slow
# spell of the machine hits every configuration alike, leaving OUT/NAME.R.json; `ok_runs` (lockstep_runs.py)
# reads them back.
run_interleaved() {
  local tool=$1 runs=$2 out=$3
  shift 3
  local r c name
  for r in $(seq "$runs"); do
    for c in "$@"; do
      name=${c%%|*}
      # shellcheck disable=SC2086
      "$tool" run --lockstep --duration 60 --json --out "$out/run.h5" ${c#*|} >"$out/$name.$r.json" 2>/dev/null ||
        echo "$name run $r failed (exit $?)" >&2
      rm -f "$out"/run*.h5
    done
  done
}
