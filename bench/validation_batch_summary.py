#!/usr/bin/python3
"""Per-case table from the --verbose log of validation_batch (stderr), also for a batch cut short: records, detected,
records with false findings, no_significant_discrepancy verdicts, each parameter's relative-error percentiles and the
fraction of records whose truth lies inside the reported +-2 sigma.
Usage: validation_batch_summary.py LOG [--json]
"""
import json
import re
import sys
from collections import defaultdict

import numpy as np

HEAD = re.compile(r"^(\S+) record (\d+) \((\d+) Hz\): (\S+), cost ([\d.naninf]+) -> ([\d.naninf]+), ([\d.]+) s, "
                  r"detected (\d), false (\d+)")
PARAM = re.compile(r"(\w+)=([-\d.e+naninf]+)\+-([-\d.e+naninf]+) \(truth ([-\d.e+naninf]+)\)")


def main():
    lines = open(sys.argv[1]).read().splitlines()
    cases = defaultdict(lambda: {"records": 0, "detected": 0, "false_records": 0, "false_findings": 0,
                                 "clean": 0, "seconds": [], "err": defaultdict(list), "cover": defaultdict(list),
                                 "not_generated": 0})
    current = None
    for ln in lines:
        m = HEAD.match(ln)
        if m:
            name = m.group(1)
            c = cases[name]
            c["records"] += 1
            c["detected"] += int(m.group(8))
            c["false_findings"] += int(m.group(9))
            c["false_records"] += int(m.group(9)) > 0
            c["clean"] += m.group(4) == "no_significant_discrepancy"
            c["seconds"].append(float(m.group(7)))
            current = (name, set(name.split("+")))
            continue
        if " not generated" in ln:
            cases[ln.split()[0]]["not_generated"] += 1
            continue
        if ln.startswith("   ") and current:
            effect = ln.split()[0]
            if effect not in current[1]:
                continue
            for key, est, sg, truth in PARAM.findall(ln):
                if effect == "sensor_filter" and key == "time_constant_s":
                    continue  # the cutoff's other form; the log's truth lookup matches the actuator's key
                est, sg, truth = float(est), float(sg), float(truth)
                cases[current[0]]["err"][key].append(abs(est - truth) / max(abs(truth), 1e-3))
                cases[current[0]]["cover"][key].append(bool(np.isfinite(sg) and abs(est - truth) <= 2 * sg))
    out = []
    for name, c in cases.items():
        row = {"case": name, "records": c["records"], "detected": c["detected"],
               "records_with_false_findings": c["false_records"], "false_findings": c["false_findings"],
               "no_significant_discrepancy": c["clean"], "not_generated": c["not_generated"],
               "median_s": float(np.median(c["seconds"])) if c["seconds"] else None, "parameters": {}}
        for key, v in sorted(c["err"].items()):
            row["parameters"][key] = {"err50": float(np.percentile(v, 50)), "err90": float(np.percentile(v, 90)),
                                      "err_max": float(np.max(v)), "coverage_2sigma": float(np.mean(c["cover"][key])),
                                      "n": len(v)}
        out.append(row)
    allc = [x for c in cases.values() for v in c["cover"].values() for x in v]
    if "--json" in sys.argv:
        print(json.dumps({"cases": out, "coverage_2sigma_all": float(np.mean(allc)) if allc else None}, indent=1))
        return
    print(f"{'case':<24} {'rec':>4} {'det':>4} {'false':>5} {'nsd':>4} {'med_s':>6}  {'parameter':<24} "
          f"{'err50':>7} {'err90':>7} {'errmax':>7} {'cov2s':>6}")
    for r in out:
        params = r["parameters"] or {"-": None}
        for key, p in params.items():
            cells = f"{p['err50']:7.3f} {p['err90']:7.3f} {p['err_max']:7.3f} {p['coverage_2sigma']:6.2f}" if p else ""
            print(f"{r['case']:<24} {r['records']:>4} {r['detected']:>4} {r['records_with_false_findings']:>5} "
                  f"{r['no_significant_discrepancy']:>4} {r['median_s'] or 0:6.1f}  {key:<24} {cells}")
    if allc:
        print(f"coverage of +-2 sigma over all estimated parameters: {sum(allc)} of {len(allc)} ({np.mean(allc):.3f})")


main()
