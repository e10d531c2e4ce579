"""The summaries run_interleaved (lockstep_runs.sh) left: the successful runs of one configuration."""
import glob
import json


def ok_runs(out, name):
    runs = []
    for path in sorted(glob.glob(f"{out}/{name}.*.json")):
        try:
            d = json.load(open(path))
        except ValueError:
            continue
        if d.get("ok"):
            runs.append(d)
    return runs
